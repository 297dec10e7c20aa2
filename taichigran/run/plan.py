"""A run's schedule in integer time steps, and what it will cost (numpy only, no Taichi).

Every interval of the config is converted to a whole number of steps once, here:
``frame_every``, ``observable_every``, the shaking length ``shake_steps``, the (r)MSD waiting
times and per-particle lags; every other time the run counts in steps (settling, the hooks'
``every`` and ``at``) is checked here to be countable (:data:`MAX_STEPS`). The sizes of the
engine's fields are checked against their int32 indices (:mod:`taichigran.model.sizing`), and
:meth:`Plan.check_memory` the whole run against this machine's memory, all before any Taichi
field is made. :class:`Plan` also estimates settling time, memory, disk and wall time for
``taichigran presets`` and ``taichigran info``.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from ..config import Config
from ..errors import InputError
from ..io.cache import cache_dir
from ..model.insertion import region_height
from ..model.sizing import bytes_per_particle, cell_grid, check_cell_grid, check_list_slots, config_capacity
from ..model.stability import diameter_range
from .msd import lag_steps_of_run
from .triggers import At, Never, Periodic, steps_of

#: particle-steps per run-loop chunk: the loop returns to Python (progress, signals, wall-clock
#: checkpoints) at least every CHUNK_PARTICLE_STEPS / N steps, on a fixed grid of steps
CHUNK_PARTICLE_STEPS = 2_000_000

#: fallback cost model of one time step, t = STEP_OVERHEAD_S + N / PARTICLE_STEPS_PER_S, used by
#: the estimates until a run on this machine has recorded its own throughput (see
#: :func:`record_throughput`): about 1e7 particle-steps/s, measured on the 2-core development
#: machine (Taichi 1.7.4, CPU) with presets/quick.toml (1,500 spheres, 7,000 steps/s) and
#: 20,000 inserted spheres (2.7 ms per step).
STEP_OVERHEAD_S = 5.0e-6
PARTICLE_STEPS_PER_S = 1.0e7
#: measurements of systems more than this factor smaller or larger than N are not used
MEASURED_N_FACTOR = 3.0

#: The most time steps a time of the config may span: steps are counted in int64 and step k is
#: at k dt in f64, exact for whole numbers up to 2^53 (a run that long, at a microsecond a step,
#: would take 285 years).
MAX_STEPS = 2**53
#: lag grids up to this many lags are built to count them (:attr:`Plan.n_lags`); beyond, the count
#: is the grid's upper bound (memory and disk estimates of runs that are refused or never end)
EXACT_LAG_COUNT = 10**6


def steps_of_time(where: str, seconds: float, dt: float) -> int:
    """``seconds`` [s] as a whole number of steps of ``dt``; InputError naming ``where``, the value and
    :data:`MAX_STEPS` when it spans more."""
    steps = seconds / dt
    if not steps <= MAX_STEPS:
        raise InputError(f"{where} = {seconds:g} s is {steps:.3g} steps of run.dt = {dt:g} s, beyond the "
                         f"{MAX_STEPS:.3g} (2^53) steps a run can count")
    return int(round(steps))


def check_counts(cfg: Config) -> None:
    """Every time of the config that the run counts in steps, countable (:func:`steps_of_time`)."""
    dt = cfg.run.dt
    times = [("shaking.duration", cfg.shaking.duration), ("settle.max_time", cfg.settle.max_time),
             ("settle.check_interval", cfg.settle.check_interval), ("settle.time", cfg.settle.time),
             ("output.frame_interval", cfg.output.frame_interval),
             ("output.observable_interval", cfg.output.observable_interval)]
    times += [("output.msd_per_particle_lags", lag) for lag in cfg.output.msd_per_particle_lags]
    for name, hook in cfg.hooks.items():
        times += [(f"hooks.{name}.every", hook.every)] + [(f"hooks.{name}.at", t) for t in hook.at]
    for where, seconds in times:
        steps_of_time(where, seconds, dt)


def check_field_sizes(cfg: Config) -> None:
    """The engine's fields indexable by int32 (:mod:`taichigran.model.sizing`): the neighbour list's
    N x capacity slots, and the cell grid over the box and the container's reach. The grid is
    counted with the largest spheres of the distribution (the engine counts it again with the
    drawn ones, and with a user motion's own reach)."""
    check_list_slots(cfg.particles.count, config_capacity(cfg))
    check_cell_grid(*_grid(cfg), cfg.box.size)


def _grid(cfg: Config) -> tuple[tuple, float, float]:
    """(cells per axis, cutoff [m], the container's reach [m]) of the neighbour grid for the
    largest spheres of the distribution (a user motion's reach taken as its amplitude)."""
    cutoff = diameter_range(cfg)[1] + cfg.skin
    law = cfg.shaking.law()
    axis, peak = (law.axis, law.peak_offset()) if law is not None else (2, abs(cfg.shaking.amplitude))
    return cell_grid(cfg.box.size, insertion_height_estimate(cfg), axis, peak, cutoff)[2], cutoff, peak


def physical_memory() -> int | None:
    """This machine's physical memory [bytes], None where the system does not say."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, OSError, ValueError):
        return None


@dataclass
class Plan:
    """The integer schedule of a preset-driven run.

    Attributes: dt [s]; shake_steps (steps of shaking); frame_every, observable_every (steps,
    0 = disabled); waiting_steps (W,) and per_particle_lag_steps (P,) of the (r)MSD;
    chunk_steps (the loop's grid); settle_estimate [s] (a guess: the free fall of the insertion
    region plus relaxation, capped by settle.max_time; 0 for ``initial.from``).
    """

    cfg: Config
    dt: float
    shake_steps: int
    frame_every: int
    observable_every: int
    waiting_steps: list
    per_particle_lag_steps: list
    chunk_steps: int
    settle_estimate: float
    notes: list = field(default_factory=list)

    @classmethod
    def from_config(cls, cfg: Config) -> "Plan":
        """Build and check the schedule; InputError names a nonsensical combination."""
        dt = cfg.run.dt
        o = cfg.output
        check_counts(cfg)
        check_field_sizes(cfg)
        shake_steps = int(round(cfg.shaking.duration / dt))
        notes = []
        if cfg.shaking.duration > 0 and shake_steps == 0:
            raise InputError(f"shaking.duration = {cfg.shaking.duration:g} s is shorter than one time step ({dt:g} s)")
        for name in ("frame_interval", "observable_interval"):
            v = getattr(o, name)
            if v > 0 and v < 0.5 * dt:
                raise InputError(f"output.{name} = {v:g} s is shorter than one time step ({dt:g} s)")
        frame_every = steps_of(o.frame_interval, dt)
        observable_every = steps_of(o.observable_interval, dt)
        waiting = []
        for tw in o.msd_waiting_times:
            if tw > cfg.shaking.duration * (1 + 1e-12):
                raise InputError(
                    f"output.msd_waiting_times has {tw:g} s, beyond shaking.duration = {cfg.shaking.duration:g} s"
                )
            waiting.append(min(shake_steps, int(round(tw / dt))))
        pp = []
        for lag in o.msd_per_particle_lags:
            s = int(round(lag / dt))
            if s < 1:
                raise InputError(f"output.msd_per_particle_lags has {lag:g} s, shorter than one time step ({dt:g} s)")
            if s > shake_steps:
                notes.append(f"per-particle msd lag {lag:g} s exceeds the run ({cfg.shaking.duration:g} s): stays NaN")
            pp.append(s)
        n = cfg.particles.count
        chunk = int(min(100_000, max(100, round(CHUNK_PARTICLE_STEPS / n))))
        return cls(
            cfg=cfg, dt=dt, shake_steps=shake_steps, frame_every=frame_every, observable_every=observable_every,
            waiting_steps=sorted(set(waiting)), per_particle_lag_steps=pp, chunk_steps=chunk,
            settle_estimate=0.0 if cfg.initial.source else settle_estimate(cfg), notes=notes,
        )

    # ---- triggers -----------------------------------------------------------------------------------
    def frame_trigger(self):
        """Frames every ``frame_every`` steps and at the end of the run (never if disabled)."""
        if not self.frame_every:
            return Never()
        return Periodic(self.frame_every) | At([self.shake_steps])

    def observable_trigger(self):
        """Observables on their own cadence, at every frame step and at the end."""
        t = self.frame_trigger() | At([0, self.shake_steps])
        return Periodic(self.observable_every) | t if self.observable_every else t

    def chunk_trigger(self):
        return Periodic(self.chunk_steps)

    # ---- sizes and costs ------------------------------------------------------------------------------
    @property
    def n_frames(self) -> int:
        if not self.frame_every:
            return 0
        return self.shake_steps // self.frame_every + 1 + (1 if self.shake_steps % self.frame_every else 0)

    @property
    def n_observables(self) -> int:
        """Observable rows: multiples of observable_every and of frame_every, plus 0 and the end."""
        end, a, b = self.shake_steps, self.observable_every, self.frame_every
        count = 1  # step 0
        if a:
            count += end // a
        if b:
            count += end // b
        if a and b:
            count -= end // math.lcm(a, b)
        on_grid = (a and end % a == 0) or (b and end % b == 0)
        return count + (0 if on_grid or end == 0 else 1)

    @property
    def settle_steps_estimate(self) -> int:
        return int(round(self.settle_estimate / self.dt))

    @property
    def n_lags(self) -> int:
        """Lags of the on-the-fly (r)MSD grid; beyond :data:`EXACT_LAG_COUNT`, its upper bound (the
        points of the grid or the steps of the run, whichever is fewer, plus the per-particle lags)."""
        if not self.waiting_steps:
            return 0
        n, per_decade = self.shake_steps, self.cfg.output.msd_lags_per_decade
        points = math.log10(max(n, 1)) * per_decade + 2  # the config's integers are within int64
        bound = int(min(n, points)) + len(self.per_particle_lag_steps)
        if bound > EXACT_LAG_COUNT:
            return bound
        return len(lag_steps_of_run(n, per_decade, self.per_particle_lag_steps))

    def memory_bytes(self) -> dict:
        """Estimated memory [bytes]: engine fields (the cell grid's two int32 per cell included),
        (r)MSD accumulator (its lag tables, and a dict entry of ~100 bytes per lag), one
        checkpoint copy."""
        cfg = self.cfg
        n = cfg.particles.count
        per_particle_engine = bytes_per_particle(config_capacity(cfg))
        engine = n * per_particle_engine + 8 * (math.prod(_grid(cfg)[0]) + 1)
        w, p = len(self.waiting_steps), len(self.per_particle_lag_steps)
        lags = max(self.n_lags, 1)
        msd = n * 8 * (w * 12 + 5 * w * p) + 8 * 5 * w * lags + 100 * lags
        checkpoint = n * (per_particle_engine + 8 * 23)
        return {"engine": engine, "msd": msd, "checkpoint": checkpoint, "total": engine + checkpoint + msd}

    def check_memory(self) -> None:
        """InputError when the run's estimated memory (:meth:`memory_bytes`) exceeds this machine's
        physical memory, naming the keys that set it."""
        total, available = self.memory_bytes()["total"], physical_memory()
        if available is None or total <= available:
            return
        o = self.cfg.output
        raise InputError(
            f"the run would allocate ~{total / 1e9:.3g} GB, more than this machine's {available / 1e9:.3g} GB: "
            f"particles.count = {self.cfg.particles.count}, {len(self.waiting_steps)} output.msd_waiting_times x "
            f"{len(self.per_particle_lag_steps)} output.msd_per_particle_lags per particle, {self.n_lags} lags "
            f"(output.msd_lags_per_decade = {o.msd_lags_per_decade})")

    def disk_bytes(self) -> int:
        """Uncompressed size [bytes] of trajectory.h5 (gzip typically saves 10-30 % on these doubles)."""
        n = self.cfg.particles.count
        frames = self.n_frames * (n * 13 * 8 + 6 * 8 + 16)
        obs = self.n_observables * (8 * 8 + 16)
        msd = 8 * len(self.waiting_steps) * (5 * self.n_lags + 5 * len(self.per_particle_lag_steps) * n)
        return frames + obs + msd + n * 24

    def wall_time_estimate(self) -> dict:
        """Estimated wall time [s] of settling and shaking on this machine, with the cost model's source."""
        step_s, source = seconds_per_step(self.cfg)
        settle = self.settle_steps_estimate * step_s
        shake = self.shake_steps * step_s
        return {"settle": settle, "shake": shake, "total": settle + shake, "seconds_per_step": step_s, "source": source}


def insertion_height_estimate(cfg: Config) -> float:
    """Height [m] of the insertion region, as the engine computes it (for mean-size spheres)."""
    r = 0.5 * cfg.particles.diameter
    return region_height(cfg, cfg.particles.count * 4.0 / 3.0 * math.pi * r * r * r, r)


def settle_estimate(cfg: Config) -> float:
    """A guess of the settling time [s]: 3.5 free-fall times of the insertion height plus
    0.02 s of relaxation, at most settle.max_time."""
    g = cfg.gravity.reference
    if g == 0:
        return cfg.settle.max_time
    t_fall = math.sqrt(2.0 * insertion_height_estimate(cfg) / g)
    return min(cfg.settle.max_time, 3.5 * t_fall + 0.02)


# ---- throughput calibration ---------------------------------------------------------------------------
def _cache_file() -> str:
    return os.path.join(cache_dir(), "throughput.json")


def record_throughput(cfg: Config, n_steps: int, seconds: float) -> None:
    """Remember the measured cost of a run's shaking phase for later estimates (best effort)."""
    if n_steps < 1000 or seconds <= 0:
        return
    path = _cache_file()
    key = f"{cfg.run.arch}/{cfg.run.threads}/{'friction' if cfg.contact.xmu > 0 or cfg.wall.xmu > 0 else 'frictionless'}"
    try:
        data = json.load(open(path)) if os.path.exists(path) else {}
        entries = data.setdefault(key, [])
        entries.append({"n": cfg.particles.count, "seconds_per_step": seconds / n_steps, "when": time.time()})
        data[key] = entries[-20:]
        os.makedirs(os.path.dirname(path), exist_ok=True)
        tmp = path + f".{os.getpid()}.tmp"
        with open(tmp, "w") as fh:
            json.dump(data, fh, indent=1)
        os.replace(tmp, path)
    except (OSError, ValueError):
        pass


def seconds_per_step(cfg: Config) -> tuple[float, str]:
    """(estimated wall seconds per time step, where the estimate comes from).

    The measurements of this machine (``record_throughput``, same arch, threads and friction)
    within a factor MEASURED_N_FACTOR of N are used: those of the nearest recorded N, their
    median (one run's rate is noisy), scaled linearly in N beyond the per-step overhead. Without
    such a measurement (a small test system says nothing about a large one: its step is mostly
    overhead), the built-in cost model."""
    n = cfg.particles.count
    fallback = STEP_OVERHEAD_S + n / PARTICLE_STEPS_PER_S
    path = _cache_file()
    key = f"{cfg.run.arch}/{cfg.run.threads}/{'friction' if cfg.contact.xmu > 0 or cfg.wall.xmu > 0 else 'frictionless'}"
    try:
        entries = json.load(open(path)).get(key, []) if os.path.exists(path) else []
        entries = [e for e in entries if e["n"] > 0 and e["seconds_per_step"] > 0
                   and abs(math.log(e["n"] / n)) <= math.log(MEASURED_N_FACTOR)]
    except (OSError, ValueError, KeyError, TypeError):
        entries = []
    if not entries:
        return fallback, "built-in cost model"
    nearest = min(entries, key=lambda e: abs(math.log(e["n"] / n)))["n"]
    rate = float(np.median([e["seconds_per_step"] for e in entries if e["n"] == nearest]))
    per_particle = max(rate - STEP_OVERHEAD_S, 1e-12) / nearest
    return STEP_OVERHEAD_S + per_particle * n, f"measured on this machine (N = {nearest})"
