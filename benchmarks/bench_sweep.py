"""A sweep of 1,000 ten-second trajectories: the compiled parallel batch beside one
``robi.simulate`` call at a time (thesis-2006, ω0 from 10 to 100 rad/s, DOP853, 1e-9).
Run: ``make bench`` or ``.venv/bin/python benchmarks/bench_sweep.py``.
"""

from __future__ import annotations

import numba
import numpy as np

import robi
from robi.sweep import run_batch
from timing import median_time

N, T_END = 1000, 10.0


def main() -> None:
    model = robi.RobiModel(robi.load("thesis-2006"))
    Y0 = np.zeros((N, 6))
    Y0[:, 5] = np.linspace(10.0, 100.0, N)
    t_batch, _ = median_time(lambda: run_batch(model, Y0, T_END), 5)

    def one_at_a_time():
        for w in Y0[:, 5]:
            robi.simulate(model, T_END, w, method="DOP853", rtol=1e-9, atol=1e-9)

    t_loop, _ = median_time(one_at_a_time, 1)
    print(f"sweep of {N} ten-second trajectories (thesis-2006, DOP853, rtol = atol = 1e-9)")
    print(f"  robi.sweep batch ({numba.get_num_threads()} threads)   {t_batch:8.3f} s")
    print(f"  robi.simulate one at a time      {t_loop:8.3f} s")
    print(f"  ratio: {t_loop / t_batch:.1f}x")


if __name__ == "__main__":
    main()
