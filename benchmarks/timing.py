"""Helpers shared by the benchmark scripts: a median wall time, and ``robi serve`` started."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROBI = str(Path(sys.executable).with_name("robi"))


def serve(data: str, env: dict | None = None) -> tuple[subprocess.Popen, str]:
    """Start ``robi serve`` on a free loopback port with its runs in ``data``; (process, URL)."""
    import httpx

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([ROBI, "serve", "--port", str(port), "--data-dir", data],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    url = f"http://127.0.0.1:{port}"
    for _ in range(600):
        try:
            if httpx.get(url + "/api/limits", timeout=1).status_code == 200:
                return proc, url
        except httpx.HTTPError:
            time.sleep(0.1)
    proc.kill()
    raise RuntimeError("robi serve did not start")


def median_time(fn, repeat: int) -> tuple[float, object]:
    """Median wall time (s) of ``repeat`` calls after one warm-up call, and the last result."""
    fn()  # warm-up (and compilation)
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out
