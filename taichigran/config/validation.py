"""Validation of a whole :class:`~taichigran.config.document.Config` (:func:`validate`):
physical sanity (positive sizes, a box the particles fit in, finite times), the choices a key
takes, and the scales a run is made of (:func:`_validate_scales`: masses and contact frequencies
within f64, contacts that hold the spheres apart at the speeds of the config, a time step that
resolves the motion and is not below any useful value); each failure is one InputError naming
the key, its value and the limit. The time-step stability check needs the drawn masses and is
the engine's (:func:`taichigran.model.stability.check_time_step`); the step counts, table sizes
and memory of a run are the plan's (:mod:`taichigran.run.plan`)."""

from __future__ import annotations

import math

from ..errors import InputError
from ..model.insertion import region_height
from ..model.shaking import KIND_KEYS
from ..model.stability import ROTATIONAL_FACTOR, diameter_range, impact_overlap
from .sections import ARCHS, COMMON_SHAKING_KEYS, ENGINE_ARCHS, PACKING_DEFINITIONS, Gravity, Shaking

#: The finest useful time step is the shortest contact time over this many steps. Velocity
#: Verlet resolves a contact to a relative error ~ (pi / steps)^2, 1e-9 here, while the presets
#: use 16-180 steps per contact; a finer step only multiplies the cost (and below ~1e-10 of the
#: contact time the position updates v dt vanish in the rounding of the positions).
MAX_STEPS_PER_CONTACT = 1e5
#: The deepest overlap a contact may reach, in radii of the sphere: the linear spring is a model
#: of small overlaps, and a sphere driven to its centre passes through the wall or its partner.
MAX_OVERLAP_RADII = 1.0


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
    non_negative("shaking.duration", s.duration)
    for key in COMMON_SHAKING_KEYS if s.is_user_class else KIND_KEYS[s.kind]:
        value = getattr(s, key)
        if value is None:
            continue
        if key.startswith("phase"):
            if not math.isfinite(value):
                raise InputError(f"shaking.{key} must be finite")
        elif key in ("tap_duration", "tap_period", "ramp_time"):
            positive(f"shaking.{key}", value)
        else:
            non_negative(f"shaking.{key}", value)
    if s.kind == "taps" and s.tap_duration > s.tap_period:
        raise InputError(f"shaking.tap_duration ({s.tap_duration:g} s) must not exceed shaking.tap_period "
                         f"({s.tap_period:g} s)")


def positive(where: str, value: float):
    """InputError naming ``where`` unless ``value`` is positive and finite."""
    if not (value > 0) or not math.isfinite(value):
        raise InputError(f"{where} must be positive and finite, got {value!r}")


def non_negative(where: str, value: float):
    """InputError naming ``where`` unless ``value`` is >= 0 and finite."""
    if not (value >= 0) or not math.isfinite(value):
        raise InputError(f"{where} must be >= 0 and finite, got {value!r}")


