"""Where the web app keeps runs: an SQLite index and one NetCDF file per run, in a data folder.

A run's row is written when it is submitted (status ``queued``) and updated as it goes. Its
results file is written atomically and ``fsync``-ed (:func:`robi._files.write_atomic`)
*before* the row says ``done``, so a server killed at any moment leaves either a finished run
with its file or an unfinished one, which the next start marks ``interrupted``.

Each results file also carries its run's row (the ``robi_run`` attribute, JSON), so the index
can always be rebuilt from the files: at start, a damaged index (truncated, garbled) is moved
aside as ``runs.sqlite.damaged-<time>`` and a new one built, and a file the index does not list
(an index lost or emptied) is indexed again. A start on a full disk still serves every stored
run and says why new ones cannot be saved (:attr:`RunStore.problem`). Nothing already saved is
lost.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import sqlite3
import threading
import time
from pathlib import Path

from robi._files import TMP_SUFFIX, describe_os_error

__all__ = ["LOCK_NAME", "META_ATTR", "FolderInUse", "FolderLock", "RunStore", "StoreUnavailable"]

log = logging.getLogger("robi.web")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    id TEXT PRIMARY KEY,
    created REAL NOT NULL,
    name TEXT NOT NULL,
    model TEXT NOT NULL,
    status TEXT NOT NULL,
    message TEXT NOT NULL DEFAULT '',
    progress REAL NOT NULL DEFAULT 0,
    request TEXT NOT NULL,
    summary TEXT NOT NULL DEFAULT '{}',
    file TEXT
)
"""
UNFINISHED = ("queued", "running")
#: the attribute of a results file that holds its run's row (JSON)
META_ATTR = "robi_run"
_COLUMNS = ("id", "created", "name", "model", "status", "message", "progress", "request",
            "summary")


#: what a server that opened its data folder read-only says of new runs and deletions
READ_ONLY_WORDS = ("this server opened the data folder read-only (robi serve --read-only; "
                   "another server owns it): its runs can be read and downloaded, new runs "
                   "and deletions are refused here")


class StoreUnavailable(RuntimeError):
    """The index cannot be written now (a full disk, a read-only folder); said in words."""


