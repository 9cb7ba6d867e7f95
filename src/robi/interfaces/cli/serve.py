"""``serve``: the web GUI and its JSON API."""

# No ``from __future__ import annotations`` here: typer reads every option's annotation, and
# string annotations cost it an eval and a compile each.
from pathlib import Path
from typing import Annotated

import typer

from robi.interfaces.cli._common import (
    _fail,
)

#: this group's commands, merged into :data:`robi.interfaces.cli.app.app`
group = typer.Typer(rich_markup_mode=None)

#: seconds an idle kept-alive connection stays open: longer than a page's polls are apart, so
#: a client rarely sends a request on a connection the server is closing (it gets no answer)
KEEP_ALIVE_S = 30


@group.command()
def serve(
    host: Annotated[str, typer.Option(help="address to bind (loopback by default)")] = (
        "127.0.0.1"),
    port: Annotated[int, typer.Option(help="TCP port", min=1, max=65535)] = 8000,
    data_dir: Annotated[Path, typer.Option(help="where runs are kept (SQLite index + NetCDF)")] = (
        Path("robi-data")),
    workers: Annotated[int, typer.Option(help="simulation threads (0: one per core, ≥ 2)",
                                         min=0, max=64)] = 0,
    allow_host: Annotated[list[str] | None, typer.Option(
        help="also answer requests for this host name (repeat; '*': any). Loopback names, "
        "and --host itself, are always answered")] = None,
    read_only: Annotated[bool, typer.Option(
        "--read-only", help="open the data folder to read only (another server may own it): "
        "its runs are served, new runs and deletions refused")] = False,
) -> None:
    """The web GUI and its JSON API (OpenAPI at /docs), at http://HOST:PORT/.

    Only requests whose Host header names this server are answered (a page elsewhere that
    rebinds its name to 127.0.0.1 is refused).
    """
    try:
        import uvicorn

        from robi.interfaces.web.app import LOOPBACK_HOSTS, STATIC, create_app
    except ImportError as exc:
        _fail(ValueError(f"robi serve needs the web extra ({exc.name} is missing): "
                         "pip install 'robi[web]'"))

    import sqlite3

    hosts = [*LOOPBACK_HOSTS, host, *(allow_host or [])]
    for name in hosts:
        if len(name) > 253 or not name or any(c.isspace() for c in name):
            _fail(ValueError(f"--allow-host = {name[:60]!r}: allowed: a host name, an address "
                             "or '*'"))
    from robi.interfaces.web.store import FolderInUse, FolderLock

    claim = None
    if not read_only:
        try:  # first: a second server's start would mark the first's running runs interrupted
            claim = FolderLock(data_dir, f"http://{host}:{port}/")
        except FolderInUse as exc:
            _fail(exc)
        except OSError as exc:
            _fail(ValueError(f"--data-dir = {str(data_dir)!r}: cannot be used: {exc}"))
    try:
        app_ = create_app(data_dir, workers or None, warm_up=True, allowed_hosts=hosts,
                          read_only=read_only)
    except (OSError, sqlite3.Error) as exc:
        _fail(ValueError(f"--data-dir = {str(data_dir)!r}: cannot be used: {exc}"))
    problem = app_.state.store.problem
    for line in app_.state.store.repairs:
        typer.echo(f"note: {line}", err=True)
    if problem:
        typer.echo(f"warning: {problem}", err=True)
    if not (STATIC / "index.html").exists():
        typer.echo("note: the front end is not built (make run builds it); serving the API only",
                   err=True)
    typer.echo(f"ROBI at http://{host}:{port}/ (runs in {data_dir})")
    try:
        uvicorn.run(app_, host=host, port=port, log_level="warning",
                    timeout_keep_alive=KEEP_ALIVE_S)
    finally:
        if claim is not None:
            claim.release()