def validate(cfg) -> None:
    """Physical sanity: positive sizes, a box the particles fit in, known enums.
    The time-step stability check needs the contact law and lives in the engine
    (:func:`taichigran.model.stability.check_time_step`)."""
    p = cfg.particles
    if p.count < 1:
        raise InputError(f"particles.count must be >= 1, got {p.count}")
    positive("particles.diameter", p.diameter)
    positive("particles.density", p.density)
    non_negative("particles.polydispersity", p.polydispersity)
    if p.distribution not in ("uniform", "gaussian"):
        raise InputError(f"particles.distribution must be 'uniform' or 'gaussian', got {p.distribution!r}")
    if p.distribution == "uniform" and p.polydispersity >= 1:
        raise InputError("particles.polydispersity must be < 1 for a uniform distribution")
    if p.distribution == "gaussian" and p.polydispersity * 2.5 >= 1:
        raise InputError("particles.polydispersity must be < 0.4 for a gaussian distribution")
    if len(cfg.box.size) != 3:
        raise InputError(f"box.size must have 3 lengths, got {cfg.box.size}")
    for v in cfg.box.size:
        positive("box.size", v)
    non_negative("box.insertion_height", cfg.box.insertion_height)
    dmax = p.diameter * (1 + (2.5 if p.distribution == "gaussian" else 1) * p.polydispersity)
    if min(cfg.box.size) <= dmax:
        raise InputError(f"box.size {cfg.box.size} is not larger than the largest particle ({dmax:g} m)")
    for sec in ("contact", "wall"):
        s = getattr(cfg, sec)
        positive(f"{sec}.kn", s.kn)
        non_negative(f"{sec}.kt", s.kt)
        non_negative(f"{sec}.gamma_n", s.gamma_n)
        non_negative(f"{sec}.gamma_t", s.gamma_t)
        non_negative(f"{sec}.xmu", s.xmu)
        if s.xmu > 0 and s.kt <= 0:
            raise InputError(f"{sec}.kt must be positive when {sec}.xmu > 0")
    if cfg.contact.dampflag not in (0, 1):
        raise InputError(f"contact.dampflag must be 0 or 1, got {cfg.contact.dampflag}")
    _validate_gravity(cfg.gravity)
    _validate_shaking(cfg.shaking)
    positive("settle.ke_threshold", cfg.settle.ke_threshold)
    positive("settle.max_time", cfg.settle.max_time)
    positive("settle.check_interval", cfg.settle.check_interval)
    _validate_settle(cfg)
    non_negative("neighbor.skin", cfg.neighbor.skin)
    positive("run.dt", cfg.run.dt)
    if cfg.run.arch in ARCHS and cfg.run.arch not in ENGINE_ARCHS:
        raise InputError(f"run.arch = {cfg.run.arch!r}: the engine computes in f64, which Taichi's {cfg.run.arch} "
                         f"backend does not compile; use cpu or cuda")
    if cfg.run.arch not in ENGINE_ARCHS:
        raise InputError(f"run.arch must be one of {', '.join(ENGINE_ARCHS)}, got {cfg.run.arch!r}")
    if cfg.run.threads < 0:
        raise InputError(f"run.threads must be >= 0, got {cfg.run.threads}")
    if cfg.run.seed < 0:  # numpy's SeedSequence takes non-negative integers
        raise InputError(f"run.seed must be >= 0, got {cfg.run.seed}")
    o = cfg.output
    for key in ("frame_interval", "observable_interval", "checkpoint_every", "body_point_radius"):
        non_negative(f"output.{key}", getattr(o, key))
    for v in o.msd_waiting_times:
        non_negative("output.msd_waiting_times", v)
    for v in o.msd_per_particle_lags:
        positive("output.msd_per_particle_lags", v)
    if o.msd_lags_per_decade < 1:
        raise InputError("output.msd_lags_per_decade must be >= 1")
    non_negative("initial.at_packing_fraction", cfg.initial.at_packing_fraction)
    if cfg.initial.at_packing_fraction >= 0.75:
        raise InputError("initial.at_packing_fraction must be below 0.75")
    non_negative("initial.at_packing_fraction_rise", cfg.initial.at_packing_fraction_rise)
    if cfg.initial.at_packing_fraction > 0 and cfg.initial.at_packing_fraction_rise > 0:
        raise InputError("initial.at_packing_fraction and initial.at_packing_fraction_rise: set one, not both")
    if cfg.initial.packing_definition not in PACKING_DEFINITIONS:
        raise InputError(f"initial.packing_definition must be one of {', '.join(PACKING_DEFINITIONS)}, "
                         f"got {cfg.initial.packing_definition!r}")
    # the particles must fit: the settled bed (random packing, phi ~ 0.6) inside the box
    mean_d3 = p.diameter * p.diameter * p.diameter * (
        1 + 3 * (p.polydispersity**2 if p.distribution == "gaussian" else p.polydispersity**2 / 3))
    solid = p.count * math.pi * mean_d3 / 6
    volume = cfg.box.size[0] * cfg.box.size[1] * cfg.box.size[2]
    if solid > 0.58 * volume:
        raise InputError(
            f"{p.count} particles (solid volume {solid:.3g} m^3) do not fit in box.size {cfg.box.size}: "
            f"a random packing (phi ~ 0.58) of them needs {solid / 0.58:.3g} m^3, the box has {volume:.3g} m^3"
        )
    _validate_scales(cfg, solid)


