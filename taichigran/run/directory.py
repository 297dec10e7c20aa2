"""The run directory: its files, the check before a run touches it, its lock, and its config.

A run directory holds ``config.toml``, ``initial_state.json`` (a run started from
``initial.from``: the source frame it took), ``log.txt``, ``trajectory.h5``, ``checkpoint.h5``,
``analysis/`` (docs/output-format.md) and, when the preset names user code, ``hooks/``: a copy
of each module file and ``hooks/manifest.json`` (name, kind, spec, file, copy, sha256 of each,
:func:`record_code`). :func:`check_output_dir` proves a new run may use a
directory without touching it; :func:`prepare_output_dir` creates, locks and (with
``--overwrite``) clears it; :class:`RunDirectoryLock` keeps a second process out while a run or
resume is live.
"""

from __future__ import annotations

import json
import os
import shutil

from ..config import Config, config_from_toml
from ..errors import InputError

#: the files a run writes in its directory (``--overwrite`` removes exactly these)
RUN_FILES = ("config.toml", "initial_state.json", "log.txt", "trajectory.h5", "trajectory.h5.rebuild", "checkpoint.h5", "checkpoint.h5.tmp")
RUN_FOLDERS = ("analysis", "hooks")


def check_output_dir(directory: str, overwrite: bool) -> None:
    """InputError if ``directory`` holds a run (or anything) and ``overwrite`` is False, if it is
    a file, or if it cannot be created or written. Touches nothing."""
    if os.path.exists(directory):
        if not os.path.isdir(directory):
            raise InputError(f"output path {directory} exists and is not a directory")
        if os.listdir(directory) and not overwrite:
            raise InputError(f"output directory {directory} already exists and is not empty (use --overwrite)")
        if not os.access(directory, os.W_OK | os.X_OK):
            raise InputError(f"output directory {directory} is not writable")
        return
    parent = os.path.dirname(os.path.abspath(directory))
    while not os.path.exists(parent):
        up = os.path.dirname(parent)
        if up == parent:
            break
        parent = up
    if not os.path.isdir(parent):
        raise InputError(f"cannot create output directory {directory}: {parent} is not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"cannot create output directory {directory}: {parent} is not writable")


class RunDirectoryLock:
    """An exclusive advisory lock (``flock``) on a run directory, held by the process that runs or
    resumes it, so that a second ``run --overwrite`` or ``resume`` of a live run fails with an
    InputError instead of writing into its files. The kernel drops the lock when the holder exits,
    however it dies, so a killed run never leaves one behind. (No ``flock``, on Windows or on a file
    system that refuses it: no lock.)"""

    def __init__(self, directory: str):
        self._fd = None
        try:
            import fcntl
        except ImportError:
            return
        try:
            fd = os.open(directory, os.O_RDONLY)
        except OSError:  # unreadable: the writability checks give the message
            return
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise InputError(f"{directory} is in use by another taichigran process (a run or resume of it is still going)") from None
        except OSError:  # a file system without flock (some network mounts): go on unguarded
            os.close(fd)
            return
        self._fd = fd

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor drops the flock
            self._fd = None

    __del__ = release


def prepare_output_dir(directory: str, overwrite: bool) -> RunDirectoryLock:
    """Create ``directory``, lock it (:class:`RunDirectoryLock`), with ``overwrite`` remove the files
    of an earlier run in it, and prove it writable. Returns the lock; InputError on failure."""
    try:
        os.makedirs(directory, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create output directory {directory}: {exc.strerror or exc}") from None
    lock = RunDirectoryLock(directory)
    try:
        if overwrite:
            for name in RUN_FILES:
                p = os.path.join(directory, name)
                if os.path.lexists(p):
                    os.remove(p)
            for name in RUN_FOLDERS:
                p = os.path.join(directory, name)
                if os.path.isdir(p):
                    shutil.rmtree(p)
        probe = os.path.join(directory, f".write-test-{os.getpid()}")
        with open(probe, "w") as fh:
            fh.write("ok")
        os.remove(probe)
    except OSError as exc:
        lock.release()
        raise InputError(f"cannot write to output directory {directory}: {exc.strerror or exc}") from None
    return lock


def load_run_config(directory: str) -> Config:
    """The resolved config of a run directory (``config.toml``)."""
    path = os.path.join(directory, "config.toml")
    if not os.path.exists(path):
        raise InputError(f"{directory} is not a run directory (no config.toml)")
    with open(path, "rb") as fh:
        text = fh.read().decode("utf-8", errors="replace")
    return config_from_toml(text, path)


def record_code(directory: str, records) -> None:
    """Copy the module file of each piece of user code (:class:`~taichigran.scripting.hooks.CodeRecord`)
    into ``directory/hooks/`` and list them, with their sha256, in ``hooks/manifest.json``."""
    records = [r for r in records]
    if not records:
        return
    folder = os.path.join(directory, "hooks")
    os.makedirs(folder, exist_ok=True)
    copies, entries = {}, []
    for r in records:
        entry = r.as_dict()
        if r.file and os.path.isfile(r.file):
            if r.file not in copies:
                base = os.path.basename(r.file)
                name, k = base, 1
                while name in copies.values():
                    k += 1
                    name = f"{os.path.splitext(base)[0]}-{k}{os.path.splitext(base)[1]}"
                shutil.copyfile(r.file, os.path.join(folder, name))
                copies[r.file] = name
            entry["copy"] = os.path.join("hooks", copies[r.file])
        entries.append(entry)
    with open(os.path.join(folder, "manifest.json"), "w", encoding="utf-8") as fh:
        json.dump(entries, fh, indent=1)