class RunStore:
    """The runs of one data folder (``runs.sqlite`` and ``runs/<id>.nc``).

    Parameters
    ----------
    folder : str or Path
        The data folder; made if missing.
    read_only : bool
        Open it to read only (another server owns it): nothing repaired, marked or removed;
        new runs and deletions refused (:class:`StoreUnavailable`, in words).

    Attributes
    ----------
    problem : str or None
        Why new runs cannot be saved now (e.g. the disk is full), or None.
    repairs : list of str
        What the start repaired, in words (a damaged index moved aside, runs re-indexed).
    """

    def __init__(self, folder: str | Path, read_only: bool = False) -> None:
        self.folder = Path(folder)
        self.read_only = read_only
        self._lock = threading.Lock()
        self.problem: str | None = None
        self.repairs: list[str] = []
        if read_only:
            if not (self.folder / "runs.sqlite").is_file():
                raise FileNotFoundError(f"{self.folder}: no run index (runs.sqlite) to read")
            self.problem = READ_ONLY_WORDS
            self._db = self._connect_read_only()
            self._db.execute("SELECT COUNT(*) FROM runs").fetchone()  # readable, or it raises
            return
        (self.folder / "runs").mkdir(parents=True, exist_ok=True)
        self._remove_leftovers()
        self._db = self._open()
        try:
            self._recover()
        except sqlite3.DatabaseError as exc:  # damage the quick check did not see
            if _is_full(exc):
                raise
            self._db.close()
            self._db = self._replace_damaged(exc)
            self._recover()

    # ------------------------------------------------------------------ start ------------
    def _remove_leftovers(self) -> None:
        """Remove temporary files a killed writer left (they never replaced a real file)."""
        for tmp in (self.folder / "runs").glob(f"*{TMP_SUFFIX}"):
            try:
                tmp.unlink()
            except OSError:
                pass

    def _connect(self) -> sqlite3.Connection:
        db = sqlite3.connect(self.folder / "runs.sqlite", check_same_thread=False,
                             isolation_level=None)  # autocommit: each write is durable
        try:
            db.execute("PRAGMA journal_mode=WAL")
            # commits reach the OS at once (they survive the server being killed); only a
            # crash of the machine itself could lose the last few, and then no file is missing
            db.execute("PRAGMA synchronous=NORMAL")
            db.execute(_SCHEMA)
            check = db.execute("PRAGMA quick_check").fetchone()[0]
        except sqlite3.DatabaseError:
            db.close()
            raise
        if check != "ok":
            db.close()
            raise sqlite3.DatabaseError(f"integrity check: {check}")
        return db

    def _open(self) -> sqlite3.Connection:
        """Open the index; one that is damaged is moved aside and a new one made."""
        try:
            return self._connect()
        except sqlite3.DatabaseError as exc:
            if not _is_full(exc):
                return self._replace_damaged(exc)
            # a full disk: read what there is, and say that nothing new can be saved
            self.problem = _full_disk_words()
            return self._connect_read_only()

    def _connect_read_only(self) -> sqlite3.Connection:
        """Open the index to read only (a full disk, or a folder another server owns)."""
        return sqlite3.connect(f"file:{self.folder / 'runs.sqlite'}?mode=ro", uri=True,
                               check_same_thread=False, isolation_level=None)

    def _replace_damaged(self, exc: sqlite3.DatabaseError) -> sqlite3.Connection:
        """Move a damaged index aside (kept, for whoever wants to look) and start a new one."""
        aside = self.folder / f"runs.sqlite.damaged-{time.strftime('%Y%m%d-%H%M%S')}"
        for suffix in ("", "-wal", "-shm"):
            src = self.folder / f"runs.sqlite{suffix}"
            if src.exists():
                src.replace(aside.with_name(aside.name + suffix))
        self.repairs.append(f"the run index was damaged ({exc}); it was moved aside as "
                            f"{aside.name} and rebuilt from the results files")
        return self._connect()

    def _recover(self) -> None:
        """Mark unfinished runs interrupted and index results files the index lacks."""
        try:
            with self._lock:
                self._db.execute(
                    "UPDATE runs SET status = 'interrupted', message = 'the server stopped "
                    "before this run finished' WHERE status IN (?, ?)", UNFINISHED)
                done = self._db.execute(
                    "SELECT id FROM runs WHERE status IN ('done', 'cancelled')").fetchall()
                for (run_id,) in done:
                    if not self.path(run_id).exists():
                        self._db.execute(
                            "UPDATE runs SET status = 'interrupted', message = ? WHERE id = ?",
                            ("the server stopped before this run's results were saved",
                             run_id))
                known = {r for (r,) in self._db.execute("SELECT id FROM runs").fetchall()}
                found = 0
                for path in sorted((self.folder / "runs").glob("*.nc")):
                    if path.stem in known:
                        continue
                    row = read_row(path)
                    if row is None:
                        self.repairs.append(f"runs/{path.name} holds no readable run; it was "
                                            "left as it is")
                        continue
                    self._db.execute(f"INSERT OR IGNORE INTO runs ({', '.join(_COLUMNS)}) "
                                     f"VALUES ({', '.join('?' * len(_COLUMNS))})",
                                     _encode(row))
                    found += 1
                if found:
                    self.repairs.append(f"{found} run(s) missing from the index were indexed "
                                        "again from their results files")
        except sqlite3.OperationalError as exc:
            if not _is_full(exc):
                raise
            self.problem = self.problem or _full_disk_words()
        for line in self.repairs:
            log.warning(line)

    #: below this much free space (bytes) on the data folder's disk new runs are refused
    MIN_FREE = 2 * 2**20

    def disk_problem(self) -> str | None:
        """Say, from the disk now, why new runs cannot be saved (too little free), or None."""
        if self.read_only:
            return READ_ONLY_WORDS
        try:
            free = shutil.disk_usage(self.folder).free
        except OSError as exc:
            return f"the data folder's disk cannot be read ({describe_os_error(exc)})"
        if free < self.MIN_FREE:
            return (f"the server's disk has {free / 2**20:.1f} MiB free (at least "
                    f"{self.MIN_FREE // 2**20} MiB are needed to save runs): stored runs can "
                    "be read, but new runs are refused until space is freed")
        return None

    # ------------------------------------------------------------------ runs -------------
    def path(self, run_id: str) -> Path:
        """Give the results file of a run."""
        return self.folder / "runs" / f"{run_id}.nc"

    def add(self, run_id: str, name: str, model: str, request: dict) -> float:
        """Index a new run as queued; its creation time (s since the epoch).

        Raises
        ------
        StoreUnavailable
            The index cannot be written (a full disk): said in words.
        """
        created = time.time()
        self._write("INSERT INTO runs (id, created, name, model, status, request) VALUES "
                    "(?, ?, ?, ?, 'queued', ?)",
                    (run_id, created, name, model, json.dumps(request)))
        return created

    def update(self, run_id: str, **fields) -> None:
        """Set columns of a run (``summary`` as a dict); :class:`StoreUnavailable` if it fails."""
        if "summary" in fields:
            fields["summary"] = json.dumps(fields["summary"])
        unknown = set(fields) - set(_COLUMNS)
        if unknown:
            raise KeyError(f"no such column(s): {sorted(unknown)}")
        cols = ", ".join(f"{k} = ?" for k in fields)
        self._write(f"UPDATE runs SET {cols} WHERE id = ?",  # noqa: S608 - checked names
                    (*fields.values(), run_id))

    def _write(self, sql: str, params: tuple) -> sqlite3.Cursor:
        if self.read_only:
            raise StoreUnavailable(READ_ONLY_WORDS)
        try:
            with self._lock:
                cur = self._db.execute(sql, params)
        except sqlite3.OperationalError as exc:
            if _is_full(exc):
                self.problem = _full_disk_words()
                raise StoreUnavailable(self.problem) from None
            raise
        return cur

    def get(self, run_id: str) -> dict | None:
        """Give one run's row (request and summary decoded), or None."""
        with self._lock:
            cur = self._db.execute("SELECT * FROM runs WHERE id = ?", (run_id,))
            row = cur.fetchone()
            names = [d[0] for d in cur.description]
        return None if row is None else _decode(dict(zip(names, row, strict=True)))

    def list(self, limit: int = 500, offset: int = 0) -> list[dict]:
        """Give runs newest first (without their requests): ``limit`` of them after ``offset``."""
        with self._lock:
            cur = self._db.execute("SELECT * FROM runs ORDER BY created DESC, id LIMIT ? "
                                   "OFFSET ?", (limit, offset))
            names = [d[0] for d in cur.description]
            rows = cur.fetchall()
        out = []
        for row in rows:
            item = _decode(dict(zip(names, row, strict=True)))
            item.pop("request")
            out.append(item)
        return out

    def count(self) -> int:
        """Count the stored runs."""
        with self._lock:
            return int(self._db.execute("SELECT COUNT(*) FROM runs").fetchone()[0])

    def delete(self, run_id: str) -> bool:
        """Remove a run: its files first, then its row; False if there was none.

        Files first: a failure in between leaves a row without results (shown as such), never
        results without a row that the next start would index again.
        """
        if self.get(run_id) is None:
            return False
        if self.read_only:
            raise StoreUnavailable(READ_ONLY_WORDS)
        for suffix in (".nc", ".csv", ".png"):
            try:
                self.path(run_id).with_suffix(suffix).unlink(missing_ok=True)
            except OSError as exc:
                raise StoreUnavailable(f"the run's files could not be removed: "
                                       f"{describe_os_error(exc)}") from None
        cur = self._write("DELETE FROM runs WHERE id = ?", (run_id,))
        return cur.rowcount > 0

    def checkpoint(self) -> None:
        """Fold the write-ahead log into the index file (at shutdown; a failure is harmless)."""
        if self.read_only:
            return
        try:
            with self._lock:
                self._db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        except sqlite3.Error:
            pass

    def close(self) -> None:
        """Close the index."""
        with self._lock:
            self._db.close()


