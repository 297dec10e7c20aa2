"""The preset schema: typed sections, TOML loading, dotted overrides, validation.

A preset is a TOML file whose tables are the sections below; every key is optional and defaults
to the paper's value (docs/model.md section 1: system). SI units throughout. Unknown keys and wrong types
raise :class:`~taichigran.errors.InputError` with a one-line message naming the key.

>>> cfg = load_preset("presets/quick.toml", overrides={"shaking.amplitude": 2e-5})
>>> cfg.shaking.amplitude
2e-05

One module per job, each importing only the ones above it in this list (and nothing of
taichigran above :mod:`taichigran.model`):

- :mod:`.sections`: the section dataclasses, every key with its type, unit and default;
- :mod:`.validation`: the checks of a whole config (:func:`validate`);
- :mod:`.parsing`: TOML tables into sections (coercion, unknown keys), dotted keys, ``--set``;
- :mod:`.writer`: a config as TOML tables and text;
- :mod:`.document`: :class:`Config` (the sections together, derived quantities, ``replace``)
  and :func:`config_from_toml`, the one parser of every stored config;
- :mod:`.code`: the user code a preset names ("module:name"): looked up, made absolute, loaded;
- :mod:`.presets`: the bundled presets, :func:`load_preset`, sweep files told apart.
"""

from .code import with_absolute_code_paths
from .document import Config, config_from_toml, from_dict
from .parsing import parse_override
from .presets import (
    TIMES_WITHIN_DURATION, bundled_files, bundled_presets, copy_presets, drop_times_beyond_duration, is_sweep_file,
    load_preset, not_found_hint, presets_dir, resolve_preset_path,
)
from .sections import (
    ARCHS, COMMON_SHAKING_KEYS, DEFAULT_SKIN, ENGINE_ARCHS, GRAVITY_KEYS, GRAVITY_SCHEDULES, HOOK_KINDS,
    PACKING_DEFINITIONS, SECTIONS, Box, Contact, Gravity, Hook, Initial, Neighbor, Output, Particles, Run, Settle,
    Shaking, Vectors, Wall,
)
from .validation import validate

__all__ = [
    "ARCHS", "COMMON_SHAKING_KEYS", "DEFAULT_SKIN", "ENGINE_ARCHS", "GRAVITY_KEYS", "GRAVITY_SCHEDULES", "HOOK_KINDS",
    "PACKING_DEFINITIONS", "SECTIONS", "TIMES_WITHIN_DURATION", "Box", "Config", "Contact", "Gravity", "Hook",
    "Initial", "Neighbor", "Output", "Particles", "Run", "Settle", "Shaking", "Vectors", "Wall", "bundled_files",
    "bundled_presets", "config_from_toml", "copy_presets", "drop_times_beyond_duration", "from_dict", "is_sweep_file",
    "load_preset", "not_found_hint", "parse_override", "presets_dir", "resolve_preset_path", "validate", "with_absolute_code_paths",
]
