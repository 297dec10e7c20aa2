"""The preset schema: typed sections, TOML loading, dotted overrides, validation.

A preset is a TOML file whose tables are the sections below; every key is optional and defaults
to the paper's value (MODEL.md section 1). SI units throughout. Unknown keys and wrong types
raise :class:`~taichigran.errors.InputError` with a one-line message naming the key.

>>> cfg = load_preset("presets/quick.toml", overrides={"shaking.amplitude": 2e-5})
>>> cfg.shaking.amplitude
2e-05
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
from dataclasses import dataclass, field
from typing import Any, get_type_hints

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from .errors import InputError
from .model.shaking import KIND_KEYS, REQUIRED_KEYS
from .model.shaking import law as shaking_law

#: default Verlet skin [particle diameters] (neighbor.skin = 0); measured fastest for the paper's beds
DEFAULT_SKIN = 0.03


@dataclass
class Particles:
    """count: number of spheres; diameter [m] (mean); density [kg/m^3];
    polydispersity: relative width of the diameter distribution (0 = monodisperse; the standard
    deviation over the mean for ``gaussian``, the half-width over the mean for ``uniform``);
    distribution: ``uniform`` or ``gaussian`` (truncated at +-2.5 sigma)."""

    count: int = 20000
    diameter: float = 140e-6
    density: float = 1600.0
    polydispersity: float = 0.0
    distribution: str = "uniform"


@dataclass
class Box:
    """size: container edge lengths [m], (Lx, Ly, Lz), walls at 0 and L;
    insertion_height: height [m] of the insertion region (0 = automatic: tall enough for a
    random loose insertion at volume fraction 0.2); the top wall sits there until shaking starts."""

    size: list = field(default_factory=lambda: [0.004, 0.004, 0.004])
    insertion_height: float = 0.0


@dataclass
class Contact:
    """Particle-particle gran/hooke/history: kn, kt [N/m]; gamma_n, gamma_t [1/s];
    xmu: Coulomb yield ratio; dampflag: 1 = tangential damping on, 0 = off."""

    kn: float = 33.81
    kt: float = 4.52
    gamma_n: float = 1.01e4
    gamma_t: float = 9.08e3
    xmu: float = 0.0
    dampflag: int = 1


@dataclass
class Wall:
    """Particle-wall hooke/history for the six walls: kn, kt [N/m]; gamma_n, gamma_t [1/s]; xmu."""

    kn: float = 90.55
    kt: float = 1.22e4
    gamma_n: float = 1.97e4
    gamma_t: float = 1.77e4
    xmu: float = 0.0


class Vectors(list):
    """Type marker of a config list whose entries are numbers or 3-vectors (``gravity.values``)."""


#: the gravity schedules of ``[gravity] schedule``
GRAVITY_SCHEDULES = ("constant", "piecewise", "function")
#: schedule -> the ``[gravity]`` keys it reads (besides ``schedule``)
GRAVITY_KEYS = {"constant": ("g",), "piecewise": ("times", "values", "interpolation"), "function": ("g", "function")}


@dataclass
class Gravity:
    """The gravitational acceleration g(t), a vector [m/s^2] on the shaking clock (g(0) before
    shaking starts), by ``schedule``:

    - ``constant`` (default): g [m/s^2] along -z;
    - ``piecewise``: ``times`` [s] (increasing) and ``values`` [m/s^2] (numbers: g along -z, or
      3-vectors: the acceleration, e.g. [0, 0, -9.81]); ``interpolation = "step"`` (default:
      g = values[k] from times[k] until times[k + 1]) or ``"linear"`` (linear between the
      points); values[0] before times[0], the last value after the last time;
    - ``function``: ``function = "module:name"``, a ``@ti.func`` g(t) -> vec3 [m/s^2]; g [m/s^2]
      is then the reference magnitude of the settle criterion and of Gamma.
    """

    g: float = 9.81
    schedule: str = "constant"
    times: list | None = None
    values: Vectors | None = None
    interpolation: str | None = None
    function: str | None = None

    def describe(self) -> str:
        """One line naming the schedule."""
        if self.schedule == "piecewise":
            points = ", ".join(f"{t:g} s: {v}" for t, v in zip(self.times, self.values))
            return f"piecewise ({self.interpolation or 'step'}) {points} [m/s^2]"
        if self.schedule == "function":
            return f"function {self.function} (reference g = {self.g:g} m/s^2)"
        return f"g = {self.g:g} m/s^2 along -z"

    @property
    def reference(self) -> float:
        """|g| [m/s^2] at t = 0 (g for a function): the scale of the settle criterion and of Gamma."""
        if self.schedule == "piecewise":
            v = self.values[0]
            return math.sqrt(sum(c * c for c in v)) if isinstance(v, list) else abs(v)
        return abs(self.g)


@dataclass
class Shaking:
    """The container motion w(t) [m] on the shaking clock (MODEL.md section 3), by ``kind``
    (the formulas: :mod:`taichigran.model.shaking`):

    - ``sine`` (default): amplitude sin(2 pi frequency t + phase), along z;
    - ``two-frequency``: plus amplitude2 sin(2 pi frequency2 t + phase2);
    - ``taps``: a half-sine of height amplitude and duration tap_duration every tap_period;
    - ``ramp``: the sinusoid with its amplitude ramped linearly from amplitude to amplitude_end
      over ramp_time, then constant;
    - ``horizontal``: the sinusoid along x;
    - ``"module:Class"``: a user :class:`~taichigran.engine.container.ContainerMotion`, built with
      the other keys of the table as keyword arguments (``parameters``) and given amplitude,
      frequency and phase through its ``set``.

    amplitude, amplitude2, amplitude_end [m]; frequency, frequency2 [Hz]; phase, phase2 [rad];
    tap_duration, tap_period, ramp_time, duration [s] (of shaking in a run). A built-in kind reads
    only its keys (:data:`taichigran.model.shaking.KIND_KEYS`); the others are an error.
    """

    amplitude: float = 3e-5
    frequency: float = 100.0
    phase: float = 0.0
    duration: float = 1.0
    kind: str = "sine"
    amplitude2: float | None = None
    frequency2: float | None = None
    phase2: float | None = None
    tap_duration: float | None = None
    tap_period: float | None = None
    amplitude_end: float | None = None
    ramp_time: float | None = None
    parameters: dict = field(default_factory=dict)

    @property
    def is_user_class(self) -> bool:
        return ":" in self.kind

    def law(self):
        """The Python law (:mod:`taichigran.model.shaking`) of a built-in kind, None for a user class."""
        return None if self.is_user_class else shaking_law(self.kind, dataclasses.asdict(self))


@dataclass
class Settle:
    """Sedimentation: ends when the mean kinetic energy per particle is below
    ke_threshold * m g d (after at least the free-fall time of the insertion region),
    or fails after max_time [s]; the criterion is checked every check_interval [s]."""

    ke_threshold: float = 1e-4
    max_time: float = 0.5
    check_interval: float = 1e-3


@dataclass
class Neighbor:
    """skin [m] of the Verlet list (0 = the default, 0.03 d); the list is rebuilt when a particle
    has moved more than skin/2 relative to the container since the last build. A performance
    setting only: the trajectory is bitwise the same for every skin."""

    skin: float = 0.0


@dataclass
class Run:
    """dt: time step [s]; seed: RNG seed (insertion, sizes); arch: Taichi backend of the engine
    (:data:`ENGINE_ARCHS`: cpu, cuda, or gpu for the best GPU backend, which must then be CUDA);
    threads: CPU threads (0 = all cores)."""

    dt: float = 1e-7
    seed: int = 1
    arch: str = "cpu"
    threads: int = 0


@dataclass
class Output:
    """What a preset-driven run writes (see ``taichigran.run``). Intervals in simulated seconds
    of shaking; 0 disables. msd_waiting_times [s] (shaking clock); msd_lags_per_decade;
    body_point_radius [m] (0 = d/2) of the body-fixed scatterer; checkpoint_every [s] of wall
    clock; analyze: run ``taichigran analyze`` at the end."""

    frame_interval: float = 0.01
    observable_interval: float = 1e-3
    checkpoint_every: float = 300.0
    msd_waiting_times: list = field(default_factory=lambda: [0.0])
    msd_lags_per_decade: int = 10
    msd_per_particle_lags: list = field(default_factory=lambda: [0.1])
    body_point_radius: float = 0.0
    analyze: bool = True
    description: str = ""


@dataclass
class Initial:
    """Start from a saved run instead of insertion + settling: ``from`` is a run directory (or its
    trajectory file, checkpoint, LAMMPS data file or dump); at_packing_fraction > 0: the first
    stored frame after shaking started at which the packing fraction crosses this value from
    below (a trajectory or dump whose first shaking frame is already at or above it, or that
    never reaches it, is refused); 0: the last state. at_packing_fraction_rise > 0 instead: the
    threshold is the first shaking frame's packing fraction plus this rise (robust to the
    seed-to-seed scatter of the settled bed). packing_definition: the definition of that packing
    fraction (centers: the paper's, surfaces, bulk, core; see :mod:`taichigran.analysis.packing`)."""

    source: str = ""
    at_packing_fraction: float = 0.0
    at_packing_fraction_rise: float = 0.0
    packing_definition: str = "centers"


#: the kinds of user code a ``[hooks.NAME]`` table names (exactly one per table)
HOOK_KINDS = ("force", "observable", "callback")


@dataclass
class Hook:
    """One ``[hooks.NAME]`` table: user code, named ``"module:name"`` (a ``.py`` file next to the
    preset, or an importable module; see :mod:`taichigran.scripting`), exactly one of

    - force: a ``@ti.func`` extra force compiled into the step (:mod:`taichigran.engine.extra_forces`);
    - observable: ``f(ctx, **params)`` -> a number or a fixed-shape array, stored in
      ``/observables/NAME`` of trajectory.h5;
    - callback: ``f(ctx, **params)`` run between steps (logging, steering, ``ctx.stop()``);

    params: a table of numbers (or lists of numbers): a force's struct ``p``, or the keyword
    arguments of an observable or a callback (which may also take strings and booleans);
    every [s] of shaking (observable: default output.observable_interval; callback: every or at
    is needed); at: shaking times [s] (observable, callback); unit: the observable's unit
    (H5MD units module notation, e.g. "m", "m s-1"; "" dimensionless)."""

    force: str = ""
    observable: str = ""
    callback: str = ""
    params: dict = field(default_factory=dict)
    every: float = 0.0
    at: list = field(default_factory=list)
    unit: str = ""

    @property
    def kind(self) -> str:
        """force, observable or callback."""
        return next(k for k in HOOK_KINDS if getattr(self, k))

    @property
    def spec(self) -> str:
        """The "module:name" of its code."""
        return getattr(self, self.kind)


SECTIONS = {
    "particles": Particles,
    "box": Box,
    "contact": Contact,
    "wall": Wall,
    "gravity": Gravity,
    "shaking": Shaking,
    "settle": Settle,
    "neighbor": Neighbor,
    "run": Run,
    "output": Output,
    "initial": Initial,
}

# TOML names that are not Python identifiers
_ALIASES = {("initial", "from"): "source"}
_TOML_NAMES = {(s, attr): key for (s, key), attr in _ALIASES.items()}

ARCHS = ("cpu", "gpu", "cuda", "vulkan", "metal", "opengl")  # Taichi's backends (the renderers take any)
#: the backends the engine runs on (run.arch; gpu: the best GPU backend Taichi finds, which must
#: be CUDA): the engine computes in f64, and Taichi's vulkan, metal and opengl backends do not
#: compile its 64-bit sin and cos (vulkan), or any f64 (metal)
ENGINE_ARCHS = ("cpu", "cuda", "gpu")
#: the packing-fraction definitions (taichigran.analysis.packing), for initial.packing_definition
PACKING_DEFINITIONS = ("centers", "surfaces", "bulk", "core")


@dataclass
class Config:
    """A fully resolved run description: one attribute per section, and ``base_dir``: the
    directory of the preset it was loaded from ("": the current directory), where the user code
    the preset names (``"module:name"``) is looked up; not a TOML key (kept by :meth:`replace`)."""

    particles: Particles = field(default_factory=Particles)
    box: Box = field(default_factory=Box)
    contact: Contact = field(default_factory=Contact)
    wall: Wall = field(default_factory=Wall)
    gravity: Gravity = field(default_factory=Gravity)
    shaking: Shaking = field(default_factory=Shaking)
    settle: Settle = field(default_factory=Settle)
    neighbor: Neighbor = field(default_factory=Neighbor)
    run: Run = field(default_factory=Run)
    output: Output = field(default_factory=Output)
    initial: Initial = field(default_factory=Initial)
    #: the ``[hooks.NAME]`` tables: name -> :class:`Hook`
    hooks: dict = field(default_factory=dict)
    base_dir: str = field(default="", compare=False)

    # ---- derived quantities -------------------------------------------------------------
    @property
    def particle_mass(self) -> float:
        """Mass [kg] of a sphere of the mean diameter."""
        return self.particles.density * math.pi * self.particles.diameter**3 / 6.0

    @property
    def skin(self) -> float:
        """Verlet skin [m]."""
        return self.neighbor.skin if self.neighbor.skin > 0 else DEFAULT_SKIN * self.particles.diameter

    @property
    def gamma(self) -> float | None:
        """Dimensionless peak acceleration Gamma of a built-in motion for |g| at t = 0 (the sine's
        A (2 pi f)^2 / g, :mod:`taichigran.model.shaking`); None where the kind defines none
        (two-frequency, taps, a user class: the engine's ``Simulation.gamma`` asks the motion)."""
        law = self.shaking.law()
        return None if law is None else law.gamma(self.gravity.reference)

    # ---- conversion ---------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Nested plain dict with TOML key names (``hooks`` only when there are any, with the
        keys each hook sets)."""
        out = {}
        for name in SECTIONS:
            sec = getattr(self, name)
            keys = _written_keys(name, sec)
            out[name] = {
                _TOML_NAMES.get((name, f.name), f.name): _plain(getattr(sec, f.name))
                for f in dataclasses.fields(sec) if f.name in keys
            }
            if name == "shaking":
                out[name].update({k: _plain(v) for k, v in sec.parameters.items()})
        if self.hooks:
            out["hooks"] = {name: _hook_table(h) for name, h in self.hooks.items()}
        return out

    def to_toml(self) -> str:
        """The resolved config as TOML text (loads back to an equal Config)."""
        lines = []
        for name, table in self.to_dict().items():
            if name == "hooks":
                for hook, keys in table.items():
                    lines.append(f"[hooks.{hook}]")
                    lines += [f"{key} = {_toml_value(value)}" for key, value in keys.items()]
                    lines.append("")
                continue
            lines.append(f"[{name}]")
            for key, value in table.items():
                lines.append(f"{key} = {_toml_value(value)}")
            lines.append("")
        return "\n".join(lines)

    def get(self, dotted: str) -> Any:
        section, key = _split_key(dotted)
        return getattr(getattr(self, section), _ALIASES.get((section, key), key))

    def replace(self, overrides: dict) -> "Config":
        """A copy with dotted-key overrides applied and validated: ``section.key``, or
        ``hooks.NAME.params.KEY`` (and ``hooks.NAME.every``/``at``/``unit``) for a hook of the config."""
        data = self.to_dict()
        for section, key in (("shaking", "kind"), ("gravity", "schedule")):
            new = overrides.get(f"{section}.{key}")
            if new is not None:  # a new kind: only the keys both kinds read carry over
                kept = ()
                if section == "shaking" and isinstance(new, str):
                    reads = COMMON_SHAKING_KEYS if ":" in new else KIND_KEYS.get(new, ())
                    kept = ("duration",) + tuple(k for k in COMMON_SHAKING_KEYS if k in reads)
                data[section] = {k: v for k, v in data[section].items() if k in kept}
        for dotted, value in overrides.items():
            if isinstance(dotted, str) and dotted.split(".", 1)[0] == "hooks":
                _override_hook(data.get("hooks", {}), dotted, value)
                continue
            section, key = _split_key(dotted)
            data.setdefault(section, {})[key] = value
        cfg = from_dict(data)
        cfg.base_dir = self.base_dir
        return cfg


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
        return {f.name for f in dataclasses.fields(sec)}
    return {k for k in keys if getattr(sec, k) is not None}


def _hook_table(hook: Hook) -> dict:
    defaults = Hook()
    return {f.name: _plain(getattr(hook, f.name)) for f in dataclasses.fields(hook)
            if getattr(hook, f.name) != getattr(defaults, f.name)}


def _plain(value):
    if isinstance(value, tuple):
        return list(value)
    return value


def _toml_value(value) -> str:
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
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {value!r} as TOML")


def _suggest(word: str, choices) -> str:
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.5)
    return f" (did you mean '{close[0]}'?)" if close else ""


#: the keys of a hook table that ``hooks.NAME.KEY`` overrides may set (not its code)
HOOK_OVERRIDE_KEYS = ("every", "at", "unit")


def _override_hook(tables: dict, dotted: str, value) -> None:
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


def _split_key(dotted: str) -> tuple[str, str]:
    if not isinstance(dotted, str) or dotted.count(".") != 1:
        raise InputError(f"config key '{dotted}' must have the form section.key")
    section, key = dotted.split(".")
    if section not in SECTIONS:
        raise InputError(f"unknown config section '{section}'{_suggest(section, SECTIONS)}")
    return section, key


def _coerce(section: str, key: str, value, typ):
    where = f"{section}.{key}"
    if typ is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"{where} must be a number, got {value!r}")
        return float(value)
    if typ is int:
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(f"{where} must be an integer, got {value!r}")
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


def from_dict(data: dict) -> Config:
    """Build and validate a Config from nested TOML-style tables."""
    if not isinstance(data, dict):
        raise InputError("a preset must be a TOML document of tables")
    sections = {}
    for name, table in data.items():
        if name == "hooks":
            sections["hooks"] = _hooks_from_dict(table)
            continue
        if name not in SECTIONS:
            raise InputError(f"unknown config section '{name}'{_suggest(name, SECTIONS)}")
        if not isinstance(table, dict):
                raise InputError(f"'{name}' must be a table ([{name}])")
        cls = SECTIONS[name]
        hints = get_type_hints(cls)
        known = {_TOML_NAMES.get((name, f.name), f.name): f.name for f in dataclasses.fields(cls)}
        known.pop("parameters", None)  # [shaking]: not a key; a user class's own keys
        kwargs = {}
        if name == "shaking":
            table = _shaking_table(table, kwargs)
        elif name == "gravity":
            _check_gravity_keys(table)
        for key, value in table.items():
            if key not in known:
                raise InputError(f"unknown key '{name}.{key}'{_suggest(key, known)}")
            attr = known[key]
            kwargs[attr] = _coerce(name, key, value, _optional_inner(hints[attr]))
        sections[name] = cls(**kwargs)
    cfg = Config(**sections)
    validate(cfg)
    return cfg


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


def _hooks_from_dict(tables) -> dict:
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
                raise InputError(f"unknown key '{where}.{key}'{_suggest(key, known)}")
            kwargs[key] = (_hook_params(f"{where}.params", value) if key == "params"
                           else _coerce(where, key, value, hints[key]))
        kinds = [k for k in HOOK_KINDS if kwargs.get(k)]
        if len(kinds) != 1:
            raise InputError(f"{where} must name exactly one of {', '.join(HOOK_KINDS)} (\"module:name\"), "
                             f"got {', '.join(kinds) or 'none'}")
        hook = Hook(**kwargs)
        _non_negative(f"{where}.every", hook.every)
        for t in hook.at:
            _non_negative(f"{where}.at", t)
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


#: the [shaking] keys a user motion class shares with the built-in kinds (given to its ``set``)
COMMON_SHAKING_KEYS = ("amplitude", "frequency", "phase")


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
                         f"got {kind!r}{_suggest(kind, KIND_KEYS)}")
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


def _validate_gravity(g: Gravity) -> None:
    if not math.isfinite(g.g):
        raise InputError("gravity.g must be finite")
    if g.schedule == "piecewise":
        times, values = g.times, g.values
        if len(times) != len(values) or not times:
            raise InputError(f"gravity.times and gravity.values must have the same length >= 1, "
                             f"got {len(times)} and {len(values)}")
        if not all(math.isfinite(t) for t in times) or any(b <= a for a, b in zip(times, times[1:])):
            raise InputError(f"gravity.times must be finite and strictly increasing, got {times}")
        if len({isinstance(v, list) for v in values}) != 1:
            raise InputError("gravity.values must be all numbers (g along -z) or all 3-vectors")
        if not all(math.isfinite(c) for v in values for c in (v if isinstance(v, list) else [v])):
            raise InputError("gravity.values must be finite")
        if g.interpolation not in (None, "step", "linear"):
            raise InputError(f"gravity.interpolation must be 'step' or 'linear', got {g.interpolation!r}")


def _validate_shaking(s: Shaking) -> None:
    _non_negative("shaking.duration", s.duration)
    for key in COMMON_SHAKING_KEYS if s.is_user_class else KIND_KEYS[s.kind]:
        value = getattr(s, key)
        if value is None:
            continue
        if key.startswith("phase"):
            if not math.isfinite(value):
                raise InputError(f"shaking.{key} must be finite")
        elif key in ("tap_duration", "tap_period", "ramp_time"):
            _positive(f"shaking.{key}", value)
        else:
            _non_negative(f"shaking.{key}", value)
    if s.kind == "taps" and s.tap_duration > s.tap_period:
        raise InputError(f"shaking.tap_duration ({s.tap_duration:g} s) must not exceed shaking.tap_period "
                         f"({s.tap_period:g} s)")


def _positive(where: str, value: float):
    if not (value > 0) or not math.isfinite(value):
        raise InputError(f"{where} must be positive and finite, got {value!r}")


def _non_negative(where: str, value: float):
    if not (value >= 0) or not math.isfinite(value):
        raise InputError(f"{where} must be >= 0 and finite, got {value!r}")


def validate(cfg: Config) -> None:
    """Physical sanity: positive sizes, a box the particles fit in, known enums.
    The time-step stability check needs the contact law and lives in the engine
    (:func:`taichigran.model.stability.check_time_step`)."""
    p = cfg.particles
    if p.count < 1:
        raise InputError(f"particles.count must be >= 1, got {p.count}")
    _positive("particles.diameter", p.diameter)
    _positive("particles.density", p.density)
    _non_negative("particles.polydispersity", p.polydispersity)
    if p.distribution not in ("uniform", "gaussian"):
        raise InputError(f"particles.distribution must be 'uniform' or 'gaussian', got {p.distribution!r}")
    if p.distribution == "uniform" and p.polydispersity >= 1:
        raise InputError("particles.polydispersity must be < 1 for a uniform distribution")
    if p.distribution == "gaussian" and p.polydispersity * 2.5 >= 1:
        raise InputError("particles.polydispersity must be < 0.4 for a gaussian distribution")
    if len(cfg.box.size) != 3:
        raise InputError(f"box.size must have 3 lengths, got {cfg.box.size}")
    for v in cfg.box.size:
        _positive("box.size", v)
    _non_negative("box.insertion_height", cfg.box.insertion_height)
    dmax = p.diameter * (1 + (2.5 if p.distribution == "gaussian" else 1) * p.polydispersity)
    if min(cfg.box.size) <= dmax:
        raise InputError(f"box.size {cfg.box.size} is not larger than the largest particle ({dmax:g} m)")
    for sec in ("contact", "wall"):
        s = getattr(cfg, sec)
        _positive(f"{sec}.kn", s.kn)
        _non_negative(f"{sec}.kt", s.kt)
        _non_negative(f"{sec}.gamma_n", s.gamma_n)
        _non_negative(f"{sec}.gamma_t", s.gamma_t)
        _non_negative(f"{sec}.xmu", s.xmu)
        if s.xmu > 0 and s.kt <= 0:
            raise InputError(f"{sec}.kt must be positive when {sec}.xmu > 0")
    if cfg.contact.dampflag not in (0, 1):
        raise InputError(f"contact.dampflag must be 0 or 1, got {cfg.contact.dampflag}")
    _validate_gravity(cfg.gravity)
    _validate_shaking(cfg.shaking)
    _positive("settle.ke_threshold", cfg.settle.ke_threshold)
    _positive("settle.max_time", cfg.settle.max_time)
    _positive("settle.check_interval", cfg.settle.check_interval)
    _non_negative("neighbor.skin", cfg.neighbor.skin)
    _positive("run.dt", cfg.run.dt)
    if cfg.run.arch in ARCHS and cfg.run.arch not in ENGINE_ARCHS:
        raise InputError(f"run.arch = {cfg.run.arch!r}: the engine computes in f64, which Taichi's {cfg.run.arch} "
                         f"backend does not compile; use cpu or cuda")
    if cfg.run.arch not in ENGINE_ARCHS:
        raise InputError(f"run.arch must be one of {', '.join(ENGINE_ARCHS)}, got {cfg.run.arch!r}")
    if cfg.run.threads < 0:
        raise InputError(f"run.threads must be >= 0, got {cfg.run.threads}")
    o = cfg.output
    for key in ("frame_interval", "observable_interval", "checkpoint_every", "body_point_radius"):
        _non_negative(f"output.{key}", getattr(o, key))
    for v in o.msd_waiting_times:
        _non_negative("output.msd_waiting_times", v)
    for v in o.msd_per_particle_lags:
        _positive("output.msd_per_particle_lags", v)
    if o.msd_lags_per_decade < 1:
        raise InputError("output.msd_lags_per_decade must be >= 1")
    _non_negative("initial.at_packing_fraction", cfg.initial.at_packing_fraction)
    if cfg.initial.at_packing_fraction >= 0.75:
        raise InputError("initial.at_packing_fraction must be below 0.75")
    _non_negative("initial.at_packing_fraction_rise", cfg.initial.at_packing_fraction_rise)
    if cfg.initial.at_packing_fraction > 0 and cfg.initial.at_packing_fraction_rise > 0:
        raise InputError("initial.at_packing_fraction and initial.at_packing_fraction_rise: set one, not both")
    if cfg.initial.packing_definition not in PACKING_DEFINITIONS:
        raise InputError(f"initial.packing_definition must be one of {', '.join(PACKING_DEFINITIONS)}, "
                         f"got {cfg.initial.packing_definition!r}")
    # the particles must fit: the settled bed (random packing, phi ~ 0.6) inside the box
    mean_d3 = p.diameter**3 * (1 + 3 * (p.polydispersity**2 if p.distribution == "gaussian" else p.polydispersity**2 / 3))
    solid = p.count * math.pi * mean_d3 / 6
    volume = cfg.box.size[0] * cfg.box.size[1] * cfg.box.size[2]
    if solid > 0.58 * volume:
        raise InputError(
            f"{p.count} particles (solid volume {solid:.3g} m^3) do not fit in box.size {cfg.box.size}: "
            f"a random packing (phi ~ 0.58) of them needs {solid / 0.58:.3g} m^3, the box has {volume:.3g} m^3"
        )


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


def with_absolute_code_paths(cfg: Config, base_dir: str) -> Config:
    """``cfg`` with every "module:name" of user code that names a file next to the preset
    (relative to ``base_dir``) rewritten with the file's absolute path, so that the run's stored
    config finds it wherever the run is resumed from: the hooks, and ``shaking.kind`` and
    ``gravity.function`` where those are "module:name". Nothing is imported."""
    from .scripting.loader import absolute_spec

    hooks = {}
    for name, hook in cfg.hooks.items():
        hooks[name] = dataclasses.replace(hook, **{hook.kind: absolute_spec(hook.spec, base_dir)})
    overrides = {}
    for key in ("shaking.kind", "gravity.function"):
        section, attr = key.split(".")
        value = getattr(getattr(cfg, section), attr, None)
        if isinstance(value, str) and ":" in value:
            new = absolute_spec(value, base_dir)
            if new != value:
                overrides[key] = new
    out = cfg.replace(overrides) if overrides else cfg
    if hooks != cfg.hooks:
        out = dataclasses.replace(out, hooks=hooks)
    return out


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


def config_from_toml(text: str, source: str) -> Config:
    """Parse and validate a TOML document (a preset, a run's ``config.toml``, the config stored in a
    trajectory or checkpoint) into a :class:`Config`. ``source`` names where the text came from in
    the one-line InputError ("malformed TOML in SOURCE: ...")."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"malformed TOML in {source}: {exc}") from None
    return from_dict(data)


def presets_dir() -> str:
    """The folder of the bundled presets (``presets/`` beside the package)."""
    here = os.path.dirname(os.path.abspath(__file__))
    return os.path.join(os.path.dirname(here), "presets")


def bundled_presets() -> dict[str, str]:
    """{name: path} of the bundled run presets in :func:`presets_dir`, by name (the sweep files
    beside them left out)."""
    import glob

    from .sweep.spec import is_sweep_file  # sweep.spec imports this module

    paths = sorted(glob.glob(os.path.join(presets_dir(), "*.toml")))
    return {os.path.splitext(os.path.basename(p))[0]: p for p in paths if not is_sweep_file(p)}


def resolve_preset_path(path) -> str:
    path = os.fspath(path)
    if os.path.exists(path):
        return path
    if os.sep not in path and "/" not in path:
        name = path if path.endswith(".toml") else path + ".toml"
        candidate = os.path.join(presets_dir(), name)
        if os.path.exists(candidate):
            return candidate
    return path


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
