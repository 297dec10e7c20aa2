"""The files of one run directory agree: ``config.toml`` is the configuration stored (with its
checksum) in ``trajectory.h5``. A flipped byte in the plain-text ``config.toml`` could otherwise
change a value silently; HDF5 checks the rest (see :mod:`taichigran.io.h5md`)."""

from __future__ import annotations

import os

from ..errors import DamagedFileError, InputError, one_line

CONFIG = "config.toml"
TRAJECTORY = "trajectory.h5"


def check_run_directory(path) -> None:
    """For a run directory (or its ``trajectory.h5``) holding both files: DamagedFileError naming
    ``config.toml`` when it is not valid UTF-8 TOML or not the configuration stored in
    ``trajectory.h5`` (compared value for value; comments and layout may differ), or naming
    ``trajectory.h5`` when its stored copy is damaged. Anything missing is left to the caller."""
    path = os.fspath(path)
    if os.path.isdir(path):
        directory, trajectory = path, os.path.join(path, TRAJECTORY)
    else:
        directory, trajectory = os.path.dirname(os.path.abspath(path)), path
    config = os.path.join(directory, CONFIG)
    if os.path.isfile(config) and os.path.isfile(trajectory):
        _compare(config, trajectory)


def check_config_file(path) -> None:
    """:func:`check_run_directory` for a ``config.toml`` given as a preset, when it lies in a run directory."""
    path = os.fspath(path)
    trajectory = os.path.join(os.path.dirname(os.path.abspath(path)), TRAJECTORY)
    if os.path.basename(path) == CONFIG and os.path.isfile(trajectory):
        _compare(path, trajectory)


def _compare(config_path: str, trajectory_path: str) -> None:
    from .h5md import TrajectoryReader

    with TrajectoryReader(trajectory_path) as tr:
        try:
            stored_text = tr.config_toml
        except DamagedFileError:
            raise
        except InputError:  # a trajectory without a stored config: nothing to compare with
            return
    stored = _parse(stored_text, trajectory_path, "its stored config")
    try:
        with open(config_path, "rb") as fh:
            text = fh.read().decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise DamagedFileError(config_path, one_line(exc)) from None
    if _parse(text, config_path, "").to_dict() != stored.to_dict():
        raise DamagedFileError(config_path, f"it differs from the configuration stored in {TRAJECTORY}")


def _parse(text: str, path: str, what: str):
    from ..config import config_from_toml

    try:
        return config_from_toml(text, path)
    except (ValueError, TypeError) as exc:  # InputError (malformed TOML or values)
        raise DamagedFileError(path, f"{what}: {one_line(exc)}" if what else one_line(exc)) from None
