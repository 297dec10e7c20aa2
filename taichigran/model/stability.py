"""Time-step stability of velocity Verlet for the contact springs (no Taichi needed).

Each spring k with its dashpot gamma acting on a reduced mass m_eff is a damped oscillator
x'' = -omega^2 x - gamma_eff x', omega^2 = c k / m_eff, gamma_eff = c gamma, with c = 1 for the
normal spring and c = 7/2 for a tangential one (the contact point of a solid sphere accelerates
(1 + m r^2 / I) = 7/2 times faster than its centre). Central differences are stable for
dt < (2 / omega) (sqrt(1 + zeta^2) - zeta), zeta = gamma_eff / (2 omega) (Belytschko & Hughes),
computed as 2 / (sqrt(omega^2 + gamma_eff^2 / 4) + gamma_eff / 2), the same number without the
cancellation of the first form at large zeta (there dt < 1 / gamma_eff, not 0).
Tangential springs count only where friction is on (xmu > 0: with xmu = 0, F_t = 0).

The same oscillator, hit at speed v, reaches its deepest overlap (:func:`impact_overlap`)
(v / omega) exp(-zeta omega t*), t* the time of that maximum.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ..errors import InputError
from .spheres import sphere_mass

if TYPE_CHECKING:  # model/ is below config/: the type only, for the reader
    from ..config import Config

ROTATIONAL_FACTOR = 3.5


def diameter_range(cfg: Config) -> tuple[float, float]:
    """Smallest and largest diameter [m] the size distribution can produce."""
    p = cfg.particles
    spread = p.polydispersity * (2.5 if p.distribution == "gaussian" else 1.0)
    return p.diameter * (1.0 - spread), p.diameter * (1.0 + spread)


def _limit(k: float, gamma: float, m_eff: float) -> float:
    omega = math.sqrt(k / m_eff)
    return 2.0 / (math.hypot(omega, 0.5 * gamma) + 0.5 * gamma)


def impact_overlap(k: float, gamma: float, m_eff: float, speed: float) -> float:
    """Deepest overlap [m] of a normal contact (spring k [N/m], dashpot gamma [1/s] on the reduced
    mass m_eff [kg]: x'' = -omega^2 x - gamma x') entered at ``speed`` [m/s]: (v / omega)
    exp(-zeta tau) with zeta = gamma / (2 omega) and tau = omega t* the phase of the maximum,
    atan2(s, zeta) / s for s = sqrt(1 - zeta^2) (under-damped), 1 (critical), log(zeta + s) / s
    for s = sqrt(zeta^2 - 1) (over-damped; v / gamma, to 1e-15, beyond zeta = 1e8)."""
    omega = math.sqrt(k / m_eff)
    zeta = gamma / (2.0 * omega)
    if zeta > 1e8:
        return speed / gamma
    if zeta < 1.0:
        s = math.sqrt(1.0 - zeta * zeta)
        tau = math.atan2(s, zeta) / s
    elif zeta == 1.0:
        tau = 1.0
    else:
        s = math.sqrt(zeta - 1.0) * math.sqrt(zeta + 1.0)
        tau = math.log(zeta + s) / s
    return speed / omega * math.exp(-zeta * tau)


def spring_limits(cfg: Config, m_min: float | None = None) -> dict[str, float]:
    """Largest stable dt [s] for each active spring, keyed by name."""
    if m_min is None:
        d_min = diameter_range(cfg)[0]
        m_min = sphere_mass(0.5 * d_min, cfg.particles.density)
    c, w = cfg.contact, cfg.wall
    gt_pair = c.gamma_t if c.dampflag else 0.0
    gt_wall = w.gamma_t if c.dampflag else 0.0
    pair_m = m_min / 2.0
    limits = {
        "pair normal": _limit(c.kn, c.gamma_n, pair_m),
        "wall normal": _limit(w.kn, w.gamma_n, m_min),
    }
    if c.xmu > 0:
        limits["pair tangential"] = _limit(ROTATIONAL_FACTOR * c.kt, ROTATIONAL_FACTOR * gt_pair, pair_m)
    if w.xmu > 0:
        limits["wall tangential"] = _limit(ROTATIONAL_FACTOR * w.kt, ROTATIONAL_FACTOR * gt_wall, m_min)
    return limits


def stability_limit(cfg: Config, m_min: float | None = None) -> tuple[float, str]:
    """(dt_max [s], name of the limiting spring)."""
    limits = spring_limits(cfg, m_min)
    name = min(limits, key=limits.get)
    return limits[name], name


def contact_time(cfg: Config) -> float:
    """Duration [s] of an undamped head-on pair contact of two mean spheres, pi / sqrt(kn / m_eff)."""
    return math.pi / math.sqrt(cfg.contact.kn / (cfg.particle_mass / 2.0))


def check_time_step(cfg: Config, m_min: float | None = None) -> float:
    """Raise InputError if run.dt is unstable; return the limit [s]."""
    limit, name = stability_limit(cfg, m_min)
    if cfg.run.dt >= limit:
        raise InputError(
            f"run.dt = {cfg.run.dt:.3g} s is unstable: the {name} spring needs dt < {limit:.3g} s"
        )
    return limit
