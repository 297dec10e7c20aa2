"""Parsing: TOML-style tables into the section dataclasses of :mod:`.sections`, each value
coerced to its key's type (:func:`coerce`), unknown keys and wrong types refused with a one-line
:class:`~taichigran.errors.InputError` naming the key (and the closest known one); the dotted
keys of overrides (``section.key``, ``hooks.NAME.params.KEY``) and the ``--set KEY=VALUE`` text
(:func:`parse_override`)."""

from __future__ import annotations

import dataclasses
import difflib
from typing import Any, get_type_hints

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from ..errors import InputError
from ..model.shaking import KIND_KEYS, REQUIRED_KEYS
from .sections import (
    COMMON_SHAKING_KEYS, GRAVITY_KEYS, GRAVITY_SCHEDULES, HOOK_KINDS, SECTIONS, TOML_NAMES, Hook, Vectors,
)
from .validation import non_negative

def suggest(word: str, choices) -> str:
    """" (did you mean 'X'?)" for the closest of ``choices`` to ``word``, or "" when none is close."""
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.5)
    return f" (did you mean '{close[0]}'?)" if close else ""


#: the keys of a hook table that ``hooks.NAME.KEY`` overrides may set (not its code)
HOOK_OVERRIDE_KEYS = ("every", "at", "unit")


def override_hook(tables: dict, dotted: str, value) -> None:
    """Apply the override ``hooks.NAME.params.KEY`` (or ``hooks.NAME.every``, ``.at``, ``.unit``)
    to the ``[hooks]`` tables of a config dict. The hook must be the config's; a force's KEY must
    be one of its params (they are the fields of its struct ``p``), an observable's or a
    callback's may also be another keyword of its function (checked when it is loaded).
    InputError naming the key otherwise."""
    parts = dotted.split(".")
    form = "hooks.NAME.params.KEY or hooks.NAME." + "/".join(HOOK_OVERRIDE_KEYS)
    if len(parts) not in (3, 4) or (len(parts) == 4) != (parts[2] == "params"):
        raise InputError(f"config key '{dotted}' must have the form {form}")
    name = parts[1]
    if name not in tables:
        known = f"its hooks: {', '.join(tables)}" if tables else "it has no [hooks]"
        raise InputError(f"config key '{dotted}': the preset has no hook {name!r} ({known})")
    table = tables[name]
    if len(parts) == 3:
        if parts[2] not in HOOK_OVERRIDE_KEYS:
            raise InputError(f"config key '{dotted}' must have the form {form}")
        table[parts[2]] = value
        return
    params = dict(table.get("params", {}))  # a copy: the table's dict is the Config's own
    if parts[3] not in params and "force" in table:
        known = f"its params: {', '.join(params)}" if params else "it has no params"
        raise InputError(f"config key '{dotted}': the force hook hooks.{name} has no parameter {parts[3]!r} ({known})")
    table["params"] = {**params, parts[3]: value}


def split_key(dotted: str) -> tuple[str, str]:
    """(section, key) of a dotted ``section.key``; InputError for another form or an unknown section."""
    if not isinstance(dotted, str) or dotted.count(".") != 1:
        raise InputError(f"config key '{dotted}' must have the form section.key")
    section, key = dotted.split(".")
    if section not in SECTIONS:
        raise InputError(f"unknown config section '{section}'{suggest(section, SECTIONS)}")
    return section, key


def coerce(section: str, key: str, value, typ):
    """``value`` of ``section.key`` as the key's type ``typ`` (float, int, bool, str, list of numbers
    or :class:`~taichigran.config.sections.Vectors`); InputError naming the key otherwise."""
    where = f"{section}.{key}"
    if typ is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"{where} must be a number, got {value!r}")
        return float(value)
    if typ is int:
        if isinstance(value, float) and value.is_integer() and abs(value) < 2.0**63:  # TOML's integers are int64
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int) or not -2**63 <= value < 2**63:
            raise InputError(f"{where} must be an integer (int64), got {value!r}")
        return value
    if typ is bool:
        if not isinstance(value, bool):
            raise InputError(f"{where} must be true or false, got {value!r}")
        return value
    if typ is str:
        if not isinstance(value, str):
            raise InputError(f"{where} must be a string, got {value!r}")
        return value
    if typ is Vectors:
        if not isinstance(value, (list, tuple)):
            value = [value]
        out = Vectors()
        for v in value:
            if isinstance(v, (list, tuple)):
                if len(v) != 3 or any(isinstance(c, bool) or not isinstance(c, (int, float)) for c in v):
                    raise InputError(f"{where} must hold numbers or 3-vectors of numbers, got {v!r}")
                out.append([float(c) for c in v])
            elif isinstance(v, bool) or not isinstance(v, (int, float)):
                raise InputError(f"{where} must hold numbers or 3-vectors of numbers, got {v!r}")
            else:
                out.append(float(v))
        return out
    if typ is list:
        if not isinstance(value, (list, tuple)):
            value = [value]
        out = []
        for v in value:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise InputError(f"{where} must be a list of numbers, got {value!r}")
            out.append(float(v))
        return out
    raise TypeError(typ)


def section_objects(data: dict) -> dict:
    """The section objects of nested TOML-style tables ({section name: section dataclass, "hooks":
    {name: Hook}}), every key checked and coerced to its type (not yet validated as a whole)."""
    if not isinstance(data, dict):
        raise InputError("a preset must be a TOML document of tables")
    sections = {}
    for name, table in data.items():
        if name == "hooks":
            sections["hooks"] = hooks_from_tables(table)
            continue
        if name not in SECTIONS:
            raise InputError(f"unknown config section '{name}'{suggest(name, SECTIONS)}")
        if not isinstance(table, dict):
            raise InputError(f"'{name}' must be a table ([{name}])")
        cls = SECTIONS[name]
        hints = get_type_hints(cls)
        known = {TOML_NAMES.get((name, f.name), f.name): f.name for f in dataclasses.fields(cls)}
        known.pop("parameters", None)  # [shaking]: not a key; a user class's own keys
        kwargs = {}
        if name == "shaking":
            table = _shaking_table(table, kwargs)
        elif name == "gravity":
            _check_gravity_keys(table)
        for key, value in table.items():
            if key not in known:
                raise InputError(f"unknown key '{name}.{key}'{suggest(key, known)}")
            attr = known[key]
            kwargs[attr] = coerce(name, key, value, _optional_inner(hints[attr]))
        sections[name] = cls(**kwargs)
    return sections


def _hook_params(where: str, value) -> dict:
    if not isinstance(value, dict):
        raise InputError(f"{where} must be a table (params = {{name = value}}), got {value!r}")
    out = {}
    for key, v in value.items():
        if isinstance(v, list) and all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in v):
            out[key] = [float(c) for c in v]
        elif isinstance(v, (bool, str)):
            out[key] = v
        elif isinstance(v, (int, float)):
            out[key] = float(v)
        else:
            raise InputError(f"{where}.{key} must be a number, a list of numbers, a string or a boolean, got {v!r}")
    return out


def hooks_from_tables(tables) -> dict:
    """The ``[hooks.NAME]`` tables as {name: Hook}; InputError naming the first bad key."""
    if not isinstance(tables, dict):
        raise InputError("'hooks' must be a table of tables ([hooks.NAME])")
    hints = get_type_hints(Hook)
    known = [f.name for f in dataclasses.fields(Hook)]
    hooks = {}
    for name, table in tables.items():
        where = f"hooks.{name}"
        if not name.isidentifier():
            raise InputError(f"hook name {name!r} must be an identifier (letters, digits, _)")
        if not isinstance(table, dict):
            raise InputError(f"'{where}' must be a table ([{where}])")
        kwargs = {}
        for key, value in table.items():
            if key not in known:
                raise InputError(f"unknown key '{where}.{key}'{suggest(key, known)}")
            kwargs[key] = (_hook_params(f"{where}.params", value) if key == "params"
                           else coerce(where, key, value, hints[key]))
        kinds = [k for k in HOOK_KINDS if kwargs.get(k)]
        if len(kinds) != 1:
            raise InputError(f"{where} must name exactly one of {', '.join(HOOK_KINDS)} (\"module:name\"), "
                             f"got {', '.join(kinds) or 'none'}")
        hook = Hook(**kwargs)
        non_negative(f"{where}.every", hook.every)
        for t in hook.at:
            non_negative(f"{where}.at", t)
        if hook.kind == "force":
            extra = [k for k in ("every", "at", "unit") if k in kwargs]
            if extra:
                raise InputError(f"{where}.{extra[0]} applies to observables and callbacks, not to a force "
                                 "(it acts in every step)")
        if hook.kind == "callback":
            if "unit" in kwargs:
                raise InputError(f"{where}.unit applies to observables, not to a callback")
            if not hook.every and not hook.at:
                raise InputError(f"{where} needs every (s) or at (s) to say when the callback runs")
        hooks[name] = hook
    return hooks


def _optional_inner(typ):
    """X for ``X | None``, else typ."""
    args = [a for a in getattr(typ, "__args__", ()) if a is not type(None)]
    return args[0] if len(args) == 1 and type(None) in getattr(typ, "__args__", ()) else typ


def _shaking_table(table: dict, kwargs: dict) -> dict:
    """The [shaking] keys of its kind: a built-in kind's keys are checked (one missing or one of
    another kind: InputError); for a user class the keys beyond kind, amplitude, frequency,
    phase and duration go to kwargs["parameters"]. Returns the keys left for the dataclass."""
    kind = table.get("kind", "sine")
    if not isinstance(kind, str):
        raise InputError(f"shaking.kind must be a string, got {kind!r}")
    if ":" in kind:
        base = ("kind", "duration") + COMMON_SHAKING_KEYS
        kwargs["parameters"] = {k: v for k, v in table.items() if k not in base}
        return {k: v for k, v in table.items() if k in base}
    if kind not in KIND_KEYS:
        raise InputError(f"shaking.kind must be one of {', '.join(KIND_KEYS)} or \"module:Class\", "
                         f"got {kind!r}{suggest(kind, KIND_KEYS)}")
    allowed = ("kind", "duration") + KIND_KEYS[kind]
    for key in table:
        if key not in allowed:
            raise InputError(f"shaking.{key} is not a parameter of kind {kind!r} (its keys: {', '.join(allowed)})")
    for key in KIND_KEYS[kind]:
        if key in REQUIRED_KEYS and key not in table:
            raise InputError(f"shaking kind {kind!r} needs shaking.{key}")
    return table


def _check_gravity_keys(table: dict) -> None:
    schedule = table.get("schedule", "constant")
    if schedule not in GRAVITY_SCHEDULES:
        raise InputError(f"gravity.schedule must be one of {', '.join(GRAVITY_SCHEDULES)}, got {schedule!r}")
    allowed = ("schedule",) + GRAVITY_KEYS[schedule]
    for key in table:
        if key not in allowed:
            raise InputError(f"gravity.{key} is not a key of schedule {schedule!r} (its keys: {', '.join(allowed)})")
    needed = {"piecewise": ("times", "values"), "function": ("function",)}.get(schedule, ())
    for key in needed:
        if key not in table:
            raise InputError(f"gravity schedule {schedule!r} needs gravity.{key}")


def parse_override(text: str) -> tuple[str, Any]:
    """Parse a command-line ``key=value`` (the value in TOML syntax; bare words are strings)."""
    if "=" not in text:
        raise InputError(f"--set expects key=value, got {text!r}")
    key, raw = text.split("=", 1)
    key, raw = key.strip(), raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value
