"""robi._parallel.fork_map: the same results as a loop, in order, with errors raised here."""

from __future__ import annotations

import os
import threading

import pytest

from robi._files import SaveError
from robi._parallel import fork_map, forking_allowed


def _pid_and_square(x: int) -> tuple[int, int]:
    return os.getpid(), x * x


def test_results_are_those_of_a_loop_in_order(monkeypatch):
    items = list(range(23))
    if not forking_allowed():
        pytest.skip("fork is not allowed here (threads running, one core or no fork)")
    out = fork_map(_pid_and_square, items)
    assert [v for _, v in out] == [x * x for x in items]
    assert len({pid for pid, _ in out}) == min(len(items), os.cpu_count())  # it did fork
    monkeypatch.setenv("ROBI_NO_FORK", "1")
    assert {pid for pid, _ in fork_map(_pid_and_square, items)} == {os.getpid()}


def test_an_error_in_a_helper_is_raised_here():
    def fail_on_odd(x: int) -> int:
        if x % 2:
            raise SaveError(__import__("pathlib").Path("f.png"), "the disk is full")
        return x

    with pytest.raises(SaveError, match="could not save f.png: the disk is full"):
        fork_map(fail_on_odd, [0, 1, 2, 3])


def test_no_fork_while_other_threads_run():
    stop = threading.Event()
    worker = threading.Thread(target=stop.wait)
    worker.start()
    try:
        assert not forking_allowed()
        assert {pid for pid, _ in fork_map(_pid_and_square, range(6))} == {os.getpid()}
    finally:
        stop.set()
        worker.join()
