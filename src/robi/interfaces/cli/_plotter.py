"""A figure drawn beside the simulation: a forked helper imports matplotlib while ROBI runs.

``robi simulate`` spends most of its time importing: numba and its compiled code (about 0.4 s)
and matplotlib (about 0.45 s). They do not depend on each other, so the command forks a helper
process first thing (before any thread exists); the helper imports :mod:`robi.viz.plots` and
builds and draws the figure's empty panels (:func:`robi.viz.plots.warm_up`, half of drawing it)
while the parent simulates, panel by panel until the run comes; then it receives the finished
run through a pipe, draws and saves the figure, and reports back. On a machine with two cores
the imports overlap. Where ``fork`` is not allowed (:func:`robi._parallel.forking_allowed`: no
``fork``, other threads running, one core, or ``ROBI_NO_FORK`` set), the figure is drawn in
the process itself, as before.

The ``robi`` console script forks it before it even imports the command line
(:func:`fork_early`): typer and the parsing of the options take 0.2-0.5 s, which the helper's
imports then overlap too.
"""

from __future__ import annotations

import atexit
import os
import pickle
import select
import signal
from collections.abc import Sequence
from pathlib import Path

from robi._parallel import forking_allowed

__all__ = ["Plotter", "figure_of", "fork_early", "take"]

#: the commands that draw a run's figure, and the model each runs where ``--model`` is not given
MODEL_OF = {"simulate": "robi", "whipple-run": "whipple"}


def figure_of(argv: Sequence[str]) -> str | None:
    """Name the layout of the figure the command ``argv`` draws (robi.models.FIGURE_LAYOUTS).

    Its model's (``--model KIND`` or the command's own), without importing the model; None for
    a command that draws no run figure, or one whose panels are not warmed ahead.
    """
    from robi.models import entry, kinds

    if not argv or argv[0] not in MODEL_OF:
        return None
    kind = MODEL_OF[argv[0]]
    for k, arg in enumerate(argv):
        if arg == "--model" and k + 1 < len(argv):
            kind = argv[k + 1]
        elif arg.startswith("--model="):
            kind = arg.partition("=")[2]
    layout = entry(kind).figure if kind in kinds() else None
    return layout if layout in ("chain", "rolling") else None


class Plotter:
    """Draw one figure of :mod:`robi.viz.plots`, in a helper process when possible.

    Parameters
    ----------
    enabled : bool
        False: no figure will be asked for (no helper is started).
    warm : str, optional
        The kind of figure coming (:func:`robi.viz.plots.warm_up`): the helper prepares its
        panels while it waits.
    """

    def __init__(self, enabled: bool = True, warm: str | None = None) -> None:
        self.pid: int | None = None
        self.warm = warm
        self._send = self._receive = -1
        self._path: Path | None = None
        # the same rule as robi._parallel's: fork only where it is safe and can overlap
        if not enabled or not forking_allowed():
            return
        job_r, job_w = os.pipe()
        res_r, res_w = os.pipe()
        pid = os.fork()
        if pid == 0:  # the helper
            os.close(job_w)
            os.close(res_r)
            _helper(job_r, res_w, warm)
            os._exit(0)  # never returns into the command (no buffers flushed twice)
        os.close(job_r)
        os.close(res_w)
        self.pid, self._send, self._receive = pid, job_w, res_r

    def start(self, name: str, run, path: Path, **kwargs) -> None:
        """Ask for ``robi.viz.plots.<name>(run, path, **kwargs)``: the helper starts drawing.

        Without a helper the figure is drawn here, now. :meth:`result` gives the outcome.
        """
        self._path = Path(path)
        if self.pid is None:
            from robi.viz import plots

            self._local = getattr(plots, name)(run, path, **kwargs)
            return
        with os.fdopen(self._send, "wb") as f:
            pickle.dump((name, run, Path(path), kwargs), f, protocol=pickle.HIGHEST_PROTOCOL)
        self._send = -1

    def result(self) -> Path:
        """Wait for the figure; the path written.

        Raises
        ------
        OSError
            The figure could not be saved (:class:`robi._files.SaveError`).
        """
        path = self._path
        if self.pid is None:
            return self._local
        with os.fdopen(self._receive, "rb") as f:
            try:
                kind, *detail = pickle.load(f)  # noqa: S301 - our own child's answer
            except EOFError:
                kind, detail = "error", ["RuntimeError", "the figure's helper process stopped"]
        self._receive = -1
        os.waitpid(self.pid, 0)
        self.pid = None
        if kind == "ok":
            return Path(detail[0])
        if kind == "save":
            from robi._files import SaveError

            raise SaveError(Path(detail[0] or path), detail[1])
        raise RuntimeError(f"the figure could not be drawn: {detail[0]}: {detail[1]}")

    def close(self) -> None:
        """Let the helper go without a figure (the command ended early).

        A helper that was given no figure is stopped at once (it would finish its imports
        first); one drawing is waited for (it may be writing its file).
        """
        if self.pid is not None and self._send >= 0:
            os.kill(self.pid, signal.SIGKILL)
        for fd in (self._send, self._receive):
            if fd >= 0:
                os.close(fd)
        self._send = self._receive = -1
        if self.pid is not None:
            try:
                os.waitpid(self.pid, 0)
            except ChildProcessError:
                pass
            self.pid = None


