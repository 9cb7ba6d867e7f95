"""The installed package's version (``0+unknown`` from a source tree that was never installed)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("robi")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"
