"""Durable file replacement, shared by the checkpoint and trajectory writers."""

from __future__ import annotations

import os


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