_early: Plotter | None = None


def fork_early(argv: Sequence[str]) -> None:
    """Fork the figure's helper now, if the command ``argv`` will draw a figure.

    Called by the console script before it imports the command line. Only a command named
    that draws a run's figure (:func:`figure_of`), without ``--no-plot`` or ``--help``; the
    command takes the helper with :func:`take`, and one it does not take is stopped when the
    process exits.
    """
    global _early
    layout = figure_of(argv)
    if layout is not None and not {"--no-plot", "--help"} & set(argv):
        _early = Plotter(True, warm=layout)
        atexit.register(_drop_early)


def take(enabled: bool, warm: str) -> Plotter:
    """The helper for a figure of kind ``warm``: the one :func:`fork_early` started, or new."""
    global _early
    early, _early = _early, None
    if early is not None:
        if enabled and early.warm == warm and early.pid is not None:
            return early
        early.close()
    return Plotter(enabled=enabled, warm=warm)


def _drop_early() -> None:
    """At exit: stop a helper forked early that no command took (its options were refused)."""
    global _early
    if _early is not None:
        _early.close()
        _early = None


def _helper(job_r: int, res_w: int, warm: str | None) -> None:
    """In the helper: import, prepare the panels, wait for the run, draw, answer."""
    # nothing to say on the terminal (its answer goes through the pipe), and no output stream
    # held open for whoever reads the command's after the command has exited
    null = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):
        os.dup2(null, fd)
    os.close(null)
    try:
        from robi.viz import plots  # the slow import, while the parent simulates

        if warm is not None:
            # until the run comes (or the pipe closes): the parent's run may be ready before
            # the whole figure is warmed, and the rest is drawn faster in two processes
            plots.warm_up(warm, wanted=lambda: bool(select.select([job_r], [], [], 0)[0]))

        with os.fdopen(job_r, "rb") as f:
            try:
                name, run, path, kwargs = pickle.load(f)  # noqa: S301 - from our parent
            except EOFError:  # the command ended without a figure
                return
        # the parent now waits: a second process draws half the panels (the other core)
        answer: tuple = ("ok", str(getattr(plots, name)(run, path, processes=2, **kwargs)))
    except OSError as exc:
        answer = ("save", str(getattr(exc, "path", "") or ""), getattr(exc, "reason", str(exc)))
    except BaseException as exc:  # noqa: BLE001 - reported to the parent, which decides
        answer = ("error", type(exc).__name__, str(exc))
    with os.fdopen(res_w, "wb") as f:
        pickle.dump(answer, f)
