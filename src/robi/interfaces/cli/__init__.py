"""The ``robi`` command line (typer): the application is :data:`robi.interfaces.cli.app.app`.

This package imports nothing more itself: :func:`main` (the console script) forks the figure's
helper of a command that draws one before it imports typer
(:func:`robi.interfaces.cli._plotter.fork_early`).
"""

from __future__ import annotations

import atexit
import gc
import os
import sys

__all__ = ["main"]

#: the commands that make no Dask array (sweep, rider-study and serve can use a cluster)
NO_DASK = frozenset({"simulate", "whipple-run", "study", "control", "hands-free", "stability",
                     "compare", "demo", "whipple", "model", "warm"})


#: the commands that run compiled code (the first run of a version compiles it; the server
#: warms a run up at its start); model, whipple, stability and compare need none
COMPUTES = frozenset({"simulate", "whipple-run", "study", "control", "hands-free", "demo",
                      "sweep", "rider-study", "serve"})


def _say_if_first_compilation() -> None:
    """Say on stderr that this run compiles, where no compiled code of this version is kept.

    A fresh install's (or upgrade's) first runs compile ROBI's numerical code for the machine:
    a minute or more a command, with nothing else to see; later runs load it in milliseconds.
    Asked without importing numba (:mod:`robi._cache`: 5-10 ms).
    """
    import os

    from robi._cache import cache_dir, is_filled

    folder = cache_dir()
    if not is_filled(folder):
        root = next((p for p in (folder, os.path.dirname(folder), os.path.dirname(
            os.path.dirname(folder))) if os.path.isdir(p)), None)
        if root is None or os.access(root, os.W_OK):
            print(f"robi: compiling ROBI's numerical code for this machine, once per version: "
                  f"the first runs take a few minutes more (kept in {folder})", file=sys.stderr,
                  flush=True)
        else:
            print(f"robi: compiling ROBI's numerical code for this machine: a few minutes more "
                  f"for every command, since the cache folder {root} cannot be written (set "
                  "NUMBA_CACHE_DIR to a folder that can)", file=sys.stderr, flush=True)


def main() -> None:
    """Run the ``robi`` command line on ``sys.argv``."""
    if sys.argv[1:] == ["--version"]:  # without typer's import and command tree (0.2 s)
        from robi._version import __version__  # as the app's own --version option says it

        print(f"robi {__version__}")
        return
    # ROBI's matrices are 10×10 at most, and its parallel work is whole runs: OpenBLAS's own
    # threads only spin beside the runs' processes after each small call (3 s of CPU of a
    # `robi control` on two cores, 1 s of its wall time). Read when numpy loads, which it has
    # not yet; a user's own setting stands.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    if sys.argv[1:2] and sys.argv[1] in NO_DASK and "dask" not in sys.modules:
        # xarray imports dask and dask.array at its first Dataset, where dask is installed,
        # only to ask whether the data are dask arrays (0.7 s, up to 2 s of CPU beside the
        # runs); these commands make none, so dask is marked absent for this process, the
        # import system's own way (a None entry in sys.modules: its import then fails)
        sys.modules["dask"] = None
    # Registered first, so it runs after every other exit handler: the interpreter's last
    # collections then skip the objects numba, xarray and pandas made (0.25-0.45 s of
    # every command's exit, measured on `robi simulate`); objects are still freed as ever.
    atexit.register(gc.freeze)
    from robi.interfaces.cli._plotter import fork_early

    fork_early(sys.argv[1:])
    if sys.argv[1:2] and sys.argv[1] in COMPUTES and not {"--help", "-h"} & set(sys.argv):
        _say_if_first_compilation()
    from robi.interfaces.cli.app import main as run

    run()
