"""The one numba decorator of ROBI: its options, and a cache key over every compiled source.

numba checks a cached function against the time stamp of its own file only. A function that
inlines code from other files (the integrator inlines the models' right-hand sides, the
controlled loop and the sweep inline the integrator) would keep stale machine code after one of
those files changed. So every compiled function of the package is cached in one folder named by
a hash of *every* file that compiles (found recursively: each imports this module), and a change
to any of them gives a new folder.

Every module that compiles imports :func:`jit` from here; nothing else in the package calls
``numba.njit`` (a test holds this).

Only the package's own specialisations are cached: a function compiled for a type defined
outside the package (a model a user registers from a script, see :mod:`robi.protocol`) is
compiled in that process and not written to the shared index, which every later process would
have to unpickle — and could not, without the user's module.
"""

from __future__ import annotations

import hashlib
import pickle
from collections.abc import Callable

import numba
from numba.core import sigutils
from numba.core.caching import (
    CompileResultCacheImpl,
    FunctionCache,
    IndexDataCacheFile,
    UserProvidedCacheLocator,
)
from numba.core.runtime import rtsys

from robi._cache import MARKER, PACKAGE, cache_dir, cache_key, compiled_sources

__all__ = ["CACHE_DIR", "MARKER", "PACKAGE", "cache_key", "compiled_sources", "jit"]

#: the folder every ROBI kernel is cached in
CACHE_DIR = cache_dir()


def _classes(ty) -> set[str]:
    """Return the modules of the classes (models' constants) a numba type involves."""
    cls = getattr(ty, "instance_class", None)
    found = {cls.__module__} if cls is not None else set()
    for t in getattr(ty, "types", ()):
        found |= _classes(t)
    return found


def _signature_modules(sig) -> list[str]:
    """Return the modules of the classes in a signature's arguments, sorted."""
    args, _ = sigutils.normalize_signature(sig)
    return sorted(set().union(*(_classes(t) for t in args)))


def _foreign(modules: list[str]) -> bool:
    """Whether any of ``modules`` is outside the package (a user's model)."""
    return any(m.partition(".")[0] != __package__ for m in modules)


class _PackageLocator(UserProvidedCacheLocator):
    """The versioned folder, and nowhere else: a read-only one is read, never written.

    numba's own locators fall back, when the folder cannot be written, to the source tree's
    ``__pycache__`` (or a user-wide cache), keyed by each file's time stamp alone: code that
    inlines other files' functions could then run stale. Here a folder that cannot be made or
    written is still the one read; what it lacks is compiled in memory for the process.
    """

    def ensure_cache_path(self) -> None:
        try:
            super().ensure_cache_path()
        except OSError:
            pass  # read-only, or not creatable: read what is there, keep the rest in memory


class _PackageCacheImpl(CompileResultCacheImpl):
    _locator_classes = [_PackageLocator]  # noqa: RUF012 - numba's own class attribute


class _PackageCache(FunctionCache):
    """numba's file cache, for the package's own signatures only, one index per model.

    See the module docstring; an index it cannot read is a cache miss, not an error (a
    damaged one, truncated or garbled, is removed and said in one line: it is compiled and
    filed anew). numba
    keeps one index per function, and reading it unpickles every signature filed there: the
    integrator's index would import every model's module (the Whipple bicycle's kernels for a
    ROBI run: 0.1 s). So a specialisation is filed in an index of its own for the modules of
    the classes in its signature.
    """

    _impl_class = _PackageCacheImpl

    def __init__(self, py_func):
        super().__init__(py_func)
        self._files = {"": self._cache_file}

    def _file_for(self, modules: list[str]) -> None:
        """Point numba's cache at the index of the models in ``modules``."""
        tag = hashlib.sha1(" ".join(modules).encode()).hexdigest()[:8] if modules else ""
        if tag not in self._files:
            self._files[tag] = IndexDataCacheFile(
                cache_path=self._cache_path, filename_base=f"{self._impl.filename_base}-{tag}",
                source_stamp=self._impl.locator.get_source_stamp())
        self._cache_file = self._files[tag]  # numba holds its compiler lock around loads/saves

    def load_overload(self, sig, target_context):
        modules = _signature_modules(sig)
        if _foreign(modules):
            return None
        # numba's own load refreshes the whole target context first: it imports every lowering
        # registry there is (numpy's linear algebra and with it scipy.linalg, the random
        # generators, typed containers …), 0.4-0.7 s of each process's start, which machine
        # code from the cache does not use. Only the runtime it allocates with is set up here;
        # a compilation (a cache miss) still refreshes everything (numba's compiler does).
        rtsys.initialize(target_context)
        try:
            self._file_for(modules)
            with self._guard_against_spurious_io_errors():
                return self._load_overload(sig, target_context)
        except (ImportError, AttributeError, ValueError):  # an index of another build
            return None
        except (pickle.UnpicklingError, EOFError) as exc:  # a damaged index or data file
            self._discard(exc)
            return None

    def _discard(self, exc: Exception) -> None:
        """Drop a damaged entry's index, so that it is compiled and filed anew; say so once."""
        import os
        import warnings

        path = self._cache_file._index_path
        try:
            os.remove(path)
        except OSError:
            pass  # gone already, or a read-only cache: compiled in memory only
        warnings.warn(f"a damaged compile-cache entry ({os.path.basename(path)}: "
                      f"{type(exc).__name__}) was discarded; compiling it again", stacklevel=2)

    def save_overload(self, sig, data):
        modules = _signature_modules(sig)
        if not _foreign(modules):
            try:
                self._file_for(modules)
                super().save_overload(sig, data)
            except (ImportError, AttributeError, EOFError, ValueError, pickle.UnpicklingError,
                    OSError):
                pass  # an unreadable index or a read-only cache: kept in memory only


def jit(fn: Callable | None = None, *, inline: bool = False, parallel: bool = False,
        fma: bool = False):
    """Compile ``fn`` with ROBI's numba options.

    Nopython, cached under :data:`CACHE_DIR`, without the GIL, numpy's error model (a
    division by zero gives inf or nan, as in numpy).

    Parameters
    ----------
    fn : callable, optional
        The function; without it, a decorator.
    inline : bool
        Inline it into compiled callers (small hot kernels).
    parallel : bool
        Enable ``numba.prange``.
    fma : bool
        Let LLVM fuse a multiply and an add into one fused multiply-add (one rounding instead
        of two; ``fastmath={"contract"}``, no other fast-math licence): for the long generated
        expressions, 20 % quicker. The last bits of the results then differ from numpy's.

    >>> from robi.arm.kernels import make_work  # a function compiled with it
    >>> make_work._cache._cache_path.startswith(CACHE_DIR)
    True
    """
    def decorate(f: Callable):
        dispatcher = numba.njit(nogil=True, error_model="numpy", parallel=parallel,
                                fastmath={"contract"} if fma else False,
                                inline="always" if inline else "never")(f)
        previous = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = CACHE_DIR  # read when the cache finds its folder
        try:
            dispatcher._cache = _PackageCache(dispatcher.py_func)  # what cache=True would set
        finally:
            numba.config.CACHE_DIR = previous
        return dispatcher

    return decorate if fn is None else decorate(fn)
