"""The ``robi`` command line (typer): the application is :data:`robi.interfaces.cli.app.app`.

This package imports nothing more itself: :func:`main` (the console script) forks the figure's
helper of a command that draws one before it imports typer
(:func:`robi.interfaces.cli._plotter.fork_early`).
"""

from __future__ import annotations

import sys

__all__ = ["main", "version_text"]


def version_text() -> str:
    """What ``robi --version`` prints."""
    from robi._version import __version__

    return f"robi {__version__}"


def main() -> None:
    """Run the ``robi`` command line on ``sys.argv``."""
    if sys.argv[1:] == ["--version"]:  # without typer's import and command tree (0.2 s)
        print(version_text())
        return
    from robi.interfaces.cli._plotter import fork_early

    fork_early(sys.argv[1:])
    from robi.interfaces.cli.app import main as run

    run()
