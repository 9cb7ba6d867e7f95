"""Fault injection: what a user sends, or a disk does, never takes the server down or loses a run.

Each test names the finding it guards (issue "Nothing a user sends or a disk does…"); each
failed on the code before the fix.
"""

from __future__ import annotations

import copy
import errno
import json
import os
import sqlite3
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from robi.interfaces.web.app import create_app
from robi.interfaces.web.schemas import LIMITS

BASE = "http://127.0.0.1"
QUICK = {"solver": {"t_end": 0.5, "output_dt": 0.01}, "initial": {"omega0": 40.0}}


@pytest.fixture(scope="module")
def thesis() -> dict:
    with TestClient(create_app(_tmp()), base_url=BASE) as c:
        return c.get("/api/presets/thesis-2006").json()


def _tmp() -> str:
    import tempfile

    return tempfile.mkdtemp(prefix="robi-faults-")


def _client(folder, **kw) -> TestClient:
    return TestClient(create_app(folder, **kw), base_url=BASE)


def _wait(c: TestClient, run_id: str, timeout: float = 120.0) -> dict:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        row = c.get(f"/api/runs/{run_id}?wait=1").json()
        if row["status"] not in ("queued", "running"):
            return row
    raise AssertionError(f"run {run_id} did not finish")


def _run(c: TestClient, bicycle: dict, **extra) -> dict:
    body = {"bicycle": bicycle, **copy.deepcopy(QUICK), **extra}
    r = c.post("/api/runs", json=body)
    assert r.status_code == 202, r.text
    return _wait(c, r.json()["id"])


# ------------------------------------------------------------------ 1. bounded parsing ------
@pytest.mark.parametrize("toml, found", [
    ("a" + ".a" * 20_000 + " = 1", "dotted key"),   # before: 4-6 s and +1.5 GB; 100k: OOM kill
    ("x = " + "[" * 600 + "]" * 600, "nested"),     # before: 500 (RecursionError)
])
def test_toml_that_exhausted_the_server_is_a_quick_422(toml, found):
    with _client(_tmp()) as c:
        r = c.post("/api/bicycle/from-toml", json={"toml": toml})
        assert r.status_code == 422 and found in r.text and "allowed: at most" in r.text
        assert c.get("/api/presets").status_code == 200


# ------------------------------------------------------------------ 6. short inputs ---------
@pytest.mark.parametrize("torque, words", [
    ("-" * 341 + "t", "levels deep"), ("9" * 309, "too large"),
])
def test_short_torque_texts_that_gave_500_are_422(thesis, torque, words):
    with _client(_tmp()) as c:
        r = c.post("/api/runs", json={"bicycle": thesis, "torques": {"lean": torque}})
        assert r.status_code == 422, r.text
        assert r.json()["detail"][0]["loc"] == ["body", "torques", "lean"] and words in r.text


# ------------------------------------------------------------------ 3. done after fsync -----
def test_a_run_is_done_only_after_its_file_is_on_the_disk(thesis, monkeypatch):
    import robi._files as files
    from robi.interfaces.web.store import RunStore

    synced: list[str] = []
    real_fsync = os.fsync

    def fsync(fd):
        synced.append(os.readlink(f"/proc/self/fd/{fd}") if Path("/proc/self/fd").exists()
                      else "?")
        return real_fsync(fd)

    seen: list[tuple[bool, bool]] = []
    real_update = RunStore.update

    def update(self, run_id, **fields):
        if fields.get("status") == "done":
            path = self.path(run_id)
            seen.append((path.exists(), any(s.endswith(".tmp") and path.name in s
                                            for s in synced)))
        return real_update(self, run_id, **fields)

    monkeypatch.setattr(files.os, "fsync", fsync)
    monkeypatch.setattr(RunStore, "update", update)
    with _client(_tmp()) as c:
        for _ in range(5):
            assert _run(c, thesis)["status"] == "done"
    assert seen == [(True, True)] * 5  # the file existed, fsync-ed, when the row said done


