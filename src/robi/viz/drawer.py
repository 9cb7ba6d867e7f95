"""Run figures drawn in a helper process: a server's PNG downloads off its own threads.

A threaded server (``robi serve``) cannot fork to draw a figure in two processes at once
(:func:`robi.viz.plots.save_figure`'s ``processes``: a fork copies locks other threads may
hold), and drawing on a server thread holds the GIL for a third of a second, while the page's
other requests wait. :class:`Drawer` starts ``python -m robi.viz.drawer`` once (a new
interpreter: safe from any thread); the helper imports matplotlib, draws the empty panels of
the next figure ahead (:func:`robi.viz.plots.warm_up`) and, single-threaded, draws each
figure asked for in two processes. It answers with the PNG's bytes; the caller saves them.

Whatever happens to the helper (not started yet, busy with another figure, stopped, too slow,
or failing), :meth:`Drawer.png` answers None and the caller draws the figure itself, as before.
Every wait on the helper has a deadline: the request is written without blocking (a stopped
helper that reads nothing fills the pipe), the helper says it has the request at once
(:data:`STALL` seconds at most, else it is taken for stopped), and the figure comes within the
drawer's ``timeout``; a helper past a deadline is killed and the next figure starts a new one.

The messages, both ways: an 8-byte big-endian length, then a pickle (the helper is our own
child and the only writer of what is unpickled).
"""

from __future__ import annotations

import logging
import os
import pickle
import select
import signal
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

__all__ = ["Drawer"]

log = logging.getLogger("robi.viz")

_HEADER = struct.Struct(">Q")
#: the largest message either way (bytes): a bigger run is drawn by the caller
MAX_MESSAGE = 256 * 2**20
#: helpers that may fail (stop, hang, answer nonsense) before the caller draws every figure
MAX_FAILURES = 3
#: seconds a request may take to be written and acknowledged: the helper reads it at once, or
#: after drawing the next figure's empty panels (well under a second)
STALL = 10.0


class Drawer:
    """A helper process that draws run figures as PNG (:func:`robi.viz.plots.model_run_png`).

    Parameters
    ----------
    timeout : float
        Seconds to wait for one figure once the helper has it; past that the helper is
        stopped (and started again for the next figure) and the caller draws this one.
    command : list of str, optional
        The helper's command (default: this Python, ``-m robi.viz.drawer``).
    """

    def __init__(self, timeout: float = 30.0, command: list[str] | None = None) -> None:
        self.timeout = timeout
        self.command = command or [sys.executable, "-m", "robi.viz.drawer"]
        self._proc: subprocess.Popen | None = None
        self._ready = False
        self._lock = threading.Lock()
        self.drawn = 0  # figures the helper has drawn (for tests and logs)
        self.failures = 0  # helpers stopped; after MAX_FAILURES none is started again

    def start(self) -> None:
        """Start the helper (it imports matplotlib and says when it is ready); at once."""
        with self._lock:
            self._start()

    def _start(self) -> None:
        if self._proc is not None:
            if self._proc.poll() is None:
                return
            self._stop()  # it has stopped by itself
        if self.failures >= MAX_FAILURES:
            return
        src = str(Path(__file__).resolve().parents[2])  # robi's own tree, wherever it is
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(
            p for p in (src, os.environ.get("PYTHONPATH", "")) if p)}
        try:
            self._proc = subprocess.Popen(self.command, stdin=subprocess.PIPE,
                                          stdout=subprocess.PIPE, env=env, close_fds=True)
            os.set_blocking(self._proc.stdin.fileno(), False)  # written by _write, with a deadline
        except OSError as exc:  # no process to be had: the caller draws
            log.warning("the figure helper could not start: %s", exc)
            self._proc = None
        self._ready = False

    def png(self, run, title: str | None = None) -> bytes | None:
        """Return the PNG of ``run``'s standard figure, or None: draw it yourself.

        None when the helper is busy with another figure, not ready yet (it is started if it
        is not running), fails, or takes longer than ``timeout`` (it is then stopped; after
        :data:`MAX_FAILURES` such helpers, none is started again).
        """
        if not self._lock.acquire(blocking=False):
            return None
        try:
            self._start()
            proc = self._proc
            if proc is None or not self._wait_ready(proc):
                return None
            message = pickle.dumps((run, title), protocol=pickle.HIGHEST_PROTOCOL)
            if len(message) > MAX_MESSAGE:
                return None
            try:
                stall = min(STALL, self.timeout)
                _write(proc.stdin.fileno(), _HEADER.pack(len(message)) + message,
                       time.monotonic() + stall)
                if pickle.loads(_receive(proc.stdout, time.monotonic() + stall)) != (  # noqa: S301
                        "got", None):
                    raise pickle.UnpicklingError("the helper did not acknowledge the figure")
                kind, body = pickle.loads(_receive(proc.stdout, time.monotonic()  # noqa: S301
                                                   + self.timeout))
            except (OSError, EOFError, TimeoutError, pickle.UnpicklingError) as exc:
                log.warning("the figure helper stopped (%s): drawing here", exc)
                self._stop()
                return None
            if kind != "png":  # the helper could not draw it: the caller says why
                log.warning("the figure helper failed: %s", body)
                return None
            self.drawn += 1
            return body
        finally:
            self._lock.release()

    def _wait_ready(self, proc: subprocess.Popen) -> bool:
        """Tell whether the helper has said it is ready (without waiting for it)."""
        if not self._ready:
            ready, _, _ = select.select([proc.stdout], [], [], 0)
            if not ready:
                return False
            try:
                self._ready = pickle.loads(_receive(proc.stdout, time.monotonic()  # noqa: S301
                                                    + self.timeout)) == ("ready", None)
            except (OSError, EOFError, TimeoutError, pickle.UnpicklingError):
                self._stop()
                return False
        return self._ready

    def _stop(self, failed: bool = True) -> None:
        proc, self._proc, self._ready = self._proc, None, False
        if proc is None:
            return
        self.failures += failed
        proc.kill()
        proc.wait()
        for pipe in (proc.stdin, proc.stdout):
            try:
                pipe.close()
            except OSError:
                pass

    def close(self) -> None:
        """Stop the helper (waiting for a figure being drawn first, at most its deadlines)."""
        held = self._lock.acquire(timeout=self.timeout + 2 * STALL)
        try:
            self._stop(failed=False)  # past the wait: killed under the drawing thread
        finally:
            if held:
                self._lock.release()


