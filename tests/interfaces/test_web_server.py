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

ROBI = str(Path(sys.executable).with_name("robi"))


def _serve(data: Path) -> tuple[subprocess.Popen, str]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([ROBI, "serve", "--port", str(port), "--data-dir", str(data)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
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
