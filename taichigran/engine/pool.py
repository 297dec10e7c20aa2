"""The Taichi side of a Simulation, and the pool that reuses it.

An :class:`Engine` holds the fields (state, neighbour list, step parameters, schedules,
diagnostics) and, through them, the compiled kernels. Compiling the kernels for a new set of
fields takes seconds, so engines are pooled: a new Simulation with the same structure (N, box,
neighbour grid, built-in motion and gravity kinds, extra force terms) takes over the fields and
kernels of a closed one, reset to zero, its motion, gravity and extra force terms given the new
parameters.
"""

from dataclasses import dataclass

import numpy as np

from .cpu_schedule import WorkerSchedule
from .diagnostics import Diagnostics
from .extra_forces import ExtraForceTerms
from .per_step_schedule import PerStepSchedule
from .neighbors import NeighborList
from .ordering import Locality, RowPermutation
from .state import ParticleState
from .step import StepOperations

POOL_SIZE = 6  # closed engines kept for reuse

_pool: dict = {}  # structure key -> free engines


@dataclass(frozen=True)
class BuiltIn:
    """A built-in motion or gravity schedule the pool may share: made as ``cls(**parameters)``,
    or taken over from a pooled engine with the same ``cls`` and ``structure`` (what its
    kernels are compiled for, e.g. the number of points of a schedule) through
    ``set_parameters(**parameters)``."""

    cls: type
    parameters: dict
    structure: tuple = ()

    @property
    def key(self) -> tuple:
        return (self.cls, self.structure)

    def make(self):
        return self.cls(**self.parameters)


class Engine:
    """The fields and kernels for n particles in a box [m] (3,), with the neighbour grid ``grid``
    (the :class:`~taichigran.engine.neighbors.NeighborList` arguments), a container motion and a
    gravity schedule (objects, or :class:`BuiltIn` recipes) and the
    :class:`~taichigran.engine.extra_forces.ExtraForce` terms compiled into its step.

    state, nlist, motion, gravity; extra (the compiled extra force terms); ops (the step
    operations and their fields); worker_schedule (the CPU schedule); per_step_schedule (the
    per-step kernels); diagnostics; locality (the order's decay measure); permutation (the reorder).
    """

    def __init__(self, n, box, grid, motion, gravity, extra_forces=()):
        self.n = n
        box = np.asarray(box, dtype=np.float64)
        self.state = ParticleState(n)
        self.nlist = NeighborList(n, **grid)
        self.motion = motion.make() if isinstance(motion, BuiltIn) else motion
        self.gravity = gravity.make() if isinstance(gravity, BuiltIn) else gravity
        self.extra = ExtraForceTerms(extra_forces)
        self.ops = StepOperations(n, box, self.state, self.nlist, self.motion, self.gravity, self.extra)
        self.worker_schedule = WorkerSchedule(self.ops)
        self.per_step_schedule = PerStepSchedule(self.ops)
        self.diagnostics = Diagnostics(self.ops)
        self.locality = Locality(self.state, self.nlist)
        self.permutation = RowPermutation(self.state, self.nlist)
        self.key = None

    def reset(self) -> None:
        """Zero the state, the container and the diagnostics; empty the neighbour list."""
        s = self.state
        for f in (s.position, s.velocity, s.angular_velocity, s.force, s.torque, s.omega_integral,
                  s.omega_abs_integral, s.wall_shear, s.wall_sheared):
            f.fill(0)
        self.ops.reset()
        self.diagnostics.reset()
        for flag in self.nlist.flags():
            flag.fill(0)
        self.nlist.clear_history()
        self.worker_schedule.reset()


def acquire(n, box, grid, motion, gravity, extra_forces=()) -> Engine:
    """A free pooled engine of this structure, reset, or a new one. motion, gravity:
    :class:`BuiltIn` recipes (shared through the pool) or objects (always a new engine: its
    kernels are compiled for those objects; it is not pooled). Engines are keyed on the extra
    force terms' functions and parameter names as well (their kernels are compiled with them); a
    reused engine takes the terms' parameter values."""
    extra_forces = tuple(extra_forces)
    poolable = isinstance(motion, BuiltIn) and isinstance(gravity, BuiltIn)
    key = ((n, tuple(box), tuple(sorted(grid.items())), motion.key, gravity.key,
            tuple((f.name,) + f.structure for f in extra_forces)) if poolable else None)
    free = _pool.get(key) if poolable else None
    if free:
        engine = free.pop()
        engine.reset()
        engine.motion.set_parameters(**motion.parameters)
        engine.gravity.set_parameters(**gravity.parameters)
        for f in extra_forces:
            engine.extra.set(f.name, **f.params)
    else:
        engine = Engine(n, box, grid, motion, gravity, extra_forces)
    engine.key = key
    return engine


def release(engine: Engine) -> None:
    """Return a closed Simulation's engine to the pool (one with a caller's motion or gravity is
    dropped); the oldest free engine beyond POOL_SIZE frees its fields."""
    if engine.key is None:
        return
    _pool.setdefault(engine.key, []).append(engine)
    free = [(k, e) for k, lst in _pool.items() for e in lst]
    if len(free) > POOL_SIZE:  # forget the oldest free engine
        k, e = free[0]
        _pool[k].remove(e)
        e.state.destroy()
        e.nlist.destroy()