# ------------------------------------------------------------------ 2. a full disk ----------
def test_a_write_error_fails_the_run_in_words_and_keeps_every_saved_run(thesis, monkeypatch,
                                                                        tmp_path):
    import robi._files as files

    with _client(tmp_path) as c:
        first = _run(c, thesis)
        saved = (tmp_path / "runs" / f"{first['id']}.nc").read_bytes()
        real_write = os.write

        def full(fd, data):  # the disk fills after a few bytes of each file
            real_write(fd, bytes(data[:100]))
            raise OSError(errno.ENOSPC, "No space left on device")

        monkeypatch.setattr(files.os, "write", full)
        row = _run(c, thesis)
        assert row["status"] == "failed"
        # its results, in memory before the save failed, are not served (they are nowhere)
        assert c.get(f"/api/runs/{row['id']}/data").status_code == 409
        assert row["message"] == ("The results could not be saved: the disk is full (no space "
                                  "left on the device).")
        r = c.get(f"/api/runs/{first['id']}/download/csv")
        assert r.status_code == 409 and "disk is full" in r.text
        monkeypatch.undo()
        assert not list((tmp_path / "runs").glob("*.tmp")) and \
            not list((tmp_path / "runs").glob(".*"))
        assert (tmp_path / "runs" / f"{first['id']}.nc").read_bytes() == saved
        assert c.get(f"/api/runs/{first['id']}/data").status_code == 200
        assert _run(c, thesis)["status"] == "done"  # space again: runs are saved again


def test_a_start_on_a_full_disk_serves_the_stored_runs_and_says_why_none_can_be_saved(
        thesis, tmp_path, monkeypatch):
    with _client(tmp_path) as c:
        run_id = _run(c, thesis)["id"]
    from robi.interfaces.web import store as store_module

    real = store_module.RunStore._connect

    def full(self):
        raise sqlite3.OperationalError("database or disk is full")

    monkeypatch.setattr(store_module.RunStore, "_connect", full)
    with _client(tmp_path) as c:  # before: the start's UPDATE failed with a traceback
        health = c.get("/api/health").json()
        assert not health["ok"] and "disk is full" in health["problem"]
        assert [r["id"] for r in c.get("/api/runs").json()] == [run_id]
        assert c.get(f"/api/runs/{run_id}/data").status_code == 200
        r = c.post("/api/runs", json={"bicycle": thesis, **QUICK})
        assert r.status_code == 409 and "disk is full" in r.text
    monkeypatch.setattr(store_module.RunStore, "_connect", real)


def test_health_reflects_the_disk_now_and_new_runs_wait_for_space(thesis, tmp_path,
                                                                  monkeypatch):
    """A nearly full disk: health says so at once, in words (it said ok until a run failed),
    new runs are refused (409) while stored ones are served, and all is well again once
    space is freed."""
    from collections import namedtuple

    from robi.interfaces.web import store as store_module

    usage = namedtuple("usage", "total used free")
    free = {"bytes": 10 * 2**30}
    real = store_module.shutil.disk_usage
    monkeypatch.setattr(store_module.shutil, "disk_usage",
                        lambda path: usage(100 * 2**30, 0, free["bytes"]))
    with _client(tmp_path) as c:
        run_id = _run(c, thesis)["id"]
        assert c.get("/api/health").json()["ok"]
        free["bytes"] = 2**20  # 1 MiB left
        health = c.get("/api/health").json()
        assert not health["ok"] and "1.0 MiB free" in health["problem"]
        r = c.post("/api/runs", json={"bicycle": thesis, **QUICK})
        assert r.status_code == 409 and "new runs are refused" in r.text
        assert c.get(f"/api/runs/{run_id}/data").status_code == 200
        free["bytes"] = 10 * 2**30
        assert c.get("/api/health").json()["ok"]
        assert c.post("/api/runs", json={"bicycle": thesis, **QUICK}).status_code == 202
    monkeypatch.setattr(store_module.shutil, "disk_usage", real)