#: the placements of ``settle.placement``
PLACEMENTS = ("insertion", "overlapping")


def _validate_settle(cfg) -> None:
    """The preparation variants of [settle] (placement, a settling time, other friction)."""
    st = cfg.settle
    non_negative("settle.time", st.time)
    if st.placement not in PLACEMENTS:
        raise InputError(f"settle.placement must be one of {', '.join(PLACEMENTS)}, got {st.placement!r}")
    if st.placement == "overlapping" and cfg.box.insertion_height > 0:
        raise InputError("box.insertion_height is not used with settle.placement = \"overlapping\" (the spheres are "
                         "placed in the whole box, the lid at box.size[2]): leave it 0")
    for key, kt_key in (("xmu", "contact.kt"), ("wall_xmu", "wall.kt")):
        value = getattr(st, key)
        if value is None:
            continue
        non_negative(f"settle.{key}", value)
        kt = cfg.contact.kt if key == "xmu" else cfg.wall.kt
        if value > 0 and kt <= 0:
            raise InputError(f"{kt_key} must be positive when settle.{key} > 0")


def _validate_scales(cfg, solid: float) -> None:
    """The scales of a run (``solid``: the particles' volume [m^3]): sphere masses and contact
    frequencies within the range of f64 numbers; contacts that keep the spheres apart at the
    speeds the config gives them (the container's peak speed, the free fall from the insertion
    height), at most :data:`MAX_OVERLAP_RADII` radii deep (:func:`~taichigran.model.stability.impact_overlap`);
    a time step above the shortest contact time / :data:`MAX_STEPS_PER_CONTACT`; shaking
    periods longer than two steps (the Nyquist limit: a faster motion is aliased, not sampled)."""
    p, dt = cfg.particles, cfg.run.dt
    d_min, d_max = diameter_range(cfg)
    m_min, m_max = (p.density * math.pi * d * d * d / 6.0 for d in (d_min, d_max))
    if not (0 < m_min and m_max < math.inf):
        raise InputError(f"particles.diameter = {p.diameter:g} m with particles.density = {p.density:g} kg/m^3: "
                         f"sphere masses {m_min:g} to {m_max:g} kg, outside the range of f64 numbers")
    c, w = cfg.contact, cfg.wall
    springs = [("contact.kn", c.kn, 0.5), ("wall.kn", w.kn, 1.0)]
    springs += [("contact.kt", ROTATIONAL_FACTOR * c.kt, 0.5)] if c.xmu > 0 else []
    springs += [("wall.kt", ROTATIONAL_FACTOR * w.kt, 1.0)] if w.xmu > 0 else []
    for key, k, reduced in springs:  # omega = sqrt(k / m_eff), m_eff = m / 2 for a pair, m on a wall
        for m in (m_min, m_max):
            omega = math.sqrt(k / (reduced * m))
            if not 0 < omega < math.inf:
                raise InputError(f"{key} = {cfg.get(key):g} N/m on spheres of {m:g} kg: the contact frequency "
                                 f"sqrt(k / m) = {omega:g} 1/s is outside the range of f64 numbers")
    speed, source = _impact_speed(cfg, solid)
    g_max, g_key = _strongest_gravity(cfg)
    lx, ly, _ = cfg.box.size
    layers = max(1.0, solid / (0.58 * lx * ly) / p.diameter)  # the settled bed's height in diameters
    for sec, m_eff in (("contact", m_max / 2.0), ("wall", m_max)):
        c = getattr(cfg, sec)
        where = f"{'another sphere' if sec == 'contact' else 'a wall'} ({sec}.kn = {c.kn:g} N/m"
        depth = impact_overlap(c.kn, c.gamma_n, m_eff, speed)
        if not depth < MAX_OVERLAP_RADII * 0.5 * d_max:
            raise InputError(f"{source.format(speed=f'{speed:.3g} m/s')} drives a sphere of {d_max:g} m {depth:.3g} m "
                             f"deep into {where}, {sec}.gamma_n = {c.gamma_n:g} 1/s), beyond its radius "
                             f"{0.5 * d_max:g} m: the contacts cannot hold the spheres apart")
        load = layers * m_max * g_max  # [N] the weight of the column above a sphere at the floor
        if not load / c.kn < MAX_OVERLAP_RADII * 0.5 * d_max:
            raise InputError(f"the weight of the settled bed ({layers:.3g} layers, {g_key} = {g_max:g} m/s^2) "
                             f"presses a sphere of {d_max:g} m {load / c.kn:.3g} m deep into {where}), beyond its radius "
                             f"{0.5 * d_max:g} m: the contacts cannot carry the bed")
    t_contact = min(math.pi * math.sqrt(m / k) for m, k in ((m_min / 2.0, cfg.contact.kn), (m_min, cfg.wall.kn)))
    if dt < t_contact / MAX_STEPS_PER_CONTACT:
        raise InputError(f"run.dt = {dt:g} s is below any useful time step: the shortest contact ({t_contact:.3g} s) "
                         f"would take {t_contact / dt:.3g} steps; the limit is {MAX_STEPS_PER_CONTACT:g} steps "
                         f"per contact, dt >= {t_contact / MAX_STEPS_PER_CONTACT:.3g} s")
    s = cfg.shaking
    keys = COMMON_SHAKING_KEYS if s.is_user_class else KIND_KEYS[s.kind]
    for key in ("frequency", "frequency2"):
        f = getattr(s, key) if key in keys else None
        if f and 2.0 * dt * f >= 1.0:
            raise InputError(f"shaking.{key} = {f:g} Hz: its period {1.0 / f:.3g} s is not longer than two time "
                             f"steps (run.dt = {dt:g} s), the Nyquist limit below which the motion is aliased")
    if s.kind == "taps" and s.tap_duration <= 2.0 * dt:
        raise InputError(f"shaking.tap_duration = {s.tap_duration:g} s is not longer than two time steps "
                         f"(run.dt = {dt:g} s): the tap would not be sampled")


