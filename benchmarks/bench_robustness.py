"""What hostile or careless input costs the server, on loopback: ``robi serve`` in a subprocess.

1. A bicycle file with one dotted key of 20,000 parts (40 kB): the bare parser
   (:func:`tomllib.loads`, what the server used before) against ROBI's bounded reading
   (:meth:`robi.Bicycle.from_toml`): wall time and peak Python memory, side by side, and the
   server's answer time and RSS growth for ``POST /api/bicycle/from-toml``.
2. ``GET /api/presets`` latency (p50, p99) while 200 runs are submitted at once.
3. The done window: for 30 runs, how long before the row says ``done`` the results file was
   complete on the disk (positive: the file came first, as it must).

Run: ``.venv/bin/python benchmarks/bench_robustness.py``. With ``ROBI_SRC=/other/src`` the
server runs that source tree instead (to measure an older commit the same way).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import tempfile
import threading
import time
import tomllib
import tracemalloc
from pathlib import Path

import httpx

from timing import serve


def _serve(data: str) -> tuple[subprocess.Popen, str]:
    env = dict(os.environ)
    if os.environ.get("ROBI_SRC"):
        env["PYTHONPATH"] = os.environ["ROBI_SRC"]
    return serve(data, env)


def _rss(pid: int) -> float:
    """Resident memory of a process (MB)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def _peak(fn) -> tuple[float, float]:
    """(seconds, peak MB of Python allocations) of fn()."""
    tracemalloc.start()
    t = time.perf_counter()
    try:
        fn()
    except Exception:  # noqa: BLE001, S110 - a refusal is what is being timed
        pass
    wall = time.perf_counter() - t
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    return wall, peak


def main() -> None:
    from robi.bicycle import Bicycle

    text = "a" + ".a" * 20_000 + " = 1"
    bare = _peak(lambda: tomllib.loads(text))
    ours = _peak(lambda: Bicycle.from_toml(text))
    print(f"1. a 20,000-part dotted key ({len(text) / 1000:.0f} kB):")
    print(f"   tomllib.loads        {bare[0] * 1e3:9.1f} ms  peak {bare[1]:8.1f} MB")
    print(f"   Bicycle.from_toml    {ours[0] * 1e3:9.3f} ms  peak {ours[1]:8.3f} MB  (refused)")
    print(f"   ratio                {bare[0] / ours[0]:9.0f}×       {bare[1] / ours[1]:8.0f}×")

    data = tempfile.mkdtemp(prefix="robi-bench-")
    proc, url = _serve(data)
    try:
        bike = httpx.get(f"{url}/api/presets/thesis-2006").json()
        before = _rss(proc.pid)
        t = time.perf_counter()
        r = httpx.post(f"{url}/api/bicycle/from-toml", json={"toml": text}, timeout=600)
        wall = time.perf_counter() - t
        print(f"   server: {r.status_code} in {wall * 1e3:.0f} ms, RSS {before:.0f} → "
              f"{_rss(proc.pid):.0f} MB")

        lat: list[float] = []
        stop = threading.Event()

        def poll() -> None:
            with httpx.Client(timeout=60) as c:
                while not stop.is_set():
                    t0 = time.perf_counter()
                    c.get(f"{url}/api/presets")
                    lat.append(time.perf_counter() - t0)

        poller = threading.Thread(target=poll)
        poller.start()
        ids: list[str] = []

        def submit(k: int) -> None:
            r = httpx.post(f"{url}/api/runs", json={"bicycle": bike, "name": f"b{k}",
                                                   "solver": {"t_end": 5.0}}, timeout=120)
            if r.status_code == 202:
                ids.append(r.json()["id"])

        burst = [threading.Thread(target=submit, args=(k,)) for k in range(200)]
        for th in burst:
            th.start()
        for th in burst:
            th.join()
        for run_id in ids:
            while httpx.get(f"{url}/api/runs/{run_id}?wait=2", timeout=60).json()["status"] in (
                    "queued", "running"):
                pass
        stop.set()
        poller.join()
        q = statistics.quantiles(lat, n=100)
        print(f"2. GET /api/presets during a 200-run burst ({len(ids)} accepted): p50 "
              f"{q[49] * 1e3:.0f} ms, p99 {q[98] * 1e3:.0f} ms over {len(lat)} requests")

        windows = []
        for _ in range(30):
            run_id = httpx.post(f"{url}/api/runs", json={"bicycle": bike, "solver": {
                "t_end": 1.0}}).json()["id"]
            path = Path(data) / "runs" / f"{run_id}.nc"
            file_at = done_at = None
            while done_at is None:
                if file_at is None and path.exists():
                    file_at = time.perf_counter()
                if httpx.get(f"{url}/api/runs/{run_id}").json()["status"] != "running" and \
                        httpx.get(f"{url}/api/runs/{run_id}").json()["status"] != "queued":
                    done_at = time.perf_counter()
                    if file_at is None and path.exists():
                        file_at = done_at
            windows.append((done_at - file_at) * 1e3 if file_at is not None else float("-inf"))
        early = sum(w < 0 for w in windows)
        print(f"3. done window over 30 runs: the file was complete before 'done' in "
              f"{30 - early}/30 (median lead {statistics.median(windows):.1f} ms); 'done' "
              f"before the file: {early}/30")
    finally:
        proc.kill()
        proc.wait(10)


if __name__ == "__main__":
    main()
