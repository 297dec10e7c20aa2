"""The TOML writer: a :class:`~taichigran.config.document.Config` as TOML tables
(:func:`config_tables`, with the key names a preset uses) and as TOML text (:func:`toml_text`),
which loads back to an equal Config."""

from __future__ import annotations

import dataclasses
import math

from ..model.shaking import KIND_KEYS
from .sections import COMMON_SHAKING_KEYS, GRAVITY_KEYS, SECTIONS, TOML_NAMES, Hook


def config_tables(cfg) -> dict:
    """Nested plain dict of ``cfg`` with TOML key names (``hooks`` only when there are any, with
    the keys each hook sets)."""
    out = {}
    for name in SECTIONS:
        sec = getattr(cfg, name)
        keys = _written_keys(name, sec)
        out[name] = {
            TOML_NAMES.get((name, f.name), f.name): _plain(getattr(sec, f.name))
            for f in dataclasses.fields(sec) if f.name in keys
        }
        if name == "shaking":
            out[name].update({k: _plain(v) for k, v in sec.parameters.items()})
    if cfg.hooks:
        out["hooks"] = {name: _hook_table(h) for name, h in cfg.hooks.items()}
    return out


def toml_text(tables: dict) -> str:
    """The TOML text of :func:`config_tables`' tables."""
    lines = []
    for name, table in tables.items():
        if name == "hooks":
            for hook, keys in table.items():
                lines.append(f"[hooks.{hook}]")
                lines += [f"{key} = {toml_value(value)}" for key, value in keys.items()]
                lines.append("")
            continue
        lines.append(f"[{name}]")
        for key, value in table.items():
            lines.append(f"{key} = {toml_value(value)}")
        lines.append("")
    return "\n".join(lines)


def _written_keys(name: str, sec) -> set:
    """The fields of section ``sec`` that its TOML table holds: for [shaking] and [gravity] the
    keys of its kind (the kind itself unless it is the default sine / constant), else all."""
    if name == "shaking":
        keys = set(COMMON_SHAKING_KEYS) | {"duration"} if sec.is_user_class else set(KIND_KEYS[sec.kind]) | {"duration"}
        if sec.kind != "sine":
            keys.add("kind")
    elif name == "gravity":
        keys = set(GRAVITY_KEYS[sec.schedule])
        if sec.schedule != "constant":
            keys.add("schedule")
    else:
        keys = {f.name for f in dataclasses.fields(sec)}
    return {k for k in keys if getattr(sec, k) is not None}  # an unset optional key is left out


def _hook_table(hook: Hook) -> dict:
    defaults = Hook()
    return {f.name: _plain(getattr(hook, f.name)) for f in dataclasses.fields(hook)
            if getattr(hook, f.name) != getattr(defaults, f.name)}


def _plain(value):
    if isinstance(value, tuple):
        return list(value)
    return value


def toml_value(value) -> str:
    """One TOML value (a bool, number, string, list or inline table)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        if math.isnan(value):
            return "nan"
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {value!r} as TOML")

