"""Health and list routes under load, on loopback: ``robi serve`` in a subprocess.

Issue 33, finding 6: 200 concurrent long polls of a run's data (``data?wait=2``) raised
``/api/health``'s p99 from 104 ms to 3.0 s (one poll was dropped), and during a 300-run burst
``/api/presets``' p99 was 14.2 s. Targets: health p99 ≤ 200 ms and presets p99 ≤ 500 ms.

1. Quiet: ``/api/health`` and ``/api/presets``, 200 requests each, one at a time.
2. 200 waiters: a load process holds 200 concurrent ``GET /api/runs/{id}/data?wait=2``
   (every sample: ``max_points=100000``; and ``/api/runs/{id}?wait=2``) on a mix of running
   runs and finished ones of 60,000 samples, each asking again as
   soon as it is answered; meanwhile the latencies of health and presets are measured here.
   A new run is submitted each second; half the waiters poll its row, a quarter its data (all
   wake when its results come, as the page's polls do), a quarter a finished run's data.
3. A 300-run burst: the load process submits 300 runs at once (and long-polls them to the end);
   the same latencies meanwhile.

The load comes from another process, so the prober's clock is not shared with 200 clients.
Prints p50/p99 per phase, failures (any answer not 2xx, dropped connections) and the targets.
Run: ``.venv/bin/python benchmarks/bench_load.py``; ``ROBI_SRC=/other/src`` serves that tree.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time

import httpx

from timing import serve

LOAD = r'''
import asyncio, json, sys, time
import httpx
url, mode, seconds, bike = sys.argv[1], sys.argv[2], float(sys.argv[3]), json.loads(sys.argv[4])
stats = {"ok": 0, "refused": 0, "failed": 0, "errors": {}}

def note(r=None, exc=None):
    if exc is not None:
        k = type(exc).__name__; stats["failed"] += 1
        stats["errors"][k] = stats["errors"].get(k, 0) + 1
    elif r.status_code < 300 or r.status_code == 409:
        stats["ok"] += 1
    elif r.status_code == 429:  # the queue is full: refused in words, as it should be
        stats["refused"] += 1
    else:
        k = str(r.status_code)
        stats["failed"] += 1
        stats["errors"][k] = stats["errors"].get(k, 0) + 1

async def main():
    limits = httpx.Limits(max_connections=400, max_keepalive_connections=400)
    async with httpx.AsyncClient(base_url=url, timeout=60, limits=limits) as c:
        if mode == "waiters":
            ids = json.loads(sys.argv[5])
            end = time.monotonic() + seconds
            latest = {"id": ids[0]}
            async def submitter():
                # a new run each second: the waiters on it all wake when its results come
                while time.monotonic() < end:
                    r = await c.post("/api/runs", json={"bicycle": bike, "solver": {"t_end": 10.0}})
                    if r.status_code == 202:
                        latest["id"] = r.json()["id"]
                    await asyncio.sleep(1.0)
            async def waiter(k):
                while time.monotonic() < end:
                    # rows of the newest run; data of the newest (all wake at once) or of a
                    # finished one
                    run_id = ids[k % len(ids)] if k % 4 == 1 else latest["id"]
                    path = (f"/api/runs/{run_id}/data?wait=2&max_points=100000" if k % 2
                            else f"/api/runs/{run_id}?wait=2")
                    t0 = time.monotonic()
                    try:
                        note(await c.get(path))
                    except httpx.HTTPError as exc:
                        note(exc=exc)
                        print(repr(exc), path, round(time.monotonic() - t0, 2), file=sys.stderr)
            print("ready", flush=True)
            await asyncio.gather(submitter(), *(waiter(k) for k in range(200)))
        else:
            print("ready", flush=True)
            async def one(k):
                try:
                    r = await c.post("/api/runs", json={"bicycle": bike, "name": f"burst {k}",
                                                        "solver": {"t_end": 5.0}})
                    note(r)
                    if r.status_code != 202:
                        return
                    run_id = r.json()["id"]
                    while True:
                        r = await c.get(f"/api/runs/{run_id}?wait=2")
                        if r.json()["status"] not in ("queued", "running"):
                            break
                except httpx.HTTPError as exc:
                    note(exc=exc)
            await asyncio.gather(*(one(k) for k in range(300)))
    print(json.dumps(stats), flush=True)

asyncio.run(main())
'''


def _probe(url: str, stop: threading.Event, out: dict[str, list[float]],
           failures: list[str]) -> None:
    with httpx.Client(base_url=url, timeout=60) as c:
        while not stop.is_set():
            for path in ("/api/health", "/api/presets"):
                t = time.perf_counter()
                try:
                    r = c.get(path)
                    if r.status_code != 200:
                        failures.append(f"{path} {r.status_code}")
                except httpx.HTTPError as exc:
                    failures.append(f"{path} {type(exc).__name__}")
                    continue
                out[path].append(time.perf_counter() - t)
            time.sleep(0.02)


def _quantiles(values: list[float]) -> str:
    if len(values) < 2:
        return "no answers"
    q = statistics.quantiles(values, n=100)
    return f"p50 {q[49] * 1e3:7.1f} ms  p99 {q[98] * 1e3:7.1f} ms  ({len(values)} requests)"


def _phase(name: str, url: str, load: list[str] | None, seconds: float) -> dict:
    out: dict[str, list[float]] = {"/api/health": [], "/api/presets": []}
    failures: list[str] = []
    stop = threading.Event()
    proc = None
    if load is not None:
        proc = subprocess.Popen([sys.executable, "-c", LOAD, url, *load], stdout=subprocess.PIPE,
                                text=True)
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(0.5)  # the load under way
    prober = threading.Thread(target=_probe, args=(url, stop, out, failures))
    prober.start()
    if proc is not None:
        stats = json.loads(proc.stdout.readline())
        proc.wait(600)
    else:
        time.sleep(seconds)
        stats = {"ok": 0, "refused": 0, "failed": 0, "errors": {}}
    stop.set()
    prober.join()
    print(f"{name}:")
    for path, values in out.items():
        print(f"   {path:14s} {_quantiles(values)}")
    print(f"   load: {stats['ok']} answered, {stats['refused']} refused (429), "
          f"{stats['failed']} failed {stats['errors'] or ''}; "
          f"probe failures: {len(failures)} {failures[:3]}")
    return {p: statistics.quantiles(v, n=100)[98] for p, v in out.items() if len(v) > 1}


def main() -> None:
    env = dict(os.environ)
    if os.environ.get("ROBI_SRC"):
        env["PYTHONPATH"] = os.environ["ROBI_SRC"]
    data = tempfile.mkdtemp(prefix="robi-bench-load-")
    proc, url = serve(data, env)
    try:
        bike = httpx.get(f"{url}/api/presets/robi-components").json()
        done = [httpx.post(f"{url}/api/runs", json={"bicycle": bike, "name": f"done {k}",
                                                    "solver": {"t_end": 120.0,
                                                               "output_dt": 0.002}}).json()["id"]
                for k in range(4)]
        for run_id in done:
            while httpx.get(f"{url}/api/runs/{run_id}?wait=2", timeout=60).json()["status"] in (
                    "queued", "running"):
                pass
        _phase("1. quiet", url, None, 6.0)
        long_runs = [httpx.post(f"{url}/api/runs", timeout=60, json={
            "bicycle": bike, "name": f"long {k}",
            "solver": {"t_end": 120.0, "rtol": 1e-13, "atol": 1e-14},
            "initial": {"omega0": 40.0}}).json()["id"] for k in range(2)]
        waiters = _phase("2. 200 long-poll waiters (10 s)", url,
                         ["waiters", "10", json.dumps(bike), json.dumps(done + long_runs)], 0)
        for run_id in long_runs:
            httpx.post(f"{url}/api/runs/{run_id}/cancel")
        burst = _phase("3. a 300-run burst", url, ["burst", "0", json.dumps(bike)], 0)
        worst_health = max(waiters.get("/api/health", 0), burst.get("/api/health", 0))
        worst_presets = max(waiters.get("/api/presets", 0), burst.get("/api/presets", 0))
        print(f"targets: health p99 {worst_health * 1e3:.0f} ms (≤ 200), presets p99 "
              f"{worst_presets * 1e3:.0f} ms (≤ 500) on {os.cpu_count()} cores")
    finally:
        proc.kill()
        proc.wait(10)


if __name__ == "__main__":
    main()
