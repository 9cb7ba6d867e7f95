"""The one numba decorator of ROBI: its options, and a cache key over every compiled source.

numba checks a cached function against the time stamp of its own file only. A function that
inlines code from other files (the integrator inlines the models' right-hand sides, the
controlled loop and the sweep inline the integrator) would keep stale machine code after one of
those files changed. So every compiled function of the package is cached in one folder named by
a hash of *every* file that compiles (found recursively: each imports this module), and a change
to any of them gives a new folder.

Every module that compiles imports :func:`jit` from here; nothing else in the package calls
``numba.njit`` (a test holds this).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from pathlib import Path

import numba

__all__ = ["CACHE_DIR", "cache_key", "compiled_sources", "jit"]

PACKAGE = Path(__file__).parent
#: what a compiling module's source contains (its import of this module)
MARKER = "robi._jit"


def compiled_sources(root: Path = PACKAGE) -> list[Path]:
    """Every ``*.py`` file under ``root`` (recursively) that compiles with :func:`jit`."""
    return sorted(p for p in root.rglob("*.py")
                  if MARKER in p.read_text(encoding="utf-8", errors="replace"))


def cache_key(root: Path = PACKAGE) -> str:
    """A hash of the path and text of every compiled source under ``root`` (hex, 16 digits)."""
    digest = hashlib.sha1()
    for path in compiled_sources(root):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()[:16]


def _cache_dir() -> str:
    base = os.environ.get("NUMBA_CACHE_DIR")
    if base:
        root = Path(base) / "robi"
    else:
        root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "robi" / "numba"
    return str(root / cache_key())


#: the folder every ROBI kernel is cached in
CACHE_DIR = _cache_dir()


def jit(fn: Callable | None = None, *, inline: bool = False, parallel: bool = False):
    """Compile ``fn`` with ROBI's numba options: nopython, cached under :data:`CACHE_DIR`,
    without the GIL, numpy's error model (a division by zero gives inf or nan, as in numpy);
    ``inline=True`` inlines it into compiled callers (small hot kernels), ``parallel=True``
    enables ``numba.prange``.

    >>> from robi.arm.kernels import make_work  # a function compiled with it
    >>> make_work._cache._cache_path.startswith(CACHE_DIR)
    True
    """
    def decorate(f: Callable):
        previous = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = CACHE_DIR  # read when the dispatcher's cache is set up
        try:
            return numba.njit(cache=True, nogil=True, error_model="numpy", parallel=parallel,
                              inline="always" if inline else "never")(f)
        finally:
            numba.config.CACHE_DIR = previous

    return decorate if fn is None else decorate(fn)
