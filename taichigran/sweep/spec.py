"""The sweep file: its schema, its expansion into members, member names, dependency order.

A sweep file is TOML::

    [sweep]
    description = "what the study is"       # optional
    out = "runs/my-sweep"                   # optional; default runs/<file stem>; --out overrides

    [[family]]                              # one or more families of runs
    name = "frictionless"                   # letters, digits, - and _
    base = "paper-frictionless-A1"          # a preset: a path (relative to this file) or a bundled name
    seeds = 5                               # run.seed = 1..5; or a list [1, 4, 9]; default: the base's seed
    set = { "shaking.duration" = 4.0 }      # overrides of every member (dotted config keys)
    vary = { "shaking.amplitude" = [1e-5, 2e-5, 3e-5] }   # the cartesian product of these;
    #   a value is a list, or a range { start = , stop = , num = } or { start = , stop = , step = }
    #   (both ends included)
    [[family.zip]]                          # lists varied together (element i of each at once)
    "contact.xmu" = [0.0, 0.1]
    "wall.xmu" = [0.0, 0.1]
    [[family.override]]                     # per-member overrides: `set` where the member matches `where`
    where = { "shaking.amplitude" = 1e-5 }
    set = { "shaking.duration" = 10.0 }

    [[family]]
    name = "friction-on"
    base = "paper-friction-from-dense"
    seeds = 5
    from = { family = "frictionless", where = { "shaking.amplitude" = 3e-5 } }
    #   initial.from: each member starts from the result of the member of that family with the same
    #   run.seed that matches `where` (exactly one must); it runs after that member is done

The members of a family are the product of the ``vary`` lists, the ``zip`` groups and the seeds.
A member's name is its family and its varied values, ``frictionless_amplitude-3e-05_seed-1``; it
is the name of its run directory in the sweep directory. Its config is the base preset with, in
this order, ``set``, its varied values and seed, the matching ``override`` tables, ``initial.from``
and ``run.threads`` (``--threads-per-run``) applied, validated by :mod:`taichigran.config`; an
invalid member keeps its one-line error (it fails alone, the others run).

>>> sweep = load_sweep("presets/sweep-quick.toml", out_dir="runs/sweep-quick")
>>> [m.name for m in sweep.members]
['quick_amplitude-2e-05_seed-1', 'quick_amplitude-2e-05_seed-2', ...]
"""

from __future__ import annotations

import itertools
import math
import os
import re
from dataclasses import dataclass, field

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from ..config import Config, load_preset, not_found_hint, resolve_preset_path
from ..errors import InputError

#: The most members a sweep file may expand to: each is a run directory, a Dask task and a line
#: of the status table, and a sweep is expanded and validated whole at every start; a product
#: beyond this is a typo in a range, a seed count or a list (the bundled sweeps have <= 100).
MAX_MEMBERS = 10_000

SWEEP_KEYS = ("description", "out")
FAMILY_KEYS = ("name", "base", "seeds", "set", "vary", "zip", "override", "from")
SEED_KEY = "run.seed"
THREADS_KEY = "run.threads"
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]*$")


@dataclass
class Member:
    """One run of a sweep: ``name`` (also its directory name), ``family``, ``parameters`` (the
    varied dotted keys and run.seed -> value), ``overrides`` (every dotted key set on the base
    preset), ``source`` (the name of the member it starts from, or None), and either ``config``
    (the resolved, validated Config) or ``error`` (the one-line reason it is invalid)."""

    name: str
    family: str
    parameters: dict
    overrides: dict
    base: str
    base_config: Config = field(repr=False, default=None)
    source: str | None = None
    config: Config | None = None
    error: str | None = None


@dataclass
class Sweep:
    """An expanded sweep file: ``members`` in dependency order (every member after its source)."""

    path: str
    text: str
    description: str
    out_dir: str
    members: list = field(default_factory=list)

    def member(self, name: str) -> Member:
        for m in self.members:
            if m.name == name:
                return m
        raise KeyError(name)


