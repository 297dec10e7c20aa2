"""Simulation: the public face of the engine (a closed, vertically shaken box of spheres).

One velocity-Verlet step (LAMMPS ``fix nve/sphere`` with ``gran/hooke/history`` and six
``wall/gran`` walls) is the sequence of :mod:`~taichigran.engine.step`; ``step(n)`` ends with
the final half kick, so between calls the state holds full-step velocities; the fused half kicks
are still two separate additions, so any split of n steps into calls gives bitwise the same
trajectory. Two schedules run the step, with the same arithmetic in the same order, whatever the
number of workers, and identical results:

* on the CPU, :mod:`~taichigran.engine.cpu_schedule`: one kernel launch for all n steps, on
  ``workers`` threads;
* on a GPU (and on the CPU while ``force_hooks`` are set), :mod:`~taichigran.engine.per_step_schedule`:
  two kernel launches per step.

The preparation (insert, settle, start shaking) is :mod:`~taichigran.engine.protocol`; the
fields and kernels live in a pooled :class:`~taichigran.engine.pool.Engine`. The rows of the
fields are kept in spatial order (:mod:`~taichigran.engine.ordering`); everything the user reads
or writes through this class (``get_state``, ``set_state``, checkpoints, the error messages) is
in particle id order.

User code enters the step in four ways:

* ``extra_forces=``: :class:`~taichigran.engine.extra_forces.ExtraForce` terms, per-particle
  ``@ti.func`` forces and torques compiled into both schedules (the fast path: a term costs its
  arithmetic); their parameters change live with :meth:`Simulation.set_force_parameters`;
* ``force_hooks`` (the slow path, for code that needs a whole kernel): callables ``hook(sim)``
  (typically launching a Taichi kernel on ``sim.state``, whose row k holds particle
  ``sim.particle_ids[k]``) run after every force evaluation (each step, and the setup
  evaluation at the start of a run), before the next kick; while any is set the CPU runs the
  per-step schedule (two launches per step, plus the hooks'). Both ways exist because they
  reach different code: an ``ExtraForce`` is a function of one particle's own state, compiled
  into the step (no launch, no Python); a hook is Python between the force evaluation and the
  kick, free to launch its own kernels over all particles, for a force one particle's state
  does not determine (one that needs a sum over the bed, a field another code fills), at the
  cost of the per-step schedule. This is the one place that says so;
* ``motion=``: the container motion, a :class:`~taichigran.engine.container.ContainerMotion`
  (default: the one of cfg.shaking, :mod:`~taichigran.engine.motions`);
* ``gravity=``: a :class:`~taichigran.engine.gravity.GravitySchedule` (default: cfg.gravity's).
"""

import os
import time
import warnings

import numpy as np
import taichi as ti

from ..config import Config
from ..errors import InputError, SimulationError, first_line
from ..model import insertion, stability
from ..model.sizing import cell_grid, check_cell_grid, check_list_slots, list_capacity
from ..model.shaking import KIND_KEYS
from ..model.spheres import sphere_mass
from . import checkpoint, neighbors, pool, protocol
from .container import ContainerMotion
from .contacts import ContactLaw
from .extra_forces import ExtraForce
from .cpu_schedule import MAX_WORKERS, PARTICLES_PER_WORKER
from .forces import ForceParameters
from .gravity import ConstantGravity, FunctionGravity, GravitySchedule, PiecewiseGravity, load_function, schedule_points
from .motions import BUILT_IN, kind_parameters, load_motion
from .ordering import ParticleOrder, ReorderPolicy, engine_order
from .runtime import NO_ENGINE_BACKENDS, init_taichi
from .worker_count import WorkerCount


#: the most steps of one kernel launch (the schedules take the step count as an int32)
MAX_LAUNCH_STEPS = 2**31 - 1


