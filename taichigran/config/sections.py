"""The sections of a preset: one dataclass per TOML table, each key with its type, its SI unit
and its default (the paper's value) documented where it is defined, and the constants that name
the choices a key takes.

The tables and what reads them: :class:`taichigran.config.document.Config` holds one of each;
parsing (:mod:`.parsing`) fills them from TOML, :mod:`.validation` checks them, :mod:`.writer`
writes them back.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from ..model.packing import DEFINITIONS
from ..model.shaking import law as shaking_law

#: default Verlet skin [particle diameters] (neighbor.skin = 0); measured fastest for the paper's beds
DEFAULT_SKIN = 0.03


@dataclass
class Particles:
    """count: number of spheres; diameter [m] (mean); density [kg/m^3];
    polydispersity: relative width of the diameter distribution (0 = monodisperse; the standard
    deviation over the mean for ``gaussian``, the half-width over the mean for ``uniform``);
    distribution: ``uniform`` or ``gaussian`` (truncated at +-2.5 sigma). Limits: masses within
    f64; count x ~15 list slots <= 2^31 - 1 (int32 field indices); the run within the memory."""

    count: int = 20000
    diameter: float = 140e-6
    density: float = 1600.0
    polydispersity: float = 0.0
    distribution: str = "uniform"


@dataclass
class Box:
    """size: container edge lengths [m], (Lx, Ly, Lz), walls at 0 and L;
    insertion_height: height [m] of the insertion region (0 = automatic: tall enough for a
    random loose insertion at volume fraction 0.2); the top wall sits there until shaking starts.
    Limit: the neighbour grid over the box and the container's reach <= 2^31 - 1 cells."""

    size: list = field(default_factory=lambda: [0.004, 0.004, 0.004])
    insertion_height: float = 0.0


@dataclass
class Contact:
    """Particle-particle gran/hooke/history: kn, kt [N/m]; gamma_n, gamma_t [1/s];
    xmu: Coulomb yield ratio; dampflag: 1 = tangential damping on, 0 = off. Limits (pair and
    wall alike): sqrt(k / m) within f64; the overlap at the config's speeds and under the settled
    bed's weight below a radius (:mod:`taichigran.config.validation`)."""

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


#: the [shaking] keys a user motion class shares with the built-in kinds (given to its ``set``)
COMMON_SHAKING_KEYS = ("amplitude", "frequency", "phase")


@dataclass
class Shaking:
    """The container motion w(t) [m] on the shaking clock (docs/model.md section 3: container
    motion), by ``kind`` (the formulas: :mod:`taichigran.model.shaking`):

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
    only its keys (:data:`taichigran.model.shaking.KIND_KEYS`); the others are an error. Limits:
    periods and tap_duration > 2 run.dt (Nyquist); the peak speed within the contacts' reach
    (:class:`Contact`); the amplitude within the grid's (:class:`Box`); duration <= 2^53 steps.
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
    """The preparation before shaking (docs/model.md, "Protocol"): placement, then sedimentation.

    placement: ``"insertion"`` (default): random non-overlapping centres in the insertion region
    (box.insertion_height), at rest; ``"overlapping"``: uniform random centres in the whole box,
    overlaps allowed, relaxed before gravity acts (the overlaps removed by steepest descent on the
    overlap energy, :func:`taichigran.model.insertion.relax_overlaps`; the lid at box.size[2]).

    Sedimentation ends, by default, when the mean kinetic energy per particle is below
    ke_threshold * m g d (after at least the free-fall time of the insertion region; a larger
    threshold starts the shaking earlier, while the bed still moves), or fails after max_time
    [s]; the criterion is checked every check_interval [s]. time > 0 [s] instead: the shaking
    starts after exactly this much settling, at rest or not (the bed must be below the lid).

    xmu, wall_xmu: the pair and wall Coulomb ratios during settling, when they differ from the
    shaking's contact.xmu and wall.xmu (unset: the same); e.g. settling with friction, then
    frictionless shaking. The state (positions, velocities, spins, orientations) is carried into
    the shaking; the contacts' shear histories start empty there (as with initial.from)."""

    ke_threshold: float = 1e-4
    max_time: float = 0.5
    check_interval: float = 1e-3
    time: float = 0.0
    placement: str = "insertion"
    xmu: float | None = None
    wall_xmu: float | None = None


@dataclass
class Neighbor:
    """skin [m] of the Verlet list (0 = the default, 0.03 d); the list is rebuilt when a particle
    has moved more than skin/2 relative to the container since the last build. A performance
    setting only: the trajectory is bitwise the same for every skin."""

    skin: float = 0.0


@dataclass
class Run:
    """dt: time step [s]; seed: RNG seed (insertion, sizes), >= 0; arch: Taichi backend of the
    engine (:data:`ENGINE_ARCHS`: cpu, cuda, or gpu for the best GPU backend, which must then be
    CUDA); threads: CPU threads (0 = all cores; more than the cores run as the cores). dt: below
    the springs' stability limit, >= the shortest contact time / 1e5 (finer resolves nothing);
    every time of the config <= 2^53 steps (:data:`taichigran.run.plan.MAX_STEPS`)."""

    dt: float = 1e-7
    seed: int = 1
    arch: str = "cpu"
    threads: int = 0


@dataclass
class Output:
    """What a preset-driven run writes (see ``taichigran.run``). Intervals in simulated seconds
    of shaking; 0 disables. msd_waiting_times [s] (shaking clock); msd_lags_per_decade;
    body_point_radius [m] (0 = d/2) of the body-fixed scatterer; checkpoint_every [s] of wall
    clock; analyze: run ``taichigran analyze`` at the end. Waiting times within shaking.duration;
    lags >= one step; a grid finer than a step holds every step; its tables within the memory."""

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
    fraction (centers: the paper's, surfaces, bulk, core; see :mod:`taichigran.model.packing`)."""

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

#: (section, TOML key) -> attribute, for the TOML names that are not Python identifiers
ALIASES = {("initial", "from"): "source"}
#: (section, attribute) -> TOML key: the inverse of :data:`ALIASES`
TOML_NAMES = {(s, attr): key for (s, key), attr in ALIASES.items()}

ARCHS = ("cpu", "gpu", "cuda", "vulkan", "metal", "opengl")  # Taichi's backends (the renderers take any)
#: the backends the engine runs on (run.arch; gpu: the best GPU backend Taichi finds, which must
#: be CUDA): the engine computes in f64, and Taichi's vulkan, metal and opengl backends do not
#: compile its 64-bit sin and cos (vulkan), or any f64 (metal)
ENGINE_ARCHS = ("cpu", "cuda", "gpu")
#: the packing-fraction definitions (:mod:`taichigran.model.packing`), for initial.packing_definition
PACKING_DEFINITIONS = DEFINITIONS

