"""``robi serve`` in a subprocess: runs survive SIGKILL; 20 concurrent runs all succeed."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

pytestmark = pytest.mark.slow  # the whole file: `make check` leaves it out

ROBI = str(Path(sys.executable).with_name("robi"))


def _serve(data: Path, *extra: str) -> tuple[subprocess.Popen, str]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([ROBI, "serve", "--port", str(port), "--data-dir", str(data),
                             *extra], stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    end = time.monotonic() + 60
    while time.monotonic() < end:
        try:
            if httpx.get(url + "/api/limits", timeout=1).status_code == 200:
                return proc, url
        except httpx.HTTPError:
            time.sleep(0.1)
    proc.kill()
    raise AssertionError(proc.stdout.read().decode())


def _wait(url: str, run_id: str) -> dict:
    for _ in range(400):
        row = httpx.get(f"{url}/api/runs/{run_id}", params={"wait": 0.5}, timeout=10).json()
        if row["status"] not in ("queued", "running"):
            return row
    raise AssertionError("run did not finish")


def test_runs_survive_sigkill(tmp_path):
    proc, url = _serve(tmp_path)
    try:
        bike = httpx.get(f"{url}/api/presets/thesis-2006").json()
        done = httpx.post(f"{url}/api/runs", json={"bicycle": bike, "name": "kept"}).json()["id"]
        assert _wait(url, done)["status"] == "done"
        # a run still going when the server dies
        going = httpx.post(f"{url}/api/runs", json={
            "bicycle": bike, "initial": {"omega0": 5.0, "lean0": 0.05},
            "torques": {"lean": "-4000*lean - 400*lean_rate"},
            "solver": {"t_end": 120, "rtol": 1e-13, "atol": 1e-14, "method": "RK23",
                       "fall_angle": 3.14}}).json()["id"]
        time.sleep(0.2)
        assert httpx.get(f"{url}/api/runs/{going}").json()["status"] in ("queued", "running")
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    proc, url = _serve(tmp_path)
    try:
        rows = {r["id"]: r for r in httpx.get(f"{url}/api/runs").json()}
        assert rows[done]["status"] == "done" and rows[done]["name"] == "kept"
        assert rows[going]["status"] == "interrupted"
        data = httpx.get(f"{url}/api/runs/{done}/data").json()
        assert data["attrs"]["status"] == 1 and len(data["time"]) > 10  # it fell, as before
        assert httpx.get(f"{url}/api/runs/{done}/download/nc").status_code == 200
    finally:
        proc.terminate()
        proc.wait(10)


def test_sigkill_at_chosen_points_of_a_burst_loses_no_saved_run(tmp_path):
    """Killed 0.05 s to 0.8 s into bursts of 30 runs (each writing its file): after every
    restart each run shown done reads back, bit-identical to what was read before, and no
    temporary file is left."""
    proc, url = _serve(tmp_path)
    bike = httpx.get(f"{url}/api/presets/thesis-2006").json()
    seen: dict[str, bytes] = {}
    try:
        for delay in (0.05, 0.2, 0.4, 0.8):
            for k in range(30):
                httpx.post(f"{url}/api/runs", json={
                    "bicycle": bike, "name": f"burst {delay} {k}",
                    "solver": {"t_end": 2.0, "output_dt": 0.001}})
            time.sleep(delay)
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(10)
            proc, url = _serve(tmp_path)
            assert not [p.name for p in (tmp_path / "runs").iterdir()
                        if p.name.endswith(".tmp")]  # leftovers removed at start
            rows = httpx.get(f"{url}/api/runs").json()
            assert all(r["status"] in ("done", "interrupted") for r in rows)
            for row in rows:
                if row["status"] != "done":
                    continue
                r = httpx.get(f"{url}/api/runs/{row['id']}/download/nc")
                assert r.status_code == 200
                if row["id"] in seen:
                    assert r.content == seen[row["id"]]
                seen[row["id"]] = r.content
                assert httpx.get(f"{url}/api/runs/{row['id']}/data?max_points=10"
                                 ).status_code == 200
        assert len(seen) >= 4
    finally:
        proc.kill()
        proc.wait(10)


def test_serve_answers_only_its_own_host_names(tmp_path):
    proc, url = _serve(tmp_path, "--allow-host", "robi.lab.example")
    try:
        port = url.rsplit(":", 1)[1]
        for host, code in ((f"127.0.0.1:{port}", 200), (f"localhost:{port}", 200),
                           (f"robi.lab.example:{port}", 200), ("attacker.example", 400)):
            r = httpx.get(f"{url}/api/limits", headers={"host": host})
            assert r.status_code == code, (host, r.text)
    finally:
        proc.terminate()
        proc.wait(10)


def test_twenty_concurrent_runs_all_succeed(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    proc, url = _serve(tmp_path)
    try:
        bike = httpx.get(f"{url}/api/presets/robi-components").json()

        def one(k: int) -> bool:
            r = httpx.post(f"{url}/api/runs", json={"bicycle": bike, "name": f"load {k}",
                                                    "initial": {"omega0": 20.0 + k}}, timeout=30)
            row = _wait(url, r.json()["id"])
            data = httpx.get(f"{url}/api/runs/{row['id']}/data", timeout=30)
            return row["status"] == "done" and data.status_code == 200

        with ThreadPoolExecutor(20) as pool:
            assert all(pool.map(one, range(20)))
        assert len(httpx.get(f"{url}/api/runs").json()) == 20
    finally:
        proc.terminate()
        proc.wait(10)


def test_a_second_server_on_a_data_folder_refuses_naming_the_first(tmp_path):
    """Issue 33, finding 7: two servers ran on one folder; the second marked the first's
    running run interrupted until it finished."""
    first, url = _serve(tmp_path)
    try:
        bike = httpx.get(f"{url}/api/presets/thesis-2006").json()
        slow = {"bicycle": bike, "initial": {"omega0": 5.0, "lean0": 0.05},
                "torques": {"lean": "-4000*lean - 400*lean_rate"},
                "solver": {"t_end": 120, "rtol": 1e-13, "atol": 1e-14, "method": "RK23",
                           "fall_angle": 3.14}}
        going = httpx.post(f"{url}/api/runs", json=slow).json()["id"]
        time.sleep(0.3)
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        try:
            second = subprocess.run([ROBI, "serve", "--port", str(port), "--data-dir",
                                     str(tmp_path)], capture_output=True, text=True, timeout=20)
        except subprocess.TimeoutExpired:
            raise AssertionError("the second server started on the folder") from None
        assert second.returncode == 2 and "Traceback" not in second.stderr, second.stderr
        words = second.stderr
        assert "in use by another ROBI server" in words and f"pid {first.pid}" in words
        assert url in words  # the first's address
        row = httpx.get(f"{url}/api/runs/{going}").json()
        assert row["status"] != "interrupted", row  # going, or ended by itself: not marked
        assert "--read-only" in words
        # or it looks at the first's runs, read-only: served, nothing written or refused late
        done = httpx.post(f"{url}/api/runs", json={"bicycle": bike, "name": "kept",
                                                   "solver": {"t_end": 1.0}}).json()["id"]
        assert _wait(url, done)["status"] == "done"
        viewer, view = _serve(tmp_path, "--read-only")
        try:
            listed = {r["id"]: r for r in httpx.get(f"{view}/api/runs").json()}
            assert listed[done]["status"] == "done" and going in listed
            assert httpx.get(f"{view}/api/runs/{done}/data").json()["samples"] > 10
            csv = httpx.get(f"{view}/api/runs/{done}/download/csv")
            assert csv.status_code == 200 and csv.text.startswith("time")
            assert not list((tmp_path / "runs").glob("*.csv"))  # made aside, not in the folder
            health = httpx.get(f"{view}/api/health").json()
            assert not health["ok"] and "read-only" in health["problem"]
            refused = httpx.post(f"{view}/api/runs", json={"bicycle": bike})
            assert refused.status_code == 409 and "read-only" in refused.text
            assert httpx.delete(f"{view}/api/runs/{done}").status_code == 409
        finally:
            viewer.terminate()
            viewer.wait(30)
        going = httpx.post(f"{url}/api/runs", json=slow).json()["id"]  # going when killed
        time.sleep(0.2)
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait(30)
    # the claim goes with the process, however it ended: a new server starts on the folder
    again, url = _serve(tmp_path)
    try:
        assert httpx.get(f"{url}/api/runs/{going}").json()["status"] == "interrupted"
    finally:
        again.terminate()
        again.wait(30)
