"""The Taichi side of a Simulation, and the pool that reuses it.

An :class:`Engine` holds the fields (state, neighbour list, step parameters, schedules,
diagnostics) and, through them, the compiled kernels. Compiling the kernels for a new set of
fields takes seconds, so engines are pooled: a new Simulation with the same structure (N, box,
neighbour grid, motion type, extra force terms) takes over the fields and kernels of a closed one,
reset to zero.
"""

import numpy as np

from .container import SinusoidalShaking
from .cpu_schedule import WorkerSchedule
from .diagnostics import Diagnostics
from .extra_forces import ExtraForceTerms
from .gpu_schedule import PerStepSchedule
from .neighbors import NeighborList
from .ordering import Locality
from .state import ParticleState
from .step import StepOperations

POOL_SIZE = 6  # closed engines kept for reuse

_pool: dict = {}  # structure key -> free engines


class Engine:
    """The fields and kernels for n particles in a box [m] (3,), with the neighbour grid ``grid``
    (the :class:`~taichigran.engine.neighbors.NeighborList` arguments), a container motion
    (None: a :class:`~taichigran.engine.container.SinusoidalShaking`, set by the Simulation) and
    the :class:`~taichigran.engine.extra_forces.ExtraForce` terms compiled into its step.

    state, nlist, motion; extra (the compiled extra force terms); ops (the step operations and
    their fields); worker_schedule (the CPU schedule); per_step_schedule (the per-step kernels);
    diagnostics; locality (the order's decay measure).
    """

    def __init__(self, n, box, grid, motion, extra_forces=()):
        self.n = n
        box = np.asarray(box, dtype=np.float64)
        self.state = ParticleState(n)
        self.nlist = NeighborList(n, **grid)
        self.motion = motion if motion is not None else SinusoidalShaking(0.0, 0.0, 0.0)
        self.extra = ExtraForceTerms(extra_forces)
        self.ops = StepOperations(n, box, self.state, self.nlist, self.motion, self.extra)
        self.worker_schedule = WorkerSchedule(self.ops)
        self.per_step_schedule = PerStepSchedule(self.ops)
        self.diagnostics = Diagnostics(self.ops)
        self.locality = Locality(self.state, self.nlist)
        self.key = None

    def reset(self) -> None:
        """Zero the state, the container and the diagnostics; empty the neighbour list."""
        s = self.state
        for f in (s.position, s.velocity, s.angular_velocity, s.force, s.torque, s.omega_integral,
                  s.omega_abs_integral, s.wall_shear, s.wall_sheared):
            f.fill(0)
        self.ops.reset()
        self.diagnostics.reset()
        self.nlist.flags.fill(0)
        self.nlist.clear_history()
        self.worker_schedule.reset()


def acquire(n, box, grid, motion, extra_forces=()) -> Engine:
    """A free pooled engine of this structure, reset, or a new one (always new for a motion
    object given by the caller: its kernels are compiled for that object). Engines are keyed on
    the extra force terms' functions and parameter names as well (their kernels are compiled
    with them); a reused engine takes the terms' parameter values."""
    extra_forces = tuple(extra_forces)
    key = (n, tuple(box), tuple(sorted(grid.items())), type(motion) if motion is not None else None,
           tuple((f.name,) + f.structure for f in extra_forces))
    free = _pool.get(key)
    if free and motion is None:
        engine = free.pop()
        engine.reset()
        for f in extra_forces:
            engine.extra.set(f.name, **f.params)
    else:
        engine = Engine(n, box, grid, motion, extra_forces)
    engine.key = key
    return engine


def release(engine: Engine) -> None:
    """Return a closed Simulation's engine to the pool (one with a caller's motion is dropped);
    the oldest free engine beyond POOL_SIZE frees its fields."""
    if engine.key is None or engine.key[3] is not None:
        return
    _pool.setdefault(engine.key, []).append(engine)
    free = [(k, e) for k, lst in _pool.items() for e in lst]
    if len(free) > POOL_SIZE:  # forget the oldest free engine
        k, e = free[0]
        _pool[k].remove(e)
        e.state.destroy()
        e.nlist.destroy()
