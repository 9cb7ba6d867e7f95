"""A sweep of 1,000 ten-second trajectories: the compiled parallel batch beside one
``robi.simulate`` call at a time (thesis-2006, ω0 from 10 to 100 rad/s, DOP853, 1e-9).
Run: ``make bench`` or ``.venv/bin/python benchmarks/bench_sweep.py``.
"""

from __future__ import annotations

import numba
import numpy as np

import robi
from robi.study.sweep import run_batch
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

    # the same sweep on a Dask cluster on this machine, started and warmed before timing
    from distributed import Client, LocalCluster

    from robi.study.sweep import sweep

    bike = model.bicycle
    grid = {"omega0": Y0[:, 5].tolist()}
    with LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        address = client.scheduler.address
        t_dask, _ = median_time(lambda: sweep(bike, grid, t_end=T_END, scheduler=address,
                                              chunk_size=N // 4), 3)
    print(f"sweep of {N} ten-second trajectories (thesis-2006, DOP853, rtol = atol = 1e-9)")
    print(f"  robi.study.sweep batch here ({numba.get_num_threads()} threads) {t_batch:8.3f} s")
    print(f"  robi.study.sweep on a 2-worker Dask cluster  {t_dask:8.3f} s")
    print(f"  robi.simulate one at a time            {t_loop:8.3f} s")
    print(f"  ratios: {t_loop / t_batch:.1f}x here, {t_loop / t_dask:.1f}x on Dask")


if __name__ == "__main__":
    main()
