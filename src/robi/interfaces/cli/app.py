"""The ``robi`` command line. Bad input exits with status 2 and a one-paragraph message.

The application is assembled here from its command groups, each a module: :mod:`.run`
(simulate, whipple-run, demo), :mod:`.analysis` (model, presets, schema, stability, compare,
whipple), :mod:`.studies` (study, rider-study, control, hands-free, sweep), :mod:`.turns`
(turn, course), :mod:`.optimal` (optimal), :mod:`.serve` and
:mod:`.bicycle` (the ``bicycle`` subcommands); what they share is in :mod:`._common`.
"""

# No ``from __future__ import annotations`` here: typer reads every option's annotation, and
# string annotations cost it an eval and a compile each (40-60 ms of every start-up).
import sys
from typing import Annotated

import typer

# Plain click help, not rich's panels: rich and markdown-it cost ~0.2 s of every start-up
app = typer.Typer(
    add_completion=False,
    rich_markup_mode=None,
    pretty_exceptions_enable=False,
    no_args_is_help=True,
    help="ROBI: bicycle dynamics, the thesis' robot arm and the Whipple bicycle. SI units, "
    "radians.",
)


def _show_version(value: bool) -> None:
    if value:
        from robi._version import __version__

        typer.echo(f"robi {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(version: Annotated[bool, typer.Option(
        "--version", help="print the version and exit", callback=_show_version,
        is_eager=True)] = False) -> None:
    """ROBI: bicycle dynamics, the thesis' robot arm and the Whipple bicycle. SI units, radians."""


# the command groups, each a module of its own (their commands are merged into this app)
from robi.interfaces.cli import analysis, optimal, run, serve, studies, turns, warm  # noqa: E402
from robi.interfaces.cli.bicycle import bicycle_app  # noqa: E402

for _module in (run, analysis, studies, turns, optimal, serve, warm):
    app.add_typer(_module.group)
app.add_typer(bicycle_app, name="bicycle")


def _warn(message, category, filename, lineno, file=None, line=None) -> None:
    """Show a library warning as one line (no source path)."""
    print(f"warning: {message}", file=sys.stderr)


def main() -> None:
    """Entry point of the ``robi`` script."""
    import warnings

    warnings.showwarning = _warn
    try:
        app()
    except KeyboardInterrupt:  # pragma: no cover
        sys.exit(130)
    except OSError as exc:  # an output path that cannot be written is bad input too
        print(f"error: cannot write {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":  # pragma: no cover
    main()
