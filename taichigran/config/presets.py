"""Presets: the bundled ones (:func:`presets_dir`), finding a preset by file or name, loading it
with overrides (:func:`load_preset`), copying the bundled ones to edit (:func:`copy_presets`),
telling a sweep file from a preset, and dropping the times a preset shortened on the command
line no longer reaches.

The bundled presets and sweep files have one source, ``presets/`` at the top of the source tree;
a built package carries them as its package data ``taichigran/presets/`` (``setup.py``), so an
installed taichigran finds them wherever it runs."""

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

    A bare name (``quick``) is a bundled preset (:func:`presets_dir`). A preset that is not
    found is an InputError saying how to get the bundled ones (:func:`not_found_hint`).
    """
    path = resolve_preset_path(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except FileNotFoundError:
        raise InputError(f"preset not found: {path} ({not_found_hint(path)})") from None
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


#: the folder of the bundled presets inside an installed package (its package data)
PACKAGE_DATA = "presets"


def presets_dir() -> str:
    """The folder of the bundled presets and sweep files: ``taichigran/presets/`` in an installed
    package (the package data built from ``presets/``), else ``presets/`` beside the package (a
    source tree, or an editable install of one)."""
    package = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    installed = os.path.join(package, PACKAGE_DATA)
    return installed if os.path.isdir(installed) else os.path.join(os.path.dirname(package), "presets")


def not_found_hint(path) -> str:
    """How to get a preset or sweep file that ``path`` does not name: by its bundled name, from
    ``taichigran presets`` (the list) or ``--copy DIR`` (copies to edit); the examples and the
    docs' scripts come with the source tree only."""
    path = os.fspath(path)
    name = os.path.splitext(os.path.basename(path))[0]
    if os.path.isfile(os.path.join(presets_dir(), name + ".toml")):
        first = f"the bundled {name!r} is named without a folder: {name}"
    else:
        first = "paths are relative to the current directory"
    parts = [first, "taichigran presets lists the bundled presets and sweep files, taichigran presets --copy DIR "
                    "copies them to edit"]
    if path.replace(os.sep, "/").startswith(("apps/", "docs/")):
        parts.append("apps/ and docs/ come with taichigran's source tree, not with an installed package")
    return "; ".join(parts)


def bundled_files() -> list[str]:
    """The paths of every bundled preset and sweep file, sorted by name."""
    return sorted(glob.glob(os.path.join(presets_dir(), "*.toml")))


def copy_presets(folder) -> list[str]:
    """Copy every bundled preset and sweep file into ``folder`` (created where missing), so that
    a user edits a copy and never the installed file; the sweep files' base presets are copied
    beside them. Returns the paths written. InputError, and nothing written, where ``folder``
    already holds a file of one of their names (nothing is overwritten) or cannot be written."""
    import shutil

    folder = os.path.abspath(os.path.expanduser(os.fspath(folder)))
    sources = bundled_files()
    if not sources:
        raise InputError(f"no bundled presets in {presets_dir()}")
    if os.path.exists(folder) and not os.path.isdir(folder):
        raise InputError(f"cannot copy the presets to {folder}: it is a file, not a directory")
    taken = [os.path.basename(p) for p in sources if os.path.exists(os.path.join(folder, os.path.basename(p)))]
    if taken:
        raise InputError(f"{folder} already holds {', '.join(taken[:3])}{' ...' if len(taken) > 3 else ''}: "
                         "nothing copied (nothing is overwritten; choose another folder)")
    written = []
    try:
        os.makedirs(folder, exist_ok=True)
        for source in sources:
            target = os.path.join(folder, os.path.basename(source))
            shutil.copyfile(source, target)
            written.append(target)
    except OSError as exc:
        raise InputError(f"cannot copy the presets to {folder}: {exc.strerror or exc}") from None
    return written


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
    return {os.path.splitext(os.path.basename(p))[0]: p for p in bundled_files() if not is_sweep_file(p)}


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