# ---- reading ----------------------------------------------------------------------------------
def load_sweep(path, out_dir=None, threads: int | None = None) -> Sweep:
    """Read and expand a sweep file. ``out_dir``: the sweep directory (default: ``[sweep] out``,
    else runs/<file stem>); ``threads``: run.threads of every member (None: the presets' own).
    InputError for a malformed file (unknown keys, bad ranges, an unknown or cyclic ``from``,
    colliding member names); an invalid member config is kept in its Member.error instead."""
    path = resolve_preset_path(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
        data = tomllib.loads(raw.decode("utf-8"))
    except FileNotFoundError:
        raise InputError(f"sweep file not found: {path} ({not_found_hint(path)})") from None
    except IsADirectoryError:
        raise InputError(f"sweep file is a directory: {path}") from None
    except UnicodeDecodeError:
        raise InputError(f"sweep file {path} is not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"malformed TOML in {path}: {exc}") from None
    where = f"sweep file {path}"
    unknown = set(data) - {"sweep", "family"}
    if unknown:
        raise InputError(f"{where}: unknown table '{sorted(unknown)[0]}' (expected [sweep] and [[family]])")
    head = _table(data.get("sweep", {}), f"{where}: [sweep]")
    _check_keys(head, SWEEP_KEYS, f"{where}: [sweep]")
    if not isinstance(head.get("out", ""), str):
        raise InputError(f"{where}: [sweep] out must be a path (a string), got {head['out']!r}")
    families = data.get("family")
    if not isinstance(families, list) or not families or not all(isinstance(f, dict) for f in families):
        raise InputError(f"{where}: needs at least one [[family]] table")
    if out_dir is None:
        out_dir = head.get("out") or os.path.join("runs", os.path.splitext(os.path.basename(path))[0])
    out_dir = os.path.abspath(os.path.expanduser(os.fspath(out_dir)))
    folder = os.path.dirname(os.path.abspath(path))
    expanded = {}
    for fam in families:
        name, members = _expand_family(fam, folder, where)
        if name in expanded:
            raise InputError(f"{where}: two families are named '{name}'")
        expanded[name] = (fam, members)
    ordered = []
    for name in _family_order({n: fam for n, (fam, _) in expanded.items()}, where):
        fam, members = expanded[name]
        if "from" in fam:
            _link_sources(name, fam["from"], members, ordered, out_dir, where)
        ordered.extend(members)
    if len(ordered) > MAX_MEMBERS:
        raise InputError(f"{where}: expands to {len(ordered)} members, beyond the {MAX_MEMBERS} a sweep may have")
    names = [m.name for m in ordered]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup:
        raise InputError(f"{where}: two members are named '{dup}' (vary values that print alike?)")
    for m in ordered:
        if threads is not None:
            m.overrides[THREADS_KEY] = int(threads)
        _resolve(m)
    return Sweep(path=os.path.abspath(path), text=raw.decode("utf-8"), description=str(head.get("description", "")),
                 out_dir=out_dir, members=ordered)


def _table(value, where) -> dict:
    if not isinstance(value, dict):
        raise InputError(f"{where} must be a table")
    return value


def _check_keys(table: dict, allowed, where) -> None:
    for key in table:
        if key not in allowed:
            raise InputError(f"{where}: unknown key '{key}' (allowed: {', '.join(allowed)})")


def _dotted(key, where) -> str:
    if not isinstance(key, str) or key.count(".") != 1:
        raise InputError(f"{where}: '{key}' is not a dotted config key section.key")
    return key


# ---- one family -------------------------------------------------------------------------------
def _expand_family(fam: dict, folder: str, where: str):
    name = fam.get("name")
    if not isinstance(name, str) or not _NAME.match(name):
        raise InputError(f"{where}: every [[family]] needs a name of letters, digits, - and _ (got {name!r})")
    where = f"{where}, family '{name}'"
    _check_keys(fam, FAMILY_KEYS, where)
    if not isinstance(fam.get("base"), str):
        raise InputError(f"{where}: 'base' (a preset path or name) is required")
    base = _base_path(fam["base"], folder)
    try:
        base_cfg = load_preset(base)
    except InputError as exc:
        raise InputError(f"{where}: base preset: {exc}") from None
    common = {_dotted(k, f"{where}, set"): v for k, v in _table(fam.get("set", {}), f"{where}: set").items()}
    axes = []
    for key, spec in _table(fam.get("vary", {}), f"{where}: vary").items():
        key = _dotted(key, f"{where}, vary")
        axes.append([{key: v} for v in _values(spec, f"{where}, vary.{key}")])
    zips = fam.get("zip", [])
    if isinstance(zips, dict):
        zips = [zips]
    if not isinstance(zips, list):
        raise InputError(f"{where}: zip must be a table of lists ([[family.zip]]), got {zips!r}")
    for i, group in enumerate(zips):
        group = _table(group, f"{where}: zip")
        lists = {_dotted(k, f"{where}, zip"): _values(v, f"{where}, zip.{k}") for k, v in group.items()}
        lengths = {len(v) for v in lists.values()}
        if len(lengths) > 1:
            raise InputError(f"{where}: the lists of zip table {i + 1} differ in length ({sorted(lengths)})")
        n = lengths.pop() if lengths else 0
        axes.append([{k: v[j] for k, v in lists.items()} for j in range(n)])
    seeds = _seeds(fam.get("seeds"), base_cfg.run.seed, where)
    count = math.prod(len(axis) for axis in axes) * len(seeds)
    if count > MAX_MEMBERS:
        raise InputError(f"{where}: expands to {count} members ({' x '.join(str(len(a)) for a in axes + [seeds])}), "
                         f"beyond the {MAX_MEMBERS} a sweep may have")
    varied = [k for axis in axes for k in (axis[0] if axis else {})]
    if len(set(varied)) != len(varied) or SEED_KEY in varied:
        raise InputError(f"{where}: a key is varied twice, or run.seed is varied (use 'seeds')")
    rules = _overrides(fam.get("override", []), where)
    labels = _labels(varied)
    members = []
    for combo in itertools.product(*axes):
        params = {k: v for part in combo for k, v in part.items()}
        for seed in seeds:
            p = {**params, SEED_KEY: seed}
            overrides = {**common, **p}
            for match, values in rules:
                if all(_same(_value(k, overrides, base_cfg), v) for k, v in match.items()):
                    overrides.update(values)
            label = "_".join([name] + [f"{labels[k]}-{_fmt(v)}" for k, v in params.items()] + [f"seed-{seed}"])
            members.append(Member(name=label, family=name, parameters=p, overrides=overrides, base=base,
                                  base_config=base_cfg))
    if not members:
        raise InputError(f"{where}: expands to no members (an empty list in vary or zip?)")
    return name, members


def _base_path(base: str, folder: str) -> str:
    local = os.path.join(folder, os.path.expanduser(base))
    if os.path.exists(local):
        return local
    if os.path.exists(local + ".toml"):
        return local + ".toml"
    return resolve_preset_path(base)


def _values(spec, where) -> list:
    """A vary/zip value: a list, a range table, or one value."""
    if isinstance(spec, list):
        return list(spec)
    if isinstance(spec, dict):
        keys = set(spec)
        if not ({"start", "stop"} <= keys and len(keys & {"num", "step"}) == 1 and keys <= {"start", "stop", "num", "step"}):
            raise InputError(f"{where}: a range is {{ start, stop, num }} or {{ start, stop, step }}, got {sorted(keys)}")
        start, stop = spec["start"], spec["stop"]
        if not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                   for x in spec.values()):
            raise InputError(f"{where}: the range's start, stop, num/step must be finite numbers")
        if "num" in spec:
            num = spec["num"]
            if not isinstance(num, int) or num < 1:
                raise InputError(f"{where}: num must be a positive integer, got {num!r}")
        else:
            step = spec["step"]
            span = (stop - start) / step if step else math.nan
            if not span >= -1e-9 or not math.isfinite(span):
                raise InputError(f"{where}: step {step!r} does not lead from {start!r} to {stop!r}")
            num = min(int(math.floor(span + 1e-9)) + 1, MAX_MEMBERS + 1)  # more are refused with the family
            stop = start + (num - 1) * step
        if num > MAX_MEMBERS:
            raise InputError(f"{where}: the range has {num} values, beyond the {MAX_MEMBERS} members a sweep may have")
        if num == 1:
            return [start]
        values = [start + (stop - start) * i / (num - 1) for i in range(num)]
        if isinstance(start, int) and isinstance(stop, int) and all(float(v).is_integer() for v in values):
            return [int(v) for v in values]
        return [float(f"{v:.12g}") for v in values]
    return [spec]


def _seeds(spec, default: int, where) -> list:
    if spec is None:
        return [default]
    if isinstance(spec, int) and not isinstance(spec, bool):
        if not 1 <= spec <= MAX_MEMBERS:
            raise InputError(f"{where}: seeds must be a count from 1 to {MAX_MEMBERS}, got {spec}")
        return list(range(1, spec + 1))
    if isinstance(spec, list) and spec and all(isinstance(s, int) and not isinstance(s, bool) for s in spec):
        if len(set(spec)) != len(spec):
            raise InputError(f"{where}: seeds has duplicates: {spec}")
        return list(spec)
    raise InputError(f"{where}: seeds must be a count or a list of integers, got {spec!r}")


def _overrides(rules, where) -> list:
    if isinstance(rules, dict):
        rules = [rules]
    if not isinstance(rules, list):
        raise InputError(f"{where}: override must be a table of where and set ([[family.override]]), got {rules!r}")
    out = []
    for i, rule in enumerate(rules):
        rule = _table(rule, f"{where}: override")
        _check_keys(rule, ("where", "set"), f"{where}, override {i + 1}")
        match = {_dotted(k, f"{where}, override.where"): v for k, v in _table(rule.get("where", {}), f"{where}: override.where").items()}
        values = {_dotted(k, f"{where}, override.set"): v for k, v in _table(rule.get("set", {}), f"{where}: override.set").items()}
        out.append((match, values))
    return out


def _value(key: str, overrides: dict, base_cfg: Config):
    if key in overrides:
        return overrides[key]
    try:
        return base_cfg.get(key)
    except (InputError, AttributeError):
        return None


def _same(a, b) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool) and not isinstance(b, bool):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=0.0)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def _labels(keys) -> dict:
    """The short name of each varied key in member names: its last part, unless two share it."""
    last = [k.split(".")[1] for k in keys]
    return {k: (s if last.count(s) == 1 and s != "seed" else k) for k, s in zip(keys, last)}


