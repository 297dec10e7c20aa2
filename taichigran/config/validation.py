"""Validation of a whole :class:`~taichigran.config.document.Config` (:func:`validate`):
physical sanity (positive sizes, a box the particles fit in, finite times) and the choices a
key takes; each failure is one InputError naming the key. The time-step stability check needs
the contact law's masses and is the engine's (:func:`taichigran.model.stability.check_time_step`)."""

from __future__ import annotations

import math

from ..errors import InputError
from ..model.shaking import KIND_KEYS
from .sections import ARCHS, COMMON_SHAKING_KEYS, ENGINE_ARCHS, PACKING_DEFINITIONS, Gravity, Shaking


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
    non_negative("neighbor.skin", cfg.neighbor.skin)
    positive("run.dt", cfg.run.dt)
    if cfg.run.arch in ARCHS and cfg.run.arch not in ENGINE_ARCHS:
        raise InputError(f"run.arch = {cfg.run.arch!r}: the engine computes in f64, which Taichi's {cfg.run.arch} "
                         f"backend does not compile; use cpu or cuda")
    if cfg.run.arch not in ENGINE_ARCHS:
        raise InputError(f"run.arch must be one of {', '.join(ENGINE_ARCHS)}, got {cfg.run.arch!r}")
    if cfg.run.threads < 0:
        raise InputError(f"run.threads must be >= 0, got {cfg.run.threads}")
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
    mean_d3 = p.diameter**3 * (1 + 3 * (p.polydispersity**2 if p.distribution == "gaussian" else p.polydispersity**2 / 3))
    solid = p.count * math.pi * mean_d3 / 6
    volume = cfg.box.size[0] * cfg.box.size[1] * cfg.box.size[2]
    if solid > 0.58 * volume:
        raise InputError(
            f"{p.count} particles (solid volume {solid:.3g} m^3) do not fit in box.size {cfg.box.size}: "
            f"a random packing (phi ~ 0.58) of them needs {solid / 0.58:.3g} m^3, the box has {volume:.3g} m^3"
        )
