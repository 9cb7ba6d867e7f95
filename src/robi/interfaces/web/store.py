"""Where the web app keeps runs: an SQLite index and one NetCDF file per run, in a data folder.

A run's row is written when it is submitted (status ``queued``) and updated as it goes; its
results file is written atomically (a temporary file, then a rename) *before* the row says
``done``, so a server killed at any moment leaves either a finished run with its file or an
unfinished one, which the next start marks ``interrupted``. Nothing already saved is lost.
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from pathlib import Path

__all__ = ["RunStore"]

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


class RunStore:
    """The runs of one data folder (``runs.sqlite`` and ``runs/<id>.nc``)."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        (self.folder / "runs").mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(self.folder / "runs.sqlite", check_same_thread=False,
                                   isolation_level=None)  # autocommit: each write is durable
        self._db.execute("PRAGMA journal_mode=WAL")
        # commits reach the OS at once (they survive the server being killed); only a crash
        # of the machine itself could lose the last few, and then no results file is missing
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.execute(_SCHEMA)
        with self._lock:
            self._db.execute(
                "UPDATE runs SET status = 'interrupted', message = 'the server stopped before "
                "this run finished' WHERE status IN (?, ?)", UNFINISHED)
            done = self._db.execute("SELECT id FROM runs WHERE status IN ('done', 'cancelled')")
            for (run_id,) in done.fetchall():
                if not self.path(run_id).exists():
                    self._db.execute(
                        "UPDATE runs SET status = 'interrupted', message = ? WHERE id = ?",
                        ("the server stopped before this run's results were saved", run_id))

    def path(self, run_id: str) -> Path:
        """The results file of a run."""
        return self.folder / "runs" / f"{run_id}.nc"

    def add(self, run_id: str, name: str, model: str, request: dict) -> None:
        """Index a new run as queued."""
        with self._lock:
            self._db.execute(
                "INSERT INTO runs (id, created, name, model, status, request) VALUES "
                "(?, ?, ?, ?, 'queued', ?)", (run_id, time.time(), name, model,
                                               json.dumps(request)))

    def update(self, run_id: str, **fields) -> None:
        """Set columns of a run (``summary`` as a dict)."""
        if "summary" in fields:
            fields["summary"] = json.dumps(fields["summary"])
        cols = ", ".join(f"{k} = ?" for k in fields)
        with self._lock:
            self._db.execute(f"UPDATE runs SET {cols} WHERE id = ?",  # noqa: S608 - fixed names
                             (*fields.values(), run_id))

    def get(self, run_id: str) -> dict | None:
        """One run's row (request and summary decoded), or None."""
        with self._lock:
            cur = self._db.execute("SELECT * FROM runs WHERE id = ?", (run_id,))
            row = cur.fetchone()
            names = [d[0] for d in cur.description]
        return None if row is None else self._decode(dict(zip(names, row, strict=True)))

    def list(self, limit: int = 500) -> list[dict]:
        """The newest runs first (without their requests)."""
        with self._lock:
            cur = self._db.execute("SELECT * FROM runs ORDER BY created DESC LIMIT ?", (limit,))
            names = [d[0] for d in cur.description]
            rows = cur.fetchall()
        out = []
        for row in rows:
            item = self._decode(dict(zip(names, row, strict=True)))
            item.pop("request")
            out.append(item)
        return out

    def delete(self, run_id: str) -> bool:
        """Remove a run and its file; False if there was none."""
        with self._lock:
            cur = self._db.execute("DELETE FROM runs WHERE id = ?", (run_id,))
        self.path(run_id).unlink(missing_ok=True)
        return cur.rowcount > 0

    @staticmethod
    def _decode(row: dict) -> dict:
        row["request"] = json.loads(row["request"])
        row["summary"] = json.loads(row["summary"])
        row.pop("file", None)
        return row

    def close(self) -> None:
        """Close the index."""
        with self._lock:
            self._db.close()