def _send(pipe, message: bytes) -> None:
    pipe.write(_HEADER.pack(len(message)))
    pipe.write(message)
    pipe.flush()


def _write(fd: int, data: bytes, deadline: float) -> None:
    """Write all of ``data`` to the non-blocking ``fd`` by ``deadline`` (time.monotonic)."""
    view = memoryview(data)
    while view:
        left = deadline - time.monotonic()
        if left <= 0 or not select.select([], [fd], [], left)[1]:
            raise TimeoutError("the helper does not read its requests")
        try:
            view = view[os.write(fd, view[:1 << 20]):]
        except BlockingIOError:
            continue


def _read(fd: int, n: int, deadline: float) -> bytes:
    """Exactly ``n`` bytes from ``fd`` by ``deadline`` (time.monotonic)."""
    parts, got = [], 0
    while got < n:
        left = deadline - time.monotonic()
        if left <= 0 or not select.select([fd], [], [], left)[0]:
            raise TimeoutError("no answer in time")
        chunk = os.read(fd, min(n - got, 1 << 20))
        if not chunk:
            raise EOFError("the helper has stopped")
        parts.append(chunk)
        got += len(chunk)
    return b"".join(parts)


def _receive(pipe, deadline: float) -> bytes:
    fd = pipe.fileno()
    (size,) = _HEADER.unpack(_read(fd, _HEADER.size, deadline))
    if size > MAX_MESSAGE:
        raise pickle.UnpicklingError(f"a message of {size} bytes; allowed: {MAX_MESSAGE}")
    return _read(fd, size, deadline)


def main() -> None:
    """Run the helper: answer figure requests on stdin with PNG bytes on stdout, until EOF."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the server's Ctrl-C is the server's
    out = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # anything printed goes to the log, never into the answers
    source = sys.stdin.buffer
    from robi.viz import plots

    for layout in plots.WARM_LAYOUTS:
        plots.warm_up(layout, keep=1)
    _send(out, pickle.dumps(("ready", None)))
    while True:
        header = source.read(_HEADER.size)
        if len(header) < _HEADER.size:
            return  # the server has gone
        (size,) = _HEADER.unpack(header)
        run, title = pickle.loads(source.read(size))  # noqa: S301 - our own parent's
        _send(out, pickle.dumps(("got", None)))
        try:
            answer = ("png", plots.model_run_png(run, title, processes=2))
        except Exception as exc:  # noqa: BLE001 - reported; the caller draws and says why
            answer = ("error", f"{type(exc).__name__}: {exc}")
        _send(out, pickle.dumps(answer, protocol=pickle.HIGHEST_PROTOCOL))
        layout = plots.layout_of(run)
        if layout in plots.WARM_LAYOUTS:  # the next figure's panels, while the server saves
            plots.warm_up(layout, keep=1)


if __name__ == "__main__":
    main()
