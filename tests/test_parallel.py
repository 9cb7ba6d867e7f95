"""robi._parallel.fork_map: the same results as a loop, in order, with errors raised here."""

from __future__ import annotations

import os
import threading

import pytest

from robi._files import SaveError
from robi._parallel import fork_map, forking_allowed

#: for tests of what helpers do: with one core nothing forks
_TWO_CORES = pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="one core: nothing forks")


def _pid_and_square(x: int) -> tuple[int, int]:
    return os.getpid(), x * x


def _in_a_fresh_process(body: str, no_fork: str = ""):
    """Run ``body`` (after ``import json, os, time`` and fork_map) in a new interpreter.

    This one may run threads, where fork_map stays serial. Returns what the body printed as
    JSON.
    """
    import json
    import subprocess
    import sys

    code = "import json, os, time\nfrom robi._parallel import fork_map\n" + body
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, "ROBI_NO_FORK": no_fork}, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_results_are_those_of_a_loop_in_order():
    body = ("def f(x):\n    time.sleep(0.02)\n    return os.getpid(), x * x\n"
            "out = fork_map(f, list(range(23)))\n"
            "print(json.dumps([[p for p, _ in out], [v for _, v in out], os.getpid()]))")
    for no_fork in ("", "1"):
        pids, values, parent = _in_a_fresh_process(body, no_fork)
        assert values == [x * x for x in range(23)]
        if no_fork or (os.cpu_count() or 1) == 1:
            assert set(pids) == {parent}
        else:  # it forked: one helper per further core, the parent doing a share too
            assert parent in pids and len(set(pids)) == min(23, os.cpu_count())


def test_a_slow_item_does_not_hold_back_the_items_after_it():
    """Each process takes the next item as it finishes one (before: a fixed share each, and
    the process dealt the slow item also did every other item of its share after it)."""
    pids = _in_a_fresh_process(
        "def f(x):\n    time.sleep(1.0 if x == 0 else 0.01)\n    return os.getpid()\n"
        "print(json.dumps(fork_map(f, list(range(9)), workers=2)))")
    if (os.cpu_count() or 1) > 1:
        assert pids.count(pids[0]) == 1, pids  # the other process did the eight quick ones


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


def test_meanwhile_runs_once_here_while_the_helpers_work():
    body = ("calls = []\n"
            "def f(x):\n    time.sleep(0.05)\n    return os.getpid()\n"
            "pids = fork_map(f, list(range(6)), meanwhile=lambda: calls.append(os.getpid()))\n"
            "print(json.dumps([calls, os.getpid(), pids]))")
    for no_fork in ("", "1"):
        calls, parent, pids = _in_a_fresh_process(body, no_fork)
        assert calls == [parent] and len(pids) == 6


def test_every_core_has_a_helper_while_meanwhile_runs_here():
    # the parent takes no items until meanwhile is done, so on two cores two helpers work
    body = ("os.cpu_count = lambda: 2\n"
            "def f(x):\n    time.sleep(0.05)\n    return os.getpid()\n"
            "pids = fork_map(f, list(range(8)), meanwhile=lambda: time.sleep(0.6))\n"
            "print(json.dumps([os.getpid(), pids]))")
    parent, pids = _in_a_fresh_process(body)
    assert len(pids) == 8 and len(set(pids) - {parent}) == 2


@_TWO_CORES
def test_progress_moves_while_this_process_waits_for_the_helpers():
    """Once its own share is done this process waits on the helpers' pipes and ticks their
    items as they finish (before: one jump when their answers were read)."""
    body = (
        "parent = os.getpid()\n"
        "seen = {}\n"
        "def f(x):\n"
        "    if os.getpid() == parent:\n"
        "        seen['mine'] = time.monotonic()\n"
        "    else:\n"
        "        time.sleep(0.001)\n"
        "    return x\n"
        "ticks = []\n"
        # more items than the queue's pipe holds: a fixed share each, this process' at once
        "out = fork_map(f, list(range(2000)), workers=2,\n"
        "               progress=lambda k: ticks.append((time.monotonic(), k)))\n"
        "late = [k for t, k in ticks if t > seen['mine']]\n"
        "print(json.dumps([out == list(range(2000)), sum(k for _, k in ticks), len(late)]))")
    same, total, late_calls = _in_a_fresh_process(body)
    assert same and total == 2000
    assert late_calls >= 5, late_calls  # before: 1


@_TWO_CORES
def test_a_helper_that_cannot_answer_never_returns_into_the_callers_code():
    """Its answer's write failing (the parent gone), a helper exits; before, the error rose
    out of fork_map in the helper, which then ran the caller's code as a second parent."""
    body = (
        "parent = os.getpid()\n"
        "def f(x):\n"
        "    if os.getpid() != parent:\n"
        "        def broken(*a, **k):\n"
        "            raise BrokenPipeError('the parent is gone')\n"
        "        os.fdopen = broken\n"
        "    else:\n"
        "        time.sleep(0.5)  # the helper takes the other item meanwhile\n"
        "    return x\n"
        "try:\n"
        "    fork_map(f, [0, 1], workers=2)\n"
        "    outcome = 'answered'\n"
        "except Exception as exc:\n"
        "    outcome = type(exc).__name__ + ': ' + str(exc)\n"
        "print(json.dumps([os.getpid() == parent, outcome]), flush=True)\n")
    # before, the helper printed a line of its own too (not one JSON document: refused)
    here, outcome = _in_a_fresh_process(body)
    assert here and "stopped without answering" in outcome, outcome


def test_fork_call_computes_in_a_helper_while_meanwhile_runs_here():
    body = ("from robi._parallel import fork_call\n"
            "calls, ticks = [], []\n"
            "def f(tick):\n"
            "    for k in range(5):\n"
            "        time.sleep(0.02)\n"
            "        tick(1)\n"
            "    tick(2)\n"
            "    return os.getpid(), [x * x for x in range(4)]\n"
            "pid, out = fork_call(f, meanwhile=lambda: calls.append(os.getpid()),\n"
            "                     progress=ticks.append)\n"
            "print(json.dumps([pid, out, calls, os.getpid(), sum(ticks)]))")
    for no_fork in ("", "1"):
        pid, out, calls, parent, ticked = _in_a_fresh_process(body, no_fork)
        assert out == [0, 1, 4, 9] and calls == [parent] and ticked == 7
        assert (pid == parent) == (bool(no_fork) or (os.cpu_count() or 1) == 1)


def test_an_error_in_fork_calls_helper_is_raised_here():
    from robi._parallel import fork_call

    def fail(tick):
        raise SaveError(__import__("pathlib").Path("study.nc"), "the disk is full")

    with pytest.raises(SaveError, match="could not save study.nc: the disk is full"):
        fork_call(fail, meanwhile=lambda: None)
