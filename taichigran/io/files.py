"""Writing files safely: durable replacement (the checkpoint and trajectory writers), a file
written through a temporary sibling (:func:`written`), and the failed write named
(:func:`write_failure`: a full disk, a quota, an I/O error, also from inside HDF5)."""

from __future__ import annotations

import contextlib
import errno as errno_codes
import os
import re

from ..errors import WriteError

_HDF5_ERRNO = re.compile(r"errno = (\d+)")
_HDF5_CAUSE = re.compile(r"error message = '([^']*)'")


def replace_durably(tmp: str, path: str) -> None:
    """Put the finished file ``tmp`` in place of ``path`` so that a crash leaves either the old
    or the new file whole: fsync ``tmp``, rename it over ``path``, fsync the folder."""
    fd = os.open(tmp, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, path)
    try:
        fd = os.open(os.path.dirname(os.path.abspath(path)), os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def remove_if_present(path: str) -> None:
    """Remove ``path`` if it exists (a temporary file after a failure); errors are ignored."""
    try:
        os.remove(path)
    except OSError:
        pass


def write_failure(exc: BaseException, path) -> WriteError | None:
    """The :class:`~taichigran.errors.WriteError` naming ``path`` for ``exc``, raised while
    writing it: an OSError with an errno, or one of h5py's errors that carries HDF5's report of a
    failed system call ("errno = 28, error message = 'No space left on device'"); None when
    ``exc`` is no failed write (let it propagate as it is)."""
    if isinstance(exc, WriteError):
        return exc
    code = getattr(exc, "errno", None) if isinstance(exc, OSError) else None
    cause = getattr(exc, "strerror", None) if code else None
    if not code and isinstance(exc, (OSError, RuntimeError)):
        found = _HDF5_ERRNO.search(str(exc))
        if found is None or "read failed" in str(exc):
            return None
        code = int(found.group(1))
        said = _HDF5_CAUSE.search(str(exc))
        cause = said.group(1) if said else None
    if not code:
        return None
    return WriteError(code, cause or os.strerror(code), os.fspath(path))


def is_out_of_space(exc: OSError) -> bool:
    """Whether a failed write ran out of room (the disk is full, or the user's quota is)."""
    return getattr(exc, "errno", None) in (errno_codes.ENOSPC, getattr(errno_codes, "EDQUOT", -1))


@contextlib.contextmanager
def written(path):
    """Write ``path`` through a temporary sibling: yields the temporary path to write; when the
    block ends, the file replaces ``path`` (a reader sees the old file or the new one, whole);
    when it fails, the temporary file is removed, ``path`` is left as it was, and a failed write
    is raised as a WriteError naming ``path``."""
    path = os.fspath(path)
    tmp = f"{path}.{os.getpid()}.tmp"
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException as exc:
        remove_if_present(tmp)
        failure = write_failure(exc, path)
        if failure is None or failure is exc:
            raise
        raise failure from None