def _fmt(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return f"{value:.6g}"
    if isinstance(value, (list, tuple)):
        return "x".join(_fmt(v) for v in value)
    return re.sub(r"[^A-Za-z0-9.+-]+", "-", str(value)).strip("-") or "empty"


# ---- dependencies -----------------------------------------------------------------------------------
def _family_order(families: dict, where: str) -> list:
    """Family names, every family after the one it starts ``from``; InputError for unknown or cyclic."""
    deps = {}
    for name, fam in families.items():
        src = fam.get("from")
        if src is None:
            deps[name] = None
            continue
        src = _table(src, f"{where}, family '{name}': from")
        _check_keys(src, ("family", "where"), f"{where}, family '{name}': from")
        if not isinstance(src.get("family"), str) or src["family"] not in families:
            raise InputError(f"{where}, family '{name}': from.family {src.get('family')!r} is not a family of this sweep")
        deps[name] = src["family"]
    order, done = [], set()
    for name in families:
        chain = []
        while name is not None and name not in done:
            if name in chain:
                raise InputError(f"{where}: families start from each other in a cycle ({' -> '.join(chain + [name])})")
            chain.append(name)
            name = deps[name]
        for n in reversed(chain):
            done.add(n)
            order.append(n)
    return order


def _link_sources(name: str, spec: dict, members: list, earlier: list, out_dir: str, where: str) -> None:
    """Point each member of family ``name`` at the member of ``spec["family"]`` with its seed that
    matches ``spec["where"]``: Member.source and initial.from (that member's directory)."""
    src_family = spec["family"]
    match = {_dotted(k, f"{where}, family '{name}', from.where"): v
             for k, v in _table(spec.get("where", {}), f"{where}, family '{name}': from.where").items()}
    pool = [m for m in earlier if m.family == src_family]
    for m in members:
        seed = m.parameters[SEED_KEY]
        hits = [s for s in pool if s.overrides[SEED_KEY] == seed
                and all(_same(_value(k, s.overrides, s.base_config), v) for k, v in match.items())]
        if len(hits) != 1:
            cond = ", ".join([f"{k} = {v!r}" for k, v in match.items()] + [f"run.seed = {seed}"])
            raise InputError(f"{where}, family '{name}': {len(hits)} members of family '{src_family}' have {cond}; "
                             "exactly one must (narrow from.where)")
        m.source = hits[0].name
        m.overrides["initial.from"] = os.path.join(out_dir, hits[0].name)


def _resolve(m: Member) -> None:
    """Member.config from the base preset and the overrides, or Member.error (one line)."""
    overrides = dict(m.overrides)
    try:
        base = m.base_config
        src = overrides.get("initial.from", base.initial.source)
        if src and not os.path.isabs(os.path.expanduser(str(src))):
            overrides["initial.from"] = os.path.abspath(os.path.expanduser(str(src)))  # as `taichigran run` does
        m.config = base.replace(overrides)
    except InputError as exc:
        m.error = " ".join(str(exc).split())