def row_attr(row: dict) -> str:
    """Give a run's row as the results file keeps it (:data:`META_ATTR`, JSON)."""
    return json.dumps({k: row[k] for k in _COLUMNS if k in row})


def read_row(path: Path) -> dict | None:
    """Read the row a results file keeps (None if it has none or cannot be read)."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            text = f.attrs.get(META_ATTR)
        if getattr(text, "size", 0) == 1:  # netCDF-C keeps text as a one-element array
            text = text.item()
        if isinstance(text, bytes):
            text = text.decode()
        row = json.loads(text) if isinstance(text, str) else None
    except (OSError, ValueError, KeyError, RuntimeError):
        return None
    if not isinstance(row, dict) or set(row) != set(_COLUMNS) or row["id"] != path.stem:
        return None
    return row


def _encode(row: dict) -> tuple:
    values = dict(row)
    values["request"] = json.dumps(values["request"])
    values["summary"] = json.dumps(values["summary"])
    return tuple(values[k] for k in _COLUMNS)


def _decode(row: dict) -> dict:
    row["request"] = json.loads(row["request"])
    row["summary"] = json.loads(row["summary"])
    row.pop("file", None)
    return row


def _is_full(exc: sqlite3.Error) -> bool:
    """Tell whether SQLite failed because the disk is full or the folder read-only."""
    code = getattr(exc, "sqlite_errorcode", None)
    if code is not None:
        return code & 0xFF in (sqlite3.SQLITE_FULL, sqlite3.SQLITE_READONLY)
    text = str(exc).lower()
    return "full" in text or "readonly" in text


def _full_disk_words() -> str:
    return ("the server's disk is full (or its data folder cannot be written): stored runs "
            "can be read, but no new run can be saved until space is freed")


#: the file in a data folder that names the server owning it
LOCK_NAME = "server.lock"


class FolderInUse(ValueError):
    """The data folder is owned by another running server; the message names it."""


class FolderLock:
    """One server's claim on a data folder: ``server.lock``, locked while the server lives.

    The lock is the operating system's (``flock``), so it goes with the process however it
    ends (a crash or a SIGKILL leaves no stale claim); the file says who holds it (pid, address,
    start time) for the refusal's words.
    """

    def __init__(self, folder: str | Path, address: str) -> None:
        import fcntl  # POSIX: imported where the lock is taken

        self.path = Path(folder) / LOCK_NAME
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            owner = _owner(fd)
            os.close(fd)
            raise FolderInUse(
                f"the data folder {str(folder)!r} is in use by another ROBI server{owner}; "
                "a second server on it would mark that one's running runs interrupted: stop it "
                "first, give this one another --data-dir, or look at its runs with "
                "--read-only") from None
        except OSError:  # a file system without locks: served as before, unclaimed
            os.close(fd)
            self._fd = None
            return
        self._fd = fd
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps({"pid": os.getpid(), "address": address,
                                  "since": time.strftime("%Y-%m-%d %H:%M:%S")}).encode(), 0)

    def release(self) -> None:
        """Give the folder up (the process's end does too)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def _owner(fd: int) -> str:
    """Who holds the lock, from its file: " (pid 12, at http://127.0.0.1:8000/, since …)"."""
    try:
        info = json.loads(os.pread(fd, 4096, 0) or b"{}")
        return (f" (pid {int(info['pid'])}, at {str(info['address'])[:200]}, since "
                f"{str(info['since'])[:40]})")
    except (OSError, ValueError, KeyError, TypeError):
        return ""
