"""Where a study's cases run: here or on a Dask cluster, the same answers in the same order."""

from __future__ import annotations

import numpy as np
import pytest

from robi.study._tasks import dask_client, run_tasks

pytestmark = pytest.mark.slow  # the whole file: `make check` leaves it out


def _case(task):
    k, scale = task
    return k, scale * np.arange(3.0)


TASKS = [(k, 0.5 * k) for k in range(7)]


@pytest.mark.parametrize("threads", [True, False])
def test_here_it_is_a_map_in_order(threads, monkeypatch):
    monkeypatch.setenv("ROBI_NO_FORK", "1")  # threads, or one after another
    ticks = []
    got = run_tasks(_case, TASKS, progress=ticks.append, threads=threads)
    assert [k for k, _ in got] == list(range(7)) and sum(ticks) == 7
    np.testing.assert_array_equal(got[3][1], [0.0, 1.5, 3.0])


def test_on_a_local_dask_cluster_the_same_in_order():
    ticks, seen = [], []
    got = run_tasks(_case, TASKS, scheduler="local", progress=ticks.append,
                    meanwhile=lambda: seen.append(1))
    here = [_case(t) for t in TASKS]
    assert [k for k, _ in got] == [k for k, _ in here] and sum(ticks) == 7 and seen == [1]
    for (_, a), (_, b) in zip(got, here, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(("scheduler", "message"), [
    ("tcp://127.0.0.1:9", "no Dask scheduler answers there"),
    ("x" * 600, "allowed: 'local' or a Dask scheduler address"),
])
def test_a_scheduler_that_is_not_there_is_said_in_words(scheduler, message):
    with pytest.raises(ValueError, match=message):
        dask_client(scheduler, timeout=1.0)
