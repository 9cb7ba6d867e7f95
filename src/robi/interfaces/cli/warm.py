"""``warm``: compile ROBI's numerical code ahead of the first run.

``make run`` and ``make test`` run it after setting up.
"""

# No ``from __future__ import annotations`` here: typer reads every option's annotation.
import time

import typer

#: this group's commands, merged into :data:`robi.interfaces.cli.app.app`
group = typer.Typer(rich_markup_mode=None)


@group.command()
def warm() -> None:
    """Compile (or load) the code of every kind of run, for every model, once per version.

    A fresh install compiles each kind of run on its first use (a minute or more on a small
    machine); afterwards it is loaded from the cache in milliseconds. This does it now, saying
    what it compiles, so that no first run waits (or, in the server, runs into its time limit).
    """
    from robi._cache import cache_dir, is_filled
    from robi.study.warm import warm as compile_all

    filled = is_filled()
    if not filled:
        typer.echo(f"robi: compiling ROBI's numerical code for this machine, once per version "
                   f"(kept in {cache_dir()}):", err=True)
    t0 = time.perf_counter()

    def said(done: int, total: int, what: str) -> None:
        if what and not filled:
            typer.echo(f"  {done + 1} of {total}: {what}", err=True)

    times = compile_all(said)
    typer.echo(f"ready: {len(times)} kinds of run compiled or loaded in "
               f"{time.perf_counter() - t0:.1f} s")
