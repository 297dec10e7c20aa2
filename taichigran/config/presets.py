"""Presets: the bundled ones (``presets/`` beside the package), finding a preset by file or
name, loading it with overrides (:func:`load_preset`), telling a sweep file from a preset, and
dropping the times a preset shortened on the command line no longer reaches."""

from __future__ import annotations

import glob
import os

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from ..errors import InputError
from .code import with_absolute_code_paths
from .document import Config, config_from_toml


def load_preset(path: str | os.PathLike, overrides: dict | None = None) -> Config:
    """Read a TOML preset, apply dotted-key ``overrides`` ({"shaking.amplitude": 2e-5}), validate.

    A bare name (``quick``) is looked up in the project's ``presets/`` folder.
    """
    path = resolve_preset_path(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except FileNotFoundError:
        raise InputError(f"preset not found: {path}") from None
    except IsADirectoryError:
        raise InputError(f"preset is a directory, not a TOML file: {path}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"preset {path} is not UTF-8 text") from None
    cfg = config_from_toml(text, path)
    cfg.base_dir = os.path.dirname(os.path.abspath(path))
    if overrides:
        cfg = cfg.replace(overrides)
    return with_absolute_code_paths(cfg, os.path.dirname(os.path.abspath(path)))


#: the times of ``output`` that must lie within ``shaking.duration`` (the MSD waiting times) or are
#: only useful there (the per-particle lags)
TIMES_WITHIN_DURATION = ("output.msd_waiting_times", "output.msd_per_particle_lags")


def drop_times_beyond_duration(cfg: Config, keep=()) -> tuple[Config, dict]:
    """``cfg`` without the values of :data:`TIMES_WITHIN_DURATION` beyond ``shaking.duration``
    (a preset shortened on the command line), except in the keys of ``keep`` (those the user set:
    the run's plan rejects them). Returns (config, {key: [dropped values]})."""
    limit = cfg.shaking.duration * (1 + 1e-12)
    overrides, dropped = {}, {}
    for key in TIMES_WITHIN_DURATION:
        values = list(cfg.get(key))
        if key in keep or all(v <= limit for v in values):
            continue
        overrides[key] = [v for v in values if v <= limit]
        dropped[key] = [v for v in values if v > limit]
    return (cfg.replace(overrides) if overrides else cfg), dropped


def presets_dir() -> str:
    """The folder of the bundled presets (``presets/`` beside the package)."""
    package = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    return os.path.join(os.path.dirname(package), "presets")


def is_sweep_file(path) -> bool:
    """Whether a TOML file is a sweep file (it has [[family]] tables, :mod:`taichigran.sweep.spec`)
    rather than a preset (for ``taichigran presets``, which lists the presets of presets/ beside
    the sweep files)."""
    try:
        with open(path, "rb") as fh:
            return isinstance(tomllib.load(fh).get("family"), list)
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError):
        return False


def bundled_presets() -> dict[str, str]:
    """{name: path} of the bundled run presets in :func:`presets_dir`, by name (the sweep files
    beside them left out)."""
    paths = sorted(glob.glob(os.path.join(presets_dir(), "*.toml")))
    return {os.path.splitext(os.path.basename(p))[0]: p for p in paths if not is_sweep_file(p)}


def resolve_preset_path(path) -> str:
    """``path`` itself where it exists, else for a bare name (``quick``, ``quick.toml``) the
    bundled preset of that name where there is one, else ``path`` unchanged."""
    path = os.fspath(path)
    if os.path.exists(path):
        return path
    if os.sep not in path and "/" not in path:
        name = path if path.endswith(".toml") else path + ".toml"
        candidate = os.path.join(presets_dir(), name)
        if os.path.exists(candidate):
            return candidate
    return path