def _impact_speed(cfg, solid: float) -> tuple[float, str]:
    """(speed [m/s], what it is, with ``{speed}`` where the speed goes): the larger of the
    container's peak speed (a built-in motion) and the speed of a free fall from the top of the
    insertion region under the strongest gravity of the config."""
    g_max, g_key = _strongest_gravity(cfg)
    height = region_height(cfg, solid, 0.5 * diameter_range(cfg)[1])
    fall = math.sqrt(2.0 * g_max * height)
    law = cfg.shaking.law()
    peak = law.peak_speed() if law is not None else 0.0
    if peak > fall:
        keys = ", ".join(f"shaking.{k} = {getattr(cfg.shaking, k):g} {_UNITS[k.rstrip('2')]}"
                         for k in KIND_KEYS[cfg.shaking.kind] if not k.startswith("phase"))
        return peak, f"the container's peak speed {{speed}} ({keys})"
    return fall, f"the free fall from the insertion height {height:.3g} m ({g_key} = {g_max:g} m/s^2) at {{speed}}"


def _strongest_gravity(cfg) -> tuple[float, str]:
    """(the largest |g| of the schedule [m/s^2], its key): a piecewise schedule's largest value,
    else g (a function's reference)."""
    g = cfg.gravity
    if g.schedule == "piecewise":
        return max(math.hypot(*v) if isinstance(v, list) else abs(v) for v in g.values), "gravity.values"
    return abs(g.g), "gravity.g"


_UNITS = {"amplitude": "m", "amplitude_end": "m", "frequency": "Hz", "tap_duration": "s", "tap_period": "s",
          "ramp_time": "s"}
