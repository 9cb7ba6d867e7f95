"""Work spread over forked processes: the map the studies use for their fits and figures.

Fits (MINPACK calling back into Python) and matplotlib's drawing hold the GIL, so threads do
not overlap them. :func:`fork_map` forks helpers that inherit the data as it is (nothing to
pickle on the way in); every process takes the next item from a shared queue (a pipe of item
numbers) as it finishes one, so one slow item does not hold back the items dealt behind it, and
sends its results back through a pipe. It runs serially where ``fork`` is missing, in a
process that already runs other threads (a lock held by one of them would stay held in the
helper), with one core, or when ``ROBI_NO_FORK`` is set. Results are the same either way, in
the order of the items.
"""

from __future__ import annotations

import os
import pickle
import struct
import threading
from collections.abc import Callable, Sequence
from typing import TypeVar

__all__ = ["fork_call", "fork_map", "forking_allowed"]

T = TypeVar("T")
R = TypeVar("R")

#: an item's number in the queue
_TICKET = struct.Struct("<I")
#: what any pipe holds unread (one page; the queue is written before it is read, so a longer
#: one could block: a user over the kernel's pipe quota gets one-page pipes)
_PIPE_BUFFER = 4096


def forking_allowed() -> bool:
    """Tell whether :func:`fork_map` would fork here."""
    return (hasattr(os, "fork") and not os.environ.get("ROBI_NO_FORK")
            and threading.active_count() == 1 and (os.cpu_count() or 1) > 1)


def fork_map(fn: Callable[[T], R], items: Sequence[T], workers: int | None = None,
             progress: Callable[[int], object] | None = None,
             meanwhile: Callable[[], object] | None = None) -> list[R]:
    """Return ``[fn(x) for x in items]``, shared between this process and forked helpers.

    Parameters
    ----------
    fn : callable
        Applied to each item; its results must pickle. An exception in a helper is raised
        here (as it would have been serially).
    items : sequence
        The items.
    workers : int, optional
        Processes in all, this one included (default: the cores, at most the items; with
        ``meanwhile``, one more: a helper on every core while this process does that).
    progress : callable, optional
        Called here with the number of items just finished (by any process), e.g. a tqdm
        bar's ``update``.
    meanwhile : callable, optional
        Called here once the helpers are working, before this process takes items: what the
        caller needs afterwards (an import), overlapping their work. Serially: first.
    """
    items = list(items)
    # while this process runs ``meanwhile`` it takes no items: then every core gets a helper
    idle_here = int(meanwhile is not None)
    n = min(len(items) + idle_here, workers or (os.cpu_count() or 1) + idle_here)
    tick = progress or (lambda k: None)
    if n <= 1 or not forking_allowed():
        if meanwhile is not None:
            meanwhile()
        out = []
        for x in items:
            out.append(fn(x))
            tick(1)
        return out
    if len(items) * _TICKET.size > _PIPE_BUFFER:
        n_queue = None  # more numbers than a pipe holds unread: a fixed share each
    else:  # the queue: every item's number, written before any process reads
        n_queue, queue_w = os.pipe()
        os.write(queue_w, b"".join(_TICKET.pack(i) for i in range(len(items))))
        os.close(queue_w)  # then a read past the last number is the end

    def mine(k: int):
        """Yield the item numbers process ``k`` (0: this one) works on."""
        if n_queue is None:
            yield from range(k, len(items), n)
            return
        while True:
            # numbers written whole (4 bytes, below the pipe's atomic size) are read whole
            ticket = os.read(n_queue, _TICKET.size)
            if not ticket:
                return
            yield _TICKET.unpack(ticket)[0]

    def share(k: int, tick: Callable[[int], None]) -> list:
        values = []
        for i in mine(k):
            values.append((i, fn(items[i])))
            tick(1)
        return values

    children = [_spawn(lambda tick, k=k: share(k, tick)) for k in range(1, n)]

    def helpers_ticked() -> None:
        for *_, tr in children:
            try:
                done = len(os.read(tr, 4096))
            except (BlockingIOError, OSError):
                done = 0
            if done:
                tick(done)

    results: list = [None] * len(items)
    error: BaseException | None = None
    try:
        if meanwhile is not None:
            meanwhile()
        for i in mine(0):
            results[i] = fn(items[i])
            tick(1)
            helpers_ticked()
    except BaseException as exc:  # noqa: BLE001 - after the helpers are collected
        error = exc
        if n_queue is not None:  # the helpers finish the item they hold, then stop
            os.set_blocking(n_queue, False)
            try:
                while os.read(n_queue, 4096):
                    pass
            except BlockingIOError:
                pass
    if n_queue is not None:
        os.close(n_queue)
    answers = _answers(children, tick)
    for pid, _, tr in children:
        os.waitpid(pid, 0)
        os.close(tr)
        kind, value = _loaded(answers[pid])
        if kind == "error":
            error = error or value
        else:
            for i, v in value:
                results[i] = v
    if error is not None:
        raise error
    return results


