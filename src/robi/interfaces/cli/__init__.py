"""The ``robi`` command line (typer): the application is :data:`robi.interfaces.cli.app.app`.

This package imports nothing more itself: :func:`main` (the console script) forks the figure's
helper of a command that draws one before it imports typer
(:func:`robi.interfaces.cli._plotter.fork_early`).
"""

from __future__ import annotations

import atexit
import gc
import sys

__all__ = ["main"]


def main() -> None:
    """Run the ``robi`` command line on ``sys.argv``."""
    if sys.argv[1:] == ["--version"]:  # without typer's import and command tree (0.2 s)
        from robi._version import __version__  # as the app's own --version option says it

        print(f"robi {__version__}")
        return
    # Registered first, so it runs after every other exit handler: the interpreter's last
    # collections then skip the objects numba, xarray and pandas made (0.25-0.45 s of
    # every command's exit, measured on `robi simulate`); objects are still freed as ever.
    atexit.register(gc.freeze)
    from robi.interfaces.cli._plotter import fork_early

    fork_early(sys.argv[1:])
    from robi.interfaces.cli.app import main as run

    run()
