"""Files written whole or not at all, even when the disk fills or the process is killed.

Every file ROBI saves (runs, figures, bicycle files, the web app's results) goes through
:func:`write_atomic`: the bytes go to a temporary file beside the target, are flushed and
``fsync``-ed, and only then renamed over it (and the folder ``fsync``-ed), so a reader sees the
old file or the new one, never a part. A failed write (a full disk, a lost mount) removes the
temporary file, leaves the old file as it was and raises :class:`SaveError` in words.

Libraries that write through C (libhdf5, matplotlib's PNG writer) never touch the disk here:
they write to memory and the bytes are saved by Python, whose errors are exceptions. (libhdf5
crashed the process when a write on a full disk failed and the file was then closed.)
"""

from __future__ import annotations

import errno
import io
import itertools
import os
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

__all__ = ["TMP_SUFFIX", "SaveError", "describe_os_error", "write_atomic"]

#: the suffix of temporary files (a folder's leftovers after a crash end with it)
TMP_SUFFIX = ".tmp"
_COUNTER = itertools.count()


class SaveError(OSError):
    """A file could not be saved; the previous file (if any) is unchanged.

    ``reason`` says why in words ("the disk is full"); ``str()`` also names the file.
    """

    def __init__(self, path: Path, reason: str, code: int | None = None) -> None:
        super().__init__(code, f"could not save {path.name}: {reason}; the previous file, if "
                               "any, is unchanged")
        self.path, self.reason, self.code = path, reason, code

    def __reduce__(self):
        """Pickle as its arguments (it crosses process boundaries in robi._parallel)."""
        return (SaveError, (self.path, self.reason, self.code))


def describe_os_error(exc: OSError) -> str:
    """Say in words what an operating-system error means for saving (no paths)."""
    words = {errno.ENOSPC: "the disk is full (no space left on the device)",
             errno.EDQUOT: "the disk quota is exceeded",
             errno.EROFS: "the file system is read-only",
             errno.EACCES: "permission denied", errno.EPERM: "permission denied",
             errno.ENOENT: "the folder does not exist",
             errno.EIO: "an input/output error on the device"}
    return words.get(exc.errno, exc.strerror or type(exc).__name__)


def write_atomic(path: str | Path, data: bytes | bytearray | memoryview
                 | Callable[[BinaryIO], None]) -> None:
    """Save ``data`` at ``path`` whole or not at all, flushed to the disk before it appears.

    Parameters
    ----------
    path : str or Path
        The file to (re)place.
    data : bytes or callable
        The file's bytes, or a function that writes them to a binary file object (it is given
        an in-memory buffer, so a library's C code never writes to the disk).

    Raises
    ------
    SaveError
        The file could not be saved (the reason in words); no temporary file is left.
    """
    path = Path(path)
    if callable(data):
        buffer = io.BytesIO()
        data(buffer)
        data = buffer.getbuffer()
    tmp = path.with_name(f".{path.name}.{os.getpid()}-{next(_COUNTER)}{TMP_SUFFIX}")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.fsync(fd)  # the bytes are on the disk before the name points at them
        finally:
            os.close(fd)
        os.replace(tmp, path)
        _fsync_folder(path.parent)
    except OSError as exc:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        raise SaveError(path, describe_os_error(exc), exc.errno) from None


def _fsync_folder(folder: Path) -> None:
    """Make a rename in ``folder`` durable (where the platform allows it)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
