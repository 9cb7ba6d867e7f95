"""Where a study's cases run: here (forked processes, else threads) or on a Dask cluster.

A study cuts its work into cases (a controller on one bicycle over the speeds, a chunk of
sweep runs) and hands them to :func:`run_tasks`. Without a scheduler they run on this machine
(:func:`robi._parallel.fork_map`, or threads where it cannot fork: the compiled loops release
the GIL); with ``scheduler="local"`` on a Dask cluster started here (loopback only), or with an
address on an existing cluster (``dask scheduler`` / ``dask worker``). Dask sends the function
and each case with cloudpickle, so a case may carry a model and a closure its options.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

from robi._parallel import fork_map, forking_allowed

__all__ = ["dask_client", "run_tasks"]

T = TypeVar("T")
R = TypeVar("R")


def dask_client(scheduler: str, timeout: float = 10.0):
    """Connect to ``scheduler`` ("local": start a cluster of 2 processes on loopback).

    Returns (client, cluster); the cluster (None for an address) is this caller's to close. An
    address that does not answer within ``timeout`` (s) is said in words (ValueError).
    """
    if not (isinstance(scheduler, str) and 0 < len(scheduler) <= 500):
        raise ValueError(f"scheduler = {str(scheduler)[:100]!r}: allowed: 'local' or a Dask "
                         "scheduler address (tcp://host:port)")
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ValueError(f"scheduler = {scheduler!r}: a Dask cluster needs the sweep extra: "
                         "pip install 'robi[sweep]'") from None

    if scheduler == "local":
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                               dashboard_address=None, processes=True)
        return Client(cluster), cluster
    try:
        return Client(scheduler, timeout=timeout), None
    except (OSError, TimeoutError, ValueError) as exc:
        raise ValueError(f"scheduler = {scheduler!r}: no Dask scheduler answers there "
                         f"({exc})") from None


def run_tasks(fn: Callable[[T], R], tasks: Sequence[T], scheduler: str | None = None,
              workers: int | None = None, progress: Callable[[int], object] | None = None,
              meanwhile: Callable[[], object] | None = None, threads: bool = True) -> list[R]:
    """Return ``[fn(t) for t in tasks]``, in order, computed here or on a Dask cluster.

    Parameters
    ----------
    fn : callable
        Applied to each task; its results must pickle.
    tasks : sequence
        The cases, dearest first (they start in this order).
    scheduler : str, optional
        None (here), "local" (a Dask cluster on this machine) or a Dask scheduler address.
    workers : int, optional
        Processes here (:func:`robi._parallel.fork_map`); on a cluster, its workers.
    progress : callable, optional
        Called with the number of tasks just finished.
    meanwhile : callable, optional
        Called here while the tasks run (an import the caller needs afterwards).
    threads : bool
        Here, where it cannot fork: threads (True) or one task after another.
    """
    if scheduler is None:
        if forking_allowed() or not threads:  # processes: the Python parts overlap as well
            return fork_map(fn, tasks, workers, progress=progress, meanwhile=meanwhile)
        if meanwhile is not None:
            meanwhile()
        with ThreadPoolExecutor(workers or max(1, os.cpu_count() or 1)) as pool:
            done = []
            for row in pool.map(fn, tasks):  # the compiled loops release the GIL
                done.append(row)
                if progress is not None:
                    progress(1)
            return done
    from distributed import as_completed

    client, cluster = dask_client(scheduler)
    try:
        futures = client.map(fn, list(tasks), pure=False)
        order = {f.key: k for k, f in enumerate(futures)}
        if meanwhile is not None:
            meanwhile()
        out: list = [None] * len(futures)
        for future in as_completed(futures):
            out[order[future.key]] = future.result()
            if progress is not None:
                progress(1)
        return out
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
