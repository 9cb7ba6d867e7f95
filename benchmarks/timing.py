"""Timing helper shared by the benchmark scripts."""

from __future__ import annotations

import time

import numpy as np


def median_time(fn, repeat: int) -> tuple[float, object]:
    """Median wall time (s) of ``repeat`` calls after one warm-up call, and the last result."""
    fn()  # warm-up (and compilation)
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out