_FULL_DISK_SCRIPT = r"""
import json, os, subprocess, sys, time
from pathlib import Path
disk = Path(sys.argv[1])
subprocess.run(["mount", "-t", "tmpfs", "-o", "size=6m", "tmpfs", str(disk)], check=True)
from fastapi.testclient import TestClient
from robi.interfaces.web.app import create_app
bike = json.loads(sys.argv[2])
out = {}
def wait(c, rid):
    while True:
        row = c.get(f"/api/runs/{rid}?wait=1").json()
        if row["status"] not in ("queued", "running"):
            return row
def submit(c):
    r = c.post("/api/runs", json={"bicycle": bike, "solver": {"t_end": 2.0, "output_dt": 0.001}})
    return wait(c, r.json()["id"]) if r.status_code == 202 else {"status": r.status_code,
                                                                   "message": r.text}
data = disk / "data"
with TestClient(create_app(data), base_url="http://127.0.0.1") as c:
    first = submit(c)
    saved = (data / "runs" / f"{first['id']}.nc").read_bytes()
    # fill the disk, unbuffered: a buffered file would retry its last partial write on closing
    with open(disk / "filler", "wb", buffering=0) as f:
        try:
            while True:
                f.write(b"\0" * 65536)
        except OSError:
            pass
    out["while_full"] = [submit(c) for _ in range(4)]
    out["list_status"] = c.get("/api/runs").status_code
    out["first_data"] = c.get(f"/api/runs/{first['id']}/data").status_code
with TestClient(create_app(data), base_url="http://127.0.0.1") as c:  # a start on a full disk
    out["health"] = c.get("/api/health").json()
    out["listed"] = [r["id"] for r in c.get("/api/runs").json()]
cli = subprocess.run([sys.executable, "-m", "robi", "simulate", "--t-end", "2", "--output-dt",
                      "0.001", "-o", str(disk / "cli.nc")], capture_output=True, text=True)
out["cli"] = [cli.returncode, cli.stderr[-500:]]
out["first_kept"] = (data / "runs" / f"{first['id']}.nc").read_bytes() == saved
out["first_id"] = first["id"]
out["leftovers"] = sorted(p.name for p in (data / "runs").iterdir()
                          if p.name.endswith(".tmp") or p.name.startswith("."))
out["cli_leftovers"] = sorted(p.name for p in disk.iterdir() if p.name.endswith(".tmp"))
(disk / "filler").unlink()
with TestClient(create_app(data), base_url="http://127.0.0.1") as c:
    out["after"] = submit(c)["status"]
print("RESULT" + json.dumps(out))
"""


def _namespace_command() -> list[str] | None:
    """A way to mount a small tmpfs here: as root, or in a user namespace; None if neither."""
    import shutil
    import subprocess

    probe = "d=$(mktemp -d) && mount -t tmpfs -o size=1m tmpfs $d && umount $d"
    for prefix in ([], ["unshare", "--user", "--map-root-user", "--mount"]):
        if prefix and shutil.which("unshare") is None:
            continue
        if subprocess.run([*prefix, "sh", "-c", probe], capture_output=True).returncode == 0:
            return [*prefix, "unshare", "--mount"] if not prefix else prefix
    return None


@pytest.mark.slow
def test_a_really_full_disk_neither_crashes_the_server_nor_the_cli_nor_loses_a_run(
        thesis, tmp_path):
    """A 6 MB tmpfs that fills: before, libhdf5 segfaulted the server (5/5) and the CLI (3/3)."""
    import subprocess
    import sys

    prefix = _namespace_command()
    if prefix is None:
        pytest.skip("no way to mount a small file system here (needs root or user namespaces)")
    disk = tmp_path / "disk"
    disk.mkdir()
    proc = subprocess.run([*prefix, sys.executable, "-c", _FULL_DISK_SCRIPT, str(disk),
                           json.dumps(thesis)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.split("RESULT", 1)[1])
    for row in out["while_full"]:  # each refused or failed in words; none crashed the server
        assert row["status"] == 409 or (row["status"] == "failed"
                                        and "disk is full" in row["message"]), row
    assert out["list_status"] == 200 and out["first_data"] == 200
    assert out["first_kept"] and out["leftovers"] == [] and out["cli_leftovers"] == []
    assert out["first_id"] in out["listed"]
    assert out["health"]["ok"] is False or out["health"]["problem"] is None
    code, err = out["cli"]
    assert code == 2 and "disk is full" in err and "Traceback" not in err, err
    assert out["after"] == "done"


# ------------------------------------------------------------------ 5. delete races ---------
def test_delete_evicts_the_cache_and_leaves_no_file(thesis, tmp_path):
    with _client(tmp_path) as c:
        ids = []
        for _ in range(10):
            r = c.post("/api/runs", json={"bicycle": thesis, **QUICK})
            ids.append(r.json()["id"])
        for run_id in ids:
            _wait(c, run_id)
            assert c.get(f"/api/runs/{run_id}/data").status_code == 200  # now in memory
            assert c.delete(f"/api/runs/{run_id}").status_code == 200
            # before: the deleted run's data was still served from memory (30/30)
            assert c.get(f"/api/runs/{run_id}/data").status_code == 404
            assert c.get(f"/api/runs/{run_id}/scene").status_code == 404
        assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == []


@pytest.mark.slow
def test_delete_during_a_first_download_leaves_no_file(thesis, tmp_path):
    with _client(tmp_path) as c:
        ids = [c.post("/api/runs", json={"bicycle": thesis, **QUICK}).json()["id"]
               for _ in range(8)]
        for run_id in ids:
            _wait(c, run_id)
        codes: list[int] = []

        def download(run_id, fmt):
            codes.append(c.get(f"/api/runs/{run_id}/download/{fmt}").status_code)

        threads = []
        for k, run_id in enumerate(ids):
            t = threading.Thread(target=download, args=(run_id, "png" if k % 2 else "csv"))
            t.start()
            time.sleep(0.005 * k)
            threads.append(t)
            assert c.delete(f"/api/runs/{run_id}").status_code == 200
        for t in threads:
            t.join()
        assert set(codes) <= {200, 404}
        # before: the CSV or PNG a download made stayed behind (6/15)
        assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == []


# ------------------------------------------------------------------ 7. damaged files --------
def _three_runs(thesis, folder) -> list[dict]:
    with _client(folder) as c:
        rows = [_run(c, thesis, name=f"run {k}") for k in range(3)]
        return [c.get(f"/api/runs/{r['id']}").json() for r in rows]


@pytest.mark.parametrize("damage", ["garbled", "truncated", "emptied", "removed"])
@pytest.mark.slow
def test_the_index_is_rebuilt_from_the_results_files(thesis, tmp_path, damage):
    rows = _three_runs(thesis, tmp_path)
    index = tmp_path / "runs.sqlite"
    assert not (tmp_path / "runs.sqlite-wal").exists() or \
        (tmp_path / "runs.sqlite-wal").stat().st_size == 0  # folded in at shutdown
    if damage == "garbled":
        data = bytearray(index.read_bytes())
        data[0:4096] = np.random.default_rng(1).bytes(4096)
        index.write_bytes(bytes(data))
    elif damage == "truncated":
        index.write_bytes(index.read_bytes()[:1500])
    elif damage == "emptied":
        db = sqlite3.connect(index)
        db.execute("DELETE FROM runs")
        db.commit()
        db.close()
    else:
        index.unlink()
    with _client(tmp_path) as c:  # before: a traceback at start, or every run hidden
        listed = {r["id"]: r for r in c.get("/api/runs").json()}
        assert set(listed) == {r["id"] for r in rows}
        for row in rows:
            again = c.get(f"/api/runs/{row['id']}").json()
            assert again == row  # name, status, message, summary and request as they were
            assert c.get(f"/api/runs/{row['id']}/data").status_code == 200
        repairs = c.get("/api/health").json()["repairs"]
        assert any("3 run(s)" in line for line in repairs), repairs
        if damage in ("garbled", "truncated"):
            assert any("moved aside" in line for line in repairs)
            assert list(tmp_path.glob("runs.sqlite.damaged-*"))


def test_a_damaged_results_file_is_refused_not_served(thesis, tmp_path):
    with _client(tmp_path) as c:
        good, cut, garbled = (_run(c, thesis)["id"] for _ in range(3))
    runs = tmp_path / "runs"
    data = (runs / f"{cut}.nc").read_bytes()
    (runs / f"{cut}.nc").write_bytes(data[: len(data) // 2])
    data = bytearray((runs / f"{garbled}.nc").read_bytes())
    middle = len(data) // 2
    data[middle:middle + 4096] = np.random.default_rng(2).bytes(4096)
    (runs / f"{garbled}.nc").write_bytes(bytes(data))
    with _client(tmp_path) as c:
        assert c.get(f"/api/runs/{good}/data").status_code == 200
        for run_id in (cut, garbled):
            for what in ("data", "scene", "download/csv", "download/png"):
                r = c.get(f"/api/runs/{run_id}/{what}")
                # before: bare 500s, or wrong values served silently
                assert r.status_code == 409, (what, r.status_code, r.text)
                assert "cannot be read" in r.text and "/" not in r.json()["detail"].split(
                    "served: ", 1)[1].split(" (")[0]


@pytest.mark.slow
def test_every_4kb_of_garbage_in_a_results_file_is_detected(thesis, tmp_path):
    """Fletcher-32 on every array and HDF5's checksummed metadata: no damage reads as data."""
    from robi.integrate.result import DamagedFile, read_netcdf

    with _client(tmp_path) as c:
        run_id = _run(c, thesis)["id"]
    path = tmp_path / "runs" / f"{run_id}.nc"
    original = read_netcdf(path)
    data = path.read_bytes()
    rng = np.random.default_rng(3)
    detected = same = 0
    for offset in range(0, len(data), 2048):
        damaged = bytearray(data)
        damaged[offset:offset + 4096] = rng.bytes(len(damaged[offset:offset + 4096]))
        path.write_bytes(bytes(damaged))
        try:
            run = read_netcdf(path)
        except DamagedFile:
            detected += 1
            continue
        same_attrs = run.attrs.keys() == original.attrs.keys() and all(
            a == b or (a != a and b != b)  # NaN (t_event of a run that did not fall) is NaN
            for a, b in ((run.attrs[k], original.attrs[k]) for k in original.attrs))
        assert all(np.array_equal(run[k], original[k], equal_nan=True)
                   for k in original.variables) and same_attrs, offset
        same += 1
    assert detected > 0 and detected + same == len(range(0, len(data), 2048))


# ------------------------------------------------------------------ 8. amplification -------
def test_the_results_cache_is_bounded_in_bytes():
    from robi.integrate.result import Run
    from robi.interfaces.web.jobs import Jobs
    from robi.interfaces.web.store import RunStore

    jobs = Jobs(RunStore(_tmp()), workers=2)
    big = 3 * 2**20
    for k in range(40):  # before: 32 runs kept whatever their size (40 large runs: 1.0 GB)
        run = Run({"x": (("time",), np.zeros(big // 8), {})},
                  {"time": (("time",), np.arange(big // 8, dtype=float), {})}, {})
        jobs.remember(f"{k:016x}", run, max_bytes=20 * 2**20)
        assert jobs.cached_bytes <= 20 * 2**20
    assert len(jobs.results) == 3 and jobs.cached_bytes == 3 * 2 * big
    jobs.remember("huge", Run({}, {"time": (("time",), np.zeros(2**22), {})}, {}),
                  max_bytes=20 * 2**20)
    assert "huge" not in jobs.results  # larger than the whole cache: read from its file


def test_the_cache_accounting_never_goes_below_zero():
    """A run grows after it is remembered (its costly outputs are computed on first read):
    counted out by what it held then, it took more away than it had brought, and the count
    went negative (−2,080,608 after failed saves: issue 33), so the bound was no longer kept."""
    from robi.integrate.result import Run
    from robi.interfaces.web.jobs import Jobs
    from robi.interfaces.web.store import RunStore

    jobs = Jobs(RunStore(_tmp()), workers=2)
    for k in range(3):
        run = Run({"x": (("time",), np.zeros(1000), {})},
                  {"time": (("time",), np.arange(1000.0), {})}, {})
        jobs.remember(f"{k:016x}", run)
        run.add("later", ("time",), np.zeros(100_000), "computed on first read", "1")
    jobs.remember("0" * 15 + "1", Run({}, {"time": (("time",), np.zeros(10), {})}, {}))
    jobs.forget("0" * 16)
    jobs.remember("f" * 16, Run({}, {"time": (("time",), np.zeros(10), {})}, {}), keep=1)
    assert jobs.cached_bytes == 80 and list(jobs.results) == ["f" * 16]
    jobs.forget("f" * 16)
    assert jobs.cached_bytes == 0


def test_expensive_analyses_are_capped(thesis, monkeypatch):
    import robi.study.compare as compare_module

    gate, entered = threading.Event(), threading.Semaphore(0)
    real = compare_module.compare

    def slow(*args, **kwargs):
        entered.release()
        gate.wait(30)
        return real(*args, **kwargs)

    monkeypatch.setattr(compare_module, "compare", slow)
    n = LIMITS["analyses_at_once"]
    with _client(_tmp()) as c:
        codes: list[int] = []

        def ask():
            codes.append(c.post("/api/stability", json={"bicycle": thesis, "points": 5})
                         .status_code)

        threads = [threading.Thread(target=ask) for _ in range(n)]
        for t in threads:
            t.start()
        for _ in range(n):
            assert entered.acquire(timeout=30)
        r = c.post("/api/stability", json={"bicycle": thesis, "points": 5})
        assert r.status_code == 429 and r.headers["retry-after"] == "1"
        assert f"allowed: at most {n} at once" in r.text
        assert c.get("/api/presets").status_code == 200  # other requests are answered
        gate.set()
        for t in threads:
            t.join()
        assert codes == [200] * n
    r = None


def test_a_controlled_stability_request_is_bounded(thesis):
    with _client(_tmp()) as c:
        body = {"bicycle": thesis, "points": 2000, "controller": {"kind": "lqr"}}
        r = c.post("/api/stability", json=body)  # before: 12 s of CPU for 0.9 kB
        assert r.status_code == 422 and "allowed: at most 400" in r.text


@pytest.mark.parametrize("name, words", [
    ("x" * 121, "at most 120 characters"), ("a\x00b", "printable"), ("a\nb", "printable")])
def test_bicycle_names_are_bounded_and_printable(thesis, name, words):
    bike = {**thesis, "name": name}
    with _client(_tmp()) as c:
        r = c.post("/api/runs", json={"bicycle": bike})  # before: 900k-character names taken
        assert r.status_code == 422 and words in r.text
        assert r.json()["detail"][0]["loc"][:3] == ["body", "bicycle", "name"] or \
            "name" in r.text


def test_the_run_list_is_paged(thesis, tmp_path):
    with _client(tmp_path) as c:
        ids = [_run(c, thesis, name=f"r{k}")["id"] for k in range(5)]
        r = c.get("/api/runs?limit=2")
        assert r.status_code == 200 and len(r.json()) == 2
        assert r.headers["x-total-count"] == "5"
        seen, url = [], "/api/runs?limit=2"
        while url:
            page = c.get(url)
            seen += [row["id"] for row in page.json()]
            link = page.headers.get("link")
            url = link.split(">", 1)[0].lstrip("<") if link else None
        assert seen == ids[::-1]  # every run once, newest first (before: silently 500 at most)


# ------------------------------------------------------------------ 9. smaller -------------
@pytest.mark.parametrize("host, code", [
    ("127.0.0.1:8000", 200), ("localhost", 200), ("[::1]:8000", 200), ("LOCALHOST:1", 200),
    ("evil.example", 400), ("127.0.0.1.evil.example", 400), ("", 400)])
def test_only_loopback_host_names_are_answered(host, code):
    with _client(_tmp()) as c:
        r = c.get("/api/presets", headers={"host": host})
        assert r.status_code == code, r.text
        if code == 400:
            assert "is not allowed; allowed: 127.0.0.1, ::1, localhost" in r.text


def test_any_host_when_asked():
    with _client(_tmp(), allowed_hosts=("*",)) as c:
        assert c.get("/api/presets", headers={"host": "robi.lab.example"}).status_code == 200


def test_a_chunked_body_over_the_limit_is_413():
    def body():
        for _ in range(20):
            yield b" " * 60_000

    with _client(_tmp()) as c:
        r = c.post("/api/bicycle/from-toml", content=body(),
                   headers={"content-type": "application/json"})
        assert r.status_code == 413 and "allowed: at most 1000000 bytes" in r.text  # before: 400
        r = c.post("/api/bicycle/from-toml", content=iter([b'{"toml": ', b'"x = 1"}']),
                   headers={"content-type": "application/json"})
        # a chunked body within the limit reaches the route whole: "x = 1" is no bicycle
        assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "toml"]


def test_solver_edges(thesis):
    with _client(_tmp()) as c:
        r = c.post("/api/runs", json={"bicycle": thesis,
                                      "solver": {"t_end": 10.0, "output_dt": 1e-4}})
        assert r.status_code == 202  # exactly 100,000 intervals (before: refused)
        c.post(f"/api/runs/{r.json()['id']}/cancel")
        r = c.post("/api/runs", json={"bicycle": thesis,
                                      "solver": {"t_end": 0.005, "output_dt": 0.01}})
        assert r.status_code == 422 and "longer than t_end" in r.text  # before: 202, then fail


def test_run_messages_say_what_happened_without_class_names_or_paths(thesis, monkeypatch):
    from robi.interfaces.web.jobs import Jobs

    with _client(_tmp()) as c:
        row = _run(c, thesis, torques={"steer": "1/0"})
        assert row["status"] == "done"
        assert row["message"].startswith("A torque became infinite at t = 0 s (steer = inf")

        def broken(req, progress):
            raise RuntimeError("/srv/secret/path/robi.py exploded")

        monkeypatch.setattr(Jobs, "_simulate", staticmethod(broken))
        row = _run(c, thesis)
        assert row["status"] == "failed"
        assert row["message"] == "The run failed unexpectedly; the server's log has the details."


def test_implausible_bicycles_are_refused_with_their_unit(thesis):
    cases = [("gravity", 1e308, "m/s²"), ("rider", {"mass": 1e9}, "rider mass (kg)"),
             ("materials", {"air": 1e-300}, "kg/m³")]
    with _client(_tmp()) as c:
        for key, value, words in cases:
            bike = {**thesis, key: value}
            r = c.post("/api/bicycle/properties", json={"bicycle": bike})
            assert r.status_code == 422 and words in r.text, (key, r.text)


def test_a_read_only_store_changes_nothing_in_its_folder(thesis, tmp_path):
    """A server opened --read-only on a folder another owns: nothing repaired, marked, removed or
    written; new runs and deletions refused in words (issue 33, item 5's option)."""
    from robi._files import TMP_SUFFIX
    from robi.interfaces.web.store import READ_ONLY_WORDS, RunStore, StoreUnavailable

    with _client(tmp_path) as c:
        done = _run(c, thesis)["id"]
    store = RunStore(tmp_path)
    store.add("0123456789abcdef", "going", "robi", {"bicycle": {}})
    store.update("0123456789abcdef", status="running")
    leftover = tmp_path / "runs" / f"x{TMP_SUFFIX}"
    leftover.write_bytes(b"a writer's")
    before = {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*") if p.is_file()}
    viewer = RunStore(tmp_path, read_only=True)
    assert viewer.get("0123456789abcdef")["status"] == "running"  # not marked interrupted
    assert viewer.get(done)["status"] == "done" and leftover.exists()
    for attempt in (lambda: viewer.add("fedcba9876543210", "new", "robi", {}),
                    lambda: viewer.update(done, status="failed"),
                    lambda: viewer.delete(done)):
        with pytest.raises(StoreUnavailable, match="read-only"):
            attempt()
    assert viewer.disk_problem() == READ_ONLY_WORDS and store.path(done).exists()
    viewer.close()
    after = {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*") if p.is_file()}
    assert {p: t for p, t in after.items() if p.suffix not in (".sqlite-shm",)} == \
        {p: t for p, t in before.items() if p.suffix not in (".sqlite-shm",)}
    store.close()