class Simulation:
    """A closed, vertically shaken box of spheres.

    cfg: the resolved :class:`~taichigran.config.Config`; motion: a
    :class:`~taichigran.engine.container.ContainerMotion` (default: the motion of cfg.shaking,
    its ``kind``); gravity: a :class:`~taichigran.engine.gravity.GravitySchedule` (default: the
    schedule of cfg.gravity); extra_forces: :class:`~taichigran.engine.extra_forces.ExtraForce`
    terms compiled into the step; radii: (N,) [m] in particle id order, the spheres' radii when
    they are not the config's draw (a checkpoint's after spheres were added, removed or an
    intruder put in: the neighbour grid and partner slots are sized for them; the same radii in
    another order change nothing). Raises InputError when run.dt is unstable, the motion or the
    gravity schedule cannot be loaded, or naming the term whose function does not compile. The
    particle sizes are drawn here
    (seeded by run.seed); positions come from :meth:`insert_particles` or :meth:`set_state`.

    Attributes: ``cfg``; ``n`` particles; ``dt`` [s]; ``box`` (3,) [m]; ``lid_height`` [m] (the
    insertion height until shaking starts, then box.size[2]); ``state`` (the
    :class:`~taichigran.engine.state.ParticleState` fields, for force hooks, in the engine's row
    order: see ``particle_ids``); ``nlist`` (the
    :class:`~taichigran.engine.neighbors.NeighborList`, read-only use); ``motion``; ``gravity``;
    ``force_hooks`` (the slow path); ``extra_force_names``; ``workers`` (the most CPU threads of
    the one-launch schedule, 0: per-step kernels; may be changed between steps);
    ``worker_count`` (a :class:`~taichigran.engine.worker_count.WorkerCount`: how many of them
    each launch gets, fewer while other processes want the cores; its ``changes`` and ``log``
    say when and why); ``active_workers`` (those of the latest launch); ``step_count``,
    ``shaking_steps`` (steps since creation, on
    the shaking clock); ``shaking`` (the clock runs); ``device`` (the Taichi settings);
    ``reordering`` (True: keep the rows in spatial order, :mod:`~taichigran.engine.ordering`,
    when ``reorder_policy`` applies; False: leave them in the order they are, e.g. as a state
    was set, for comparison); ``reorder_policy`` (an :class:`~taichigran.engine.ordering.ReorderPolicy`);
    ``rng`` (the numpy generator seeded by run.seed: the sizes, then the insertion; its state is
    part of a checkpoint).
    """

    def __init__(self, cfg: Config, motion: ContainerMotion | None = None, gravity: GravitySchedule | None = None,
                 extra_forces=(), radii=None):
        if motion is not None and not isinstance(motion, ContainerMotion):
            raise InputError(f"motion must be a ContainerMotion, got {type(motion).__name__}")
        if gravity is not None and not isinstance(gravity, GravitySchedule):
            raise InputError(f"gravity must be a GravitySchedule, got {type(gravity).__name__}")
        extra_forces = tuple(extra_forces)
        for f in extra_forces:
            if not isinstance(f, ExtraForce):
                raise InputError(f"extra_forces must be ExtraForce terms, got {type(f).__name__}")
        names = [f.name for f in extra_forces]
        if len(set(names)) != len(names):
            raise InputError(f"extra force names must be unique, got {', '.join(names)}")
        self.cfg = cfg
        self.n = cfg.particles.count
        self.dt = cfg.run.dt
        self.rng = np.random.default_rng(cfg.run.seed)  # the sizes, then the insertion
        radii = self._radii(cfg, insertion.draw_radii(cfg, self.rng), radii)
        masses = sphere_mass(radii, cfg.particles.density)
        stability.check_time_step(cfg, m_min=float(masses.min()))
        self.device = init_taichi(cfg.run.arch, cfg.run.threads)
        if self.device["backend"] in NO_ENGINE_BACKENDS:
            backend = self.device["backend"]
            if self.device["reused"]:
                raise InputError(f"Taichi was initialized earlier in this process on its {backend} backend, which "
                                 f"cannot compile the engine's f64 arithmetic; create the Simulation first, or "
                                 f"initialize Taichi on cpu or cuda")
            raise InputError(f"run.arch = {cfg.run.arch!r} gave Taichi's {backend} backend, which cannot compile the "
                             f"engine's f64 arithmetic; use cpu or cuda")
        self.workers = 0
        self.worker_count = WorkerCount()
        self.active_workers = 0
        if self.device["backend"] in ("x64", "arm64"):
            # spinning workers need a core each: never more than the cores this process may use
            cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
            threads = min(ti.lang.impl.current_cfg().cpu_max_num_threads, cores or 1)
            self.workers = max(1, min(threads, MAX_WORKERS, self.n // PARTICLES_PER_WORKER))

        self.box = np.asarray(cfg.box.size, dtype=np.float64)
        self.lid_height = insertion.insertion_height(cfg, radii)
        r_min, r_max = float(radii.min()), float(radii.max())
        skin = cfg.skin
        cutoff = 2 * r_max + skin
        if motion is None:
            motion = self._configured_motion(cfg)
        gravity = gravity if gravity is not None else self._configured_gravity(cfg)
        if isinstance(motion, pool.BuiltIn):
            axis, peak = motion.cls.axis, cfg.shaking.law().peak_offset()
        else:
            axis, peak = motion.axis, motion.peak_offset()
        # the grid reaches past the walls the container moves; its fields must be indexable
        lo, hi, dims = cell_grid(self.box, self.lid_height, axis, peak, cutoff)
        check_cell_grid(dims, cutoff, peak, cfg.box.size)
        capacity = list_capacity(r_min, r_max, skin)
        check_list_slots(self.n, capacity)
        grid = dict(lo=lo, hi=hi, cutoff=cutoff, skin=skin, capacity=capacity,
                    primary=neighbors.primary_slots(self.n, capacity))
        self._engine = pool.acquire(self.n, tuple(self.box), grid, motion, gravity, extra_forces)
        e = self._engine
        if extra_forces and not getattr(e, "checked", False):
            try:
                e.extra.check(e.state)
            except InputError:
                self._engine = None  # its kernels would not compile: not pooled
                raise
            e.checked = True
        self.state, self.nlist, self.motion, self.gravity = e.state, e.nlist, e.motion, e.gravity
        self._ops = e.ops
        if not isinstance(motion, pool.BuiltIn):
            self.motion.set(cfg.shaking.amplitude, cfg.shaking.frequency, cfg.shaking.phase)
        self._check_gravity()
        self.state.radius.from_numpy(radii)
        self.state.mass.from_numpy(masses)
        self.state.orientation.from_numpy(np.tile([1.0, 0.0, 0.0, 0.0], (self.n, 1)))
        self._set_parameters()
        self._ops.dt[None] = self.dt
        self._ops.lid_height[None] = self.lid_height
        self._ops.shaking[None] = 0

        self.step_count = 0
        self.shaking_steps = 0
        self.shaking = False
        self.force_hooks: list = []
        self.reordering = True
        self.reorder_policy = ReorderPolicy()
        self._order = ParticleOrder(self.n)
        self._forces_valid = False  # False: the next step starts with a setup force evaluation

    @staticmethod
    def _radii(cfg: Config, drawn: np.ndarray, given) -> np.ndarray:
        """The radii [m] (N,) the fields start with and the grid is sized for: ``drawn`` (the
        config's), unless ``given`` holds other values than the draw (not merely another order)."""
        if given is None:
            return drawn
        given = np.asarray(given, dtype=np.float64)
        if given.shape != (cfg.particles.count,):
            raise InputError(f"radii must have shape ({cfg.particles.count},) (particles.count), got {given.shape}")
        if not np.all(np.isfinite(given)) or np.any(given <= 0):
            raise InputError("radii must be positive and finite")
        return drawn if np.array_equal(np.sort(given), np.sort(drawn)) else given

    # ------------------------------------------------------------------ motion and gravity
    @staticmethod
    def _configured_motion(cfg: Config):
        """The motion of cfg.shaking: a pooled built-in kind, or the user's class (loaded here)."""
        s = cfg.shaking
        if s.is_user_class:
            return load_motion(s, cfg.base_dir)
        return pool.BuiltIn(BUILT_IN[s.kind], kind_parameters(s))

    @staticmethod
    def _configured_gravity(cfg: Config):
        """The gravity schedule of cfg.gravity, as a pooled built-in."""
        g = cfg.gravity
        if g.schedule == "piecewise":
            times, values = schedule_points(g)
            linear = g.interpolation == "linear"
            return pool.BuiltIn(PiecewiseGravity, dict(times=times, values=values, linear=linear), (len(times), linear))
        if g.schedule == "function":
            fn = load_function(g.function, cfg.base_dir)
            return pool.BuiltIn(FunctionGravity, dict(function=fn), (fn,))
        return pool.BuiltIn(ConstantGravity, dict(g=g.g))

    def _check_gravity(self) -> None:
        """Evaluate g(0) once: a user function that does not compile or returns no finite
        3-vector is an InputError before anything runs."""
        try:
            g0 = self.gravity.value(0.0)
        except InputError:
            raise
        except Exception as exc:  # Taichi's compile errors: one line naming the schedule
            raise InputError(f"gravity schedule {type(self.gravity).__name__}: g(t) does not compile "
                             f"as a @ti.func returning a vec3 ({first_line(exc)})") from None
        if g0.shape != (3,) or not np.all(np.isfinite(g0)):
            raise InputError(f"gravity schedule {type(self.gravity).__name__}: g(0) = {g0} is not a finite 3-vector")

    def set_gravity(self, g: float) -> None:
        """Change a constant gravity live (from the next step on): g [m/s^2], its magnitude along
        -z (9.81 is the paper's; 0 weightless). cfg.gravity.g follows. InputError for a
        piecewise or function schedule (their g(t) is the preset's) and for a g that is not finite."""
        if self.cfg.gravity.schedule != "constant":
            raise InputError(f"set_gravity: the gravity schedule is {self.cfg.gravity.schedule!r}; "
                             "only a constant gravity can be set live")
        self.cfg = self.cfg.replace({"gravity.g": float(g)})  # validates: finite
        self.gravity.set_parameters(g=float(g))

    @property
    def gamma(self) -> float | None:
        """The motion's Gamma (peak acceleration over |g(0)|), None where it defines none."""
        return self.motion.gamma(float(np.linalg.norm(self.gravity.value(0.0))))

    # ------------------------------------------------------------------ parameters
    def _set_parameters(self) -> None:
        pair, wall = self.cfg.contact, self.cfg.wall
        damp = 1.0 if pair.dampflag else 0.0
        self._ops.laws[None] = ForceParameters(
            pair=ContactLaw(kn=pair.kn, kt=pair.kt, gamma_n=pair.gamma_n, gamma_t=pair.gamma_t * damp, xmu=pair.xmu),
            wall=ContactLaw(kn=wall.kn, kt=wall.kt, gamma_n=wall.gamma_n, gamma_t=wall.gamma_t * damp, xmu=wall.xmu),
        )
        self._pair_tangential = pair.xmu > 0
        self._wall_tangential = wall.xmu > 0

    def set_shaking(self, amplitude=None, frequency=None, phase=None, **parameters) -> None:
        """Change the container motion live: amplitude [m], frequency [Hz], phase [rad], or another
        parameter of its kind (e.g. amplitude2, tap_period; :data:`taichigran.model.shaking.KIND_KEYS`);
        InputError for one the motion does not have. cfg.shaking follows where it holds the key (a
        user class: amplitude, frequency, phase and the keys of its ``[shaking]`` table)."""
        given = dict(amplitude=amplitude, frequency=frequency, phase=phase, **parameters)
        values = {k: float(v) for k, v in given.items() if v is not None}
        own = self.motion.parameters()
        unknown = [k for k in values if k not in own]
        if unknown:
            raise InputError(f"set_shaking: the motion {type(self.motion).__name__} has no parameter {unknown[0]!r} "
                             f"(its parameters: {', '.join(own)})")
        s = self.cfg.shaking
        in_config = ("amplitude", "frequency", "phase") if s.is_user_class else KIND_KEYS[s.kind]
        own_keys = tuple(s.parameters) if s.is_user_class else ()
        self.cfg = self.cfg.replace({f"shaking.{k}": v for k, v in values.items() if k in in_config + own_keys})
        self.motion.set_parameters(**values)

    def set_force_parameters(self, name: str, **values) -> None:
        """Change parameters of the extra force term ``name`` live (from the next step on), e.g.
        ``sim.set_force_parameters("drag", gamma=2e-3)``; a term of the config's ``[hooks]``
        (named ``hooks.NAME``) has its cfg.hooks params follow."""
        self._engine.extra.set(name, **values)
        hook = name.split(".", 1)[1] if name.startswith("hooks.") else None
        if hook in self.cfg.hooks:
            self.cfg = self.cfg.replace({f"{name}.params.{k}": v for k, v in values.items()})

    def force_parameters(self, name: str) -> dict:
        """The current parameters of the extra force term ``name``."""
        return self._engine.extra.get(name)

    @property
    def extra_force_names(self) -> list:
        """The names of the extra force terms compiled into the step."""
        return self._engine.extra.names

    def set_friction(self, xmu=None, wall_xmu=None) -> None:
        """Change the Coulomb coefficients live (pair, wall); re-checks the time step."""
        over = {}
        if xmu is not None:
            over["contact.xmu"] = xmu
        if wall_xmu is not None:
            over["wall.xmu"] = wall_xmu
        cfg = self.cfg.replace(over)
        stability.check_time_step(cfg, m_min=float(self.state.mass.to_numpy().min()))
        self.cfg = cfg
        self._set_parameters()

    def stability_limit(self) -> float:
        """Largest stable time step [s] for the current parameters and particles."""
        return stability.stability_limit(self.cfg, m_min=float(self.state.mass.to_numpy().min()))[0]

    # ------------------------------------------------------------------ protocol
    def insert_particles(self) -> None:
        """Protocol step 1 (:func:`taichigran.engine.protocol.insert_particles`)."""
        protocol.insert_particles(self)

    def settle(self, progress=None) -> float:
        """Protocol step 2 (:func:`taichigran.engine.protocol.settle`): the settling time [s]."""
        return protocol.settle(self, progress)

    def start_shaking(self) -> None:
        """Protocol step 3 (:func:`taichigran.engine.protocol.start_shaking`)."""
        protocol.start_shaking(self)

    def start_shaking_clock(self, lid_height: float) -> None:
        """The clock part of protocol step 3 (:meth:`start_shaking` checks the bed first): put the
        lid at lid_height [m] and start the shaking clock at t = 0; the next step
        begins with a setup force evaluation (as LAMMPS: forces at t = 0, histories not advanced)."""
        self.lid_height = lid_height
        self._ops.lid_height[None] = lid_height
        self._ops.shaking[None] = 1
        self.shaking = True
        self.shaking_steps = 0
        self._ops.shaking_steps[None] = 0
        self._forces_valid = False

    # ------------------------------------------------------------------ stepping
    def step(self, n: int = 1) -> None:
        """Advance n velocity-Verlet steps (split at the step counts where the order is checked,
        and into launches of at most MAX_LAUNCH_STEPS)."""
        n = int(n)
        every = self.reorder_policy.check_steps
        while n > 0:
            k = min(n, every - self.step_count % every) if self._keeps_order() else n
            k = min(k, MAX_LAUNCH_STEPS)
            self._advance(k)
            n -= k
            if self._keeps_order() and self.step_count % every == 0:
                self._check_order()

    def _advance(self, n: int) -> None:
        e = self._engine
        self._ops.shaking_steps[None] = self.shaking_steps
        tangential = dict(pair_tangential=self._pair_tangential, wall_tangential=self._wall_tangential)
        if not self._forces_valid:  # the setup evaluation: as LAMMPS' setup, the histories not advanced
            e.per_step_schedule.forces(update_history=0, advance=0, **tangential)
            for hook in self.force_hooks:
                hook(self)
            self._forces_valid = True
        if self.workers and not self.force_hooks:
            self.workers = min(int(self.workers), MAX_WORKERS)
            pt, wt = tangential.values()
            done = 0
            while done < n:  # launches of the worker_count's size and count: any split gives the same bits
                workers = self.worker_count.workers(self.workers)
                k = self.worker_count.launch_steps(n - done, workers)
                compiled = e.worker_schedule.compiled(pt, wt)
                t0 = time.perf_counter()
                if not e.worker_schedule.run(k, workers, pt, wt):
                    warnings.warn(f"taichigran: {workers} CPU workers could not run at once; "
                                  "continuing with one", RuntimeWarning, stacklevel=2)
                    self.workers = workers = 1
                    e.worker_schedule.run(k, 1, pt, wt)
                    compiled = False
                self.active_workers = workers
                done += k
                self.worker_count.launched(workers, k, time.perf_counter() - t0, self.step_count + done,
                                           measured=compiled)
        else:
            e.per_step_schedule.run(n, hooks=self.force_hooks, sim=self, **tangential)
        self.step_count += n
        if self.shaking:
            self.shaking_steps += n
        self._check()

    def _keeps_order(self) -> bool:
        return self.reordering and self.reorder_policy.applies(self.n)

    def _check_order(self) -> None:
        """Reorder when the touching pairs' index spread grew by reorder_policy.decay since the
        first check after the last reorder (:mod:`~taichigran.engine.ordering`)."""
        spread = self._engine.locality.touching_spread()
        if self._order.reference_spread <= 0:
            self._order.reference_spread = spread
        elif spread > self.reorder_policy.decay * self._order.reference_spread:
            self.reorder()

    def reorder(self) -> None:
        """Put the rows in the engine's spatial order now, moving every per-particle field and
        contact history (the engine does this by itself, :class:`~taichigran.engine.ordering.ReorderPolicy`);
        the particles' ids and the physics do not change."""
        order = engine_order(self.state.position.to_numpy(), self.state.radius.to_numpy())
        self._engine.permutation.apply(order)
        self._order.moved(order)

    @property
    def reorders(self) -> int:
        """Reorders of the rows with their contact histories so far (while stepping, or loading a
        checkpoint written before the order existed; those of set_state not counted)."""
        return self._order.reorders

    @property
    def particle_ids(self) -> np.ndarray:
        """(N,) int64: the id of the particle in each row of ``state`` (a copy)."""
        return self._order.ids.copy()

    def _check(self) -> None:
        if self.nlist.overflowed:
            raise SimulationError(
                f"neighbour list overflow at step {self.step_count} (more than {self.nlist.capacity} "
                "partners within the cutoff): particles overlap far too much; reduce run.dt"
            )
        i = self._engine.diagnostics.first_particle_outside()
        if i >= 0:
            x = self.state.position[i]
            raise SimulationError(
                f"particle {int(self._order.ids[i])} left the container or became NaN at step {self.step_count} "
                f"(position {x[0]:.4g}, {x[1]:.4g}, {x[2]:.4g} m): the time step is too large or the input is unphysical"
            )

    # ------------------------------------------------------------------ state
    def set_state(self, position=None, velocity=None, angular_velocity=None, radius=None,
                  orientation=None, mass=None) -> None:
        """Replace any of the per-particle arrays (numpy, (N,3) / (N,) / (N,4), SI units).

        Rows are particle ids. Contact histories are cleared and the forces are recomputed
        (without advancing the history, as LAMMPS' setup does) before the next step. Changing
        the radius keeps the density (mass = rho 4/3 pi r^3) unless mass is given. The engine
        then puts its rows in spatial order (unless ``reordering`` is off).
        """
        given = {}
        for name, arr, shape in (("position", position, (self.n, 3)), ("velocity", velocity, (self.n, 3)),
                                 ("angular_velocity", angular_velocity, (self.n, 3)),
                                 ("radius", radius, (self.n,)), ("orientation", orientation, (self.n, 4)),
                                 ("mass", mass, (self.n,))):
            if arr is not None:
                arr = np.asarray(arr, dtype=np.float64)
                if arr.shape != shape:
                    raise InputError(f"set_state: {name} must have shape {shape}, got {arr.shape}")
                if not np.all(np.isfinite(arr)):
                    raise InputError(f"set_state: {name} contains NaN or inf")
                given[name] = arr
        if "radius" in given:
            if np.any(given["radius"] <= 0):
                raise InputError("set_state: radii must be positive")
            if "mass" not in given:
                given["mass"] = sphere_mass(given["radius"], self.cfg.particles.density)
        if "mass" in given:
            if np.any(given["mass"] <= 0):
                raise InputError("set_state: masses must be positive")
            stability.check_time_step(self.cfg, m_min=float(given["mass"].min()))
        if "orientation" in given:
            q = given["orientation"]
            given["orientation"] = q / np.linalg.norm(q, axis=1, keepdims=True)
        arrays = {k: self._order.to_ids(v) for k, v in self.state.to_numpy().items()}
        arrays.update(given)
        if self._keeps_order():
            self._order.set_ids(engine_order(arrays["position"], arrays["radius"]))
        self.state.load({k: self._order.to_rows(v) for k, v in arrays.items()})
        self.state.wall_shear.fill(0.0)
        self.state.wall_sheared.fill(0)
        self.nlist.clear_history()
        self._forces_valid = False

    @property
    def time(self) -> float:
        """Simulated time [s] since the simulation was created."""
        return self.step_count * self.dt

    @property
    def shaking_time(self) -> float:
        """Time [s] on the shaking clock (0 before :meth:`start_shaking`)."""
        return self.shaking_steps * self.dt

    def container_offset_vector(self) -> np.ndarray:
        """The container's displacement w(t) e_axis [m] (3,) at the current shaking time (0 before shaking)."""
        u = np.zeros(3)
        if self.shaking:
            u[self.motion.axis] = self.motion.offset_py(self.shaking_time)
        return u

    def container_velocity_vector(self) -> np.ndarray:
        """The container's velocity w'(t) e_axis [m/s] (3,) at the current shaking time (0 before shaking)."""
        v = np.zeros(3)
        if self.shaking:
            v[self.motion.axis] = self.motion.velocity_py(self.shaking_time)
        return v

    def container_offset(self) -> float:
        """The z component of :meth:`container_offset_vector` [m] (w(t) of a vertical motion)."""
        return float(self.container_offset_vector()[2])

    def container_velocity(self) -> float:
        """The z component of :meth:`container_velocity_vector` [m/s] (w'(t) of a vertical motion)."""
        return float(self.container_velocity_vector()[2])

    def container_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corners [m] of the container now."""
        u = self.container_offset_vector()
        return u, np.array([self.box[0], self.box[1], self.lid_height]) + u

    def gravity_now(self) -> np.ndarray:
        """g [m/s^2] (3,) at the current shaking time (g(0) before shaking)."""
        return self.gravity.value(self.shaking_time)

    def get_state(self) -> dict:
        """Numpy copies of the state in id order (see :mod:`taichigran.engine.state`), plus
        time, shaking_time [s], step, the container's displacement and velocity
        container_offset_vector (3,) [m], container_velocity_vector (3,) [m/s] and their z
        components container_offset [m], container_velocity [m/s]."""
        s = {k: self._order.to_ids(v) for k, v in self.state.to_numpy().items()}
        u, v = self.container_offset_vector(), self.container_velocity_vector()
        s.update(
            time=self.time, shaking_time=self.shaking_time, step=self.step_count,
            container_offset=float(u[2]), container_velocity=float(v[2]),
            container_offset_vector=u, container_velocity_vector=v,
        )
        return s

    # ------------------------------------------------------------------ observables
    def kinetic_energy(self) -> tuple[float, float]:
        """(translational, rotational) kinetic energy [J]."""
        return self._engine.diagnostics.kinetic_energy()

    def coordination_number(self) -> float:
        """Mean number of touching partners per particle (pair contacts, walls excluded)."""
        return self._engine.diagnostics.touching_partners() / self.n

    def wall_forces(self) -> np.ndarray:
        """(6,3) forces [N] exerted by the particles on the walls x-lo, x-hi, y-lo, y-hi, z-lo,
        z-hi, from the current positions, velocities and histories."""
        return self._engine.diagnostics.wall_forces()

    # ------------------------------------------------------------------ checkpoints
    def get_checkpoint(self) -> dict:
        """Everything a bitwise-identical continuation needs (:mod:`taichigran.engine.checkpoint`)."""
        return checkpoint.get_checkpoint(self)

    def set_checkpoint(self, ck: dict) -> None:
        """Restore a :meth:`get_checkpoint` dict (same particle count)."""
        checkpoint.set_checkpoint(self, ck)

    def _restore_clocks(self, step_count: int, shaking_steps: int, shaking: bool, lid_height: float,
                        forces_valid: bool) -> None:
        """The clocks and the lid of a checkpoint (see :func:`taichigran.engine.checkpoint.set_checkpoint`)."""
        self.step_count = step_count
        self.shaking_steps = shaking_steps
        self.shaking = shaking
        self.lid_height = lid_height
        self._ops.lid_height[None] = lid_height
        self._ops.shaking[None] = 1 if shaking else 0
        self._forces_valid = forces_valid

    def close(self) -> None:
        """Release the Taichi fields of this simulation (a later Simulation of the same shape
        reuses them and their compiled kernels)."""
        if getattr(self, "_engine", None) is not None:
            pool.release(self._engine)
            self._engine = None

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass
