"""Opening a trajectory that a writer left open, and rebuilding it (numpy only).

The writer works in HDF5's single-writer/multiple-reader (SWMR) mode. While a run writes, and after
it was killed, the file is marked "open for writing": :func:`open_readonly` (and so
:class:`~taichigran.io.h5md.TrajectoryReader`) reads it anyway, ``taichigran resume`` repairs it
(:func:`rebuild`, through :meth:`TrajectoryWriter.open_existing
<taichigran.io.h5md.TrajectoryWriter.open_existing>`), and other HDF5 tools need SWMR read mode or
``h5clear -s``.
"""

from __future__ import annotations

import os

from ...errors import InputError, first_line
from ..files import remove_if_present, replace_durably, write_failure
from .layout import LIBVER, h5py_module


def marked_open(exc: OSError) -> bool:
    """Whether HDF5 refused to open a file because its superblock marks it open for writing."""
    return "already open for write" in str(exc)


def open_readonly(path):
    """Open an HDF5 file for reading without file locking; a file that a running (or killed) SWMR
    writer marks open is opened in SWMR read mode. OSError when it cannot be opened (missing,
    not HDF5, truncated, damaged superblock)."""
    h5py = h5py_module()
    path = os.fspath(path)
    try:
        return h5py.File(path, "r", locking=False)
    except OSError as exc:
        if not marked_open(exc):
            raise
    return h5py.File(path, "r", locking=False, swmr=True)


def rebuild(path) -> None:
    """Copy the trajectory ``path`` object by object (chunks, filters, attributes and hard links
    kept) into a fresh SWMR-capable file and put that in its place atomically. This clears the
    "open for writing" mark a killed writer leaves, and upgrades files older than SWMR. The
    original is untouched if anything fails (InputError)."""
    h5py = h5py_module()
    path = os.fspath(path)
    tmp = path + ".rebuild"
    try:
        src = open_readonly(path)
    except OSError as exc:
        raise InputError(f"{path} is not a readable HDF5 file, corrupt or truncated ({first_line(exc)})") from None
    dst = None
    try:
        with src:
            dst = h5py.File(tmp, "w", libver=LIBVER)
            for key in src.attrs:
                dst.attrs.create(key, src.attrs[key], dtype=src.attrs.get_id(key).dtype)
            for name in src:
                src.copy(src[name], dst, name=name)
            dst.close()
        replace_durably(tmp, path)
    except BaseException as exc:
        _abandon(dst, tmp)
        failure = write_failure(exc, path) if isinstance(exc, (OSError, RuntimeError)) else None
        if failure is not None:  # a full disk: one line naming the file and the cause
            raise failure from None
        if isinstance(exc, (OSError, RuntimeError, KeyError)):
            raise InputError(f"cannot rebuild {path} ({first_line(exc)}); the file is left as it was") from None
        raise


def _abandon(f, tmp: str) -> None:
    """Drop a half-written copy: its file emptied first, so that HDF5's closing flush finds room
    on a full disk (a flush that fails again would crash the process when it exits), then closed
    and removed."""
    try:
        os.truncate(tmp, 0)
    except OSError:
        pass
    if f is not None:
        try:
            if f.id.valid:
                f.close()
        except (OSError, RuntimeError):
            pass
    remove_if_present(tmp)
