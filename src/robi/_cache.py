"""Where ROBI's compiled code is kept: the folder and its key, without importing numba.

:mod:`robi._jit` caches every compiled function of the package in one folder named by a hash of
every file that compiles (see there). The command line asks whether that folder holds anything
yet before it imports numba, to say that the first runs will compile.
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

__all__ = ["MARKER", "PACKAGE", "cache_dir", "cache_key", "compiled_sources", "is_filled"]

PACKAGE = Path(__file__).parent
#: what a compiling module's source contains (its import of this module)
MARKER = "robi._jit"


def compiled_sources(root: Path = PACKAGE) -> list[Path]:
    """Every ``*.py`` file under ``root`` (recursively) that compiles with :func:`robi._jit.jit`."""
    return sorted(p for p in root.rglob("*.py")
                  if MARKER in p.read_text(encoding="utf-8", errors="replace"))


def cache_key(root: Path = PACKAGE) -> str:
    """Hash the path and text of every compiled source under ``root`` (16 hex digits)."""
    digest = hashlib.sha1()
    for path in compiled_sources(root):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()[:16]


def cache_dir() -> str:
    """Return the folder this version's compiled code is kept in (see :mod:`robi._jit`)."""
    return _cache_dir(os.environ.get("NUMBA_CACHE_DIR"), os.environ.get("XDG_CACHE_HOME"))


@functools.cache
def _cache_dir(base: str | None, xdg: str | None) -> str:
    # once a process: the command line asks before robi._jit does (the key reads ~100 files)
    if base:
        root = Path(base) / "robi"
    else:
        root = Path(xdg or Path.home() / ".cache") / "robi" / "numba"
    return str(root / cache_key())


def is_filled(folder: str | None = None) -> bool:
    """Whether ``folder`` (default :func:`cache_dir`) holds compiled code already."""
    root = Path(folder or cache_dir())
    return root.is_dir() and any(root.glob("*/*.nbi"))