def fork_call(fn: Callable[[Callable[[int], None]], R],
              meanwhile: Callable[[], object] | None = None,
              progress: Callable[[int], object] | None = None) -> R:
    """Return ``fn(tick)``, computed in a forked helper while this process runs ``meanwhile``.

    Parameters
    ----------
    fn : callable
        Called in the helper with ``tick``: ``tick(k)`` there calls ``progress(k)`` here (a
        tqdm bar's ``update``). Its result must pickle; an exception is raised here.
    meanwhile : callable, optional
        What this process needs afterwards (an import), overlapping the helper's work.
    progress : callable, optional
        Called here with the number of steps the helper has just finished.

    Serially, where :func:`fork_map` would not fork: ``meanwhile()``, then ``fn(progress)``.
    """
    tick = progress or (lambda k: None)
    if not forking_allowed():
        if meanwhile is not None:
            meanwhile()
        return fn(tick)
    pid, r, tr = _spawn(fn)
    error: BaseException | None = None
    try:
        if meanwhile is not None:
            meanwhile()
    except BaseException as exc:  # noqa: BLE001 - after the helper is collected
        error = exc
    answers = _answers([(pid, r, tr)], tick)
    os.waitpid(pid, 0)
    os.close(tr)
    kind, value = _loaded(answers[pid])
    if error is not None:
        raise error
    if kind == "error":
        raise value
    return value


def _spawn(work: Callable[[Callable[[int], None]], object]) -> tuple[int, int, int]:
    """Fork a helper that answers ``work(tick)``; (pid, answer pipe, tick pipe) here.

    In the helper ``tick(k)`` writes k bytes to the tick pipe; its result, or the exception it
    raised, comes back pickled through the answer pipe, and the helper exits at once, never
    running the caller's code after it.
    """
    r, w = os.pipe()
    tr, tw = os.pipe()  # a byte per step done
    pid = os.fork()
    if pid == 0:
        os.close(r)
        os.close(tr)
        try:
            out: tuple = ("ok", work(lambda k=1: os.write(tw, b"." * k) and None))
        except BaseException as exc:  # noqa: BLE001 - re-raised in the parent
            out = ("error", exc)
        _answer_and_exit(w, out)
    os.close(w)
    os.close(tw)
    os.set_blocking(tr, False)
    return pid, r, tr


def _answer_and_exit(w: int, out: tuple) -> None:
    """In a helper: send ``out`` (kind, value) through pipe ``w``, then exit at once."""
    try:
        data = pickle.dumps(out, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception as exc:  # noqa: BLE001 - an unpicklable result or exception
        data = pickle.dumps(("error", RuntimeError(f"{type(exc).__name__}: {exc}")))
    try:
        with os.fdopen(w, "wb") as f:
            f.write(data)
    finally:
        os._exit(0)  # never back into the caller's code, even if the write failed


def _loaded(answer: bytes) -> tuple:
    """Give a helper's (kind, value), or an error if it died before answering."""
    try:
        return pickle.loads(answer)  # noqa: S301 - our own helper's answer
    except Exception:  # noqa: BLE001 - a helper that died before answering
        return "error", RuntimeError("a helper process stopped without answering")


def _answers(children: list[tuple[int, int, int]], tick: Callable[[int], object]
             ) -> dict[int, bytes]:
    """Read every helper's answer, ticking its finished items meanwhile: {pid: bytes}.

    ``children``: (pid, answer pipe, tick pipe) each. Waits on all the pipes at once, so a
    progress bar moves while this process has nothing left to do but wait (before: it moved
    only between this process' own items, then jumped when the answers were read).
    """
    import selectors

    pending = {r: (pid, bytearray()) for pid, r, _ in children}
    ticking = {tr for *_, tr in children}
    answers: dict[int, bytes] = {}
    with selectors.DefaultSelector() as waiting:  # epoll where there is one: no fd limit
        for fd in [*pending, *ticking]:
            waiting.register(fd, selectors.EVENT_READ)
        while pending:
            for key, _ in waiting.select():
                fd = key.fd
                if fd in ticking:
                    try:
                        done = len(os.read(fd, 4096))
                    except BlockingIOError:
                        continue
                    if done:
                        tick(done)
                    else:  # the helper has exited
                        ticking.discard(fd)
                        waiting.unregister(fd)
                    continue
                chunk = os.read(fd, 1 << 20)
                if chunk:
                    pending[fd][1].extend(chunk)
                else:
                    pid, data = pending.pop(fd)
                    waiting.unregister(fd)
                    os.close(fd)
                    answers[pid] = bytes(data)
    for fd in ticking:  # the ticks still unread of helpers that have answered
        try:
            while done := len(os.read(fd, 4096)):
                tick(done)
        except BlockingIOError:
            pass
    return answers
