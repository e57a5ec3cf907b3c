"""Atomic text writes: a temporary file beside the target, renamed into place, so a failure leaves
the old file (if any) untouched and no partial output behind."""

from __future__ import annotations

import errno
import os
import tempfile

from viseme_editor.core.errors import InputError


def write_atomic(path: str | os.PathLike[str], data: str) -> None:
    """Write ``data`` (UTF-8) to ``path`` through a temporary file beside it, renamed into place.

    InputError naming the path when the folder is missing, the path is a folder, or the write fails
    (a full or read-only disk, a used-up quota, no permission: said so, naming the folder; the
    OSError is its __cause__); the old file (if any) is then untouched and no temporary file is left."""
    path = os.fspath(path)
    if not path:
        raise InputError(None, "no output file name was given")
    target = os.path.abspath(path)
    folder = os.path.dirname(target)
    if os.path.isdir(target):
        raise InputError(path, "is a folder; give a file name for the output")
    if not os.path.isdir(folder):
        raise InputError(path, f"cannot write the output: the folder {folder} does not exist")
    try:
        mode = os.stat(target).st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o666 & ~umask
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{os.path.basename(target)}.", suffix=".tmp")
    except OSError as e:
        raise InputError(path, f"cannot write the output ({write_problem(e, folder)})") from e
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException as e:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(e, OSError):
            raise InputError(path, f"cannot write the output ({write_problem(e, folder)})") from e
        raise


# what the system's words for these mean to someone saving a file
_PLAIN = {
    errno.ENOSPC: "No space left on the disk of {folder}",
    errno.EDQUOT: "The disk quota of {folder} is used up",
    errno.EROFS: "{folder} is on a read-only disk",
    errno.EACCES: "No permission to write in {folder}",
    errno.EPERM: "No permission to write in {folder}",
}


def write_problem(error: OSError, folder: str) -> str:
    """Plain words for a failed write into `folder` (a full disk, a read-only disk, no permission),
    else the system's message."""
    plain = _PLAIN.get(error.errno)
    if plain is not None:
        return plain.format(folder=folder)
    return error.strerror or str(error)
