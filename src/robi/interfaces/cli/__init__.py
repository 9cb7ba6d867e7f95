"""The ``robi`` command line (typer)."""

from robi.interfaces.cli.app import app, main

__all__ = ["app", "main"]
