"""The one (r)MSD core: quantity names, lag grid, per-particle squared displacements, result type.

Numpy only. Used on the fly by :class:`taichigran.run.msd.MSDAccumulator` (reference data kept at
each waiting time) and from stored frames by :mod:`taichigran.analysis.msd`; both return
:class:`MSDResults`, which is also what :meth:`taichigran.io.h5md.TrajectoryReader.msd` reads back.

For particle i with radius r_i (d = 2 r_i), between a reference time t_w and t_w + dt
(docs/model.md section 6: observables), all [m^2]:

- ``translational``           |x_i(t_w+dt) - x_i(t_w)|^2
- ``translational_container`` the same with the container offset w(t) subtracted from z
- ``rotational``              (r_i (A_i(t_w+dt) - A_i(t_w)))^2, A = int |omega| dt   (the paper's rMSD)
- ``rotational_vector``       r_i^2 |Omega_i(t_w+dt) - Omega_i(t_w)|^2, Omega = int omega dt
- ``body_point``              |R (Q_i(t_w+dt) - Q_i(t_w)) e|^2 averaged over the body-fixed unit
  vectors e = e_x, e_y, e_z (equivalently over every direction: a point uniformly spread on the
  sphere of radius R fixed in the particle); Q = rotation matrix of the orientation quaternion.
  In closed form (8/3) R^2 sin^2(theta/2) = (4/3) R^2 (1 - cos theta), theta the angle of the
  relative rotation q_i(t_w)^* q_i(t_w+dt).

Every function broadcasts over leading axes: (N,...) for one pair of states, (n, N, ...) for n
time origins at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: the (r)MSD quantities, in the order of ``/observables/msd`` (all [m^2])
QUANTITIES = ("translational", "translational_container", "rotational", "rotational_vector", "body_point")
#: the quantities that need rotation (zero for frictionless runs)
ROTATIONAL = ("rotational", "rotational_vector", "body_point")


# ---- the lag grid ---------------------------------------------------------------------------------
def log_spaced_lags(n_max: int, per_decade: int, spacing: str = "decades") -> np.ndarray:
    """Unique integer lags 1..``n_max`` (time steps or frame intervals), ``per_decade`` per factor
    of ten; (L,) int64, empty for ``n_max`` < 1.

    spacing ``"decades"`` (the on-the-fly grid): the points round(10^(k/per_decade)), a lattice that
    runs of any length share, plus ``n_max`` itself; ``"span"`` (the frame-based grid):
    ceil(per_decade log10 n_max) + 1 points evenly spread in log from 1 to ``n_max``.

    A grid whose points lie closer than half a lag apart everywhere holds every lag 1..``n_max``:
    it is returned as such, without the points (``per_decade`` at least 2 ln(10) ``n_max``, or
    2 ln(n_max) ``n_max`` points for ``"span"``), so that no grid costs more than its lags."""
    if n_max < 1:
        return np.zeros(0, dtype=np.int64)
    every_lag = (per_decade >= 2 * math.log(10) * n_max if spacing == "decades"
                 else math.log10(n_max) * per_decade >= 2 * math.log(n_max) * n_max + 1)
    if every_lag and spacing in ("decades", "span"):
        return np.arange(1, n_max + 1, dtype=np.int64)
    if spacing == "decades":
        k = np.arange(0, int(np.floor(np.log10(n_max) * per_decade)) + 1)
        lags = np.unique(np.rint(10.0 ** (k / per_decade)).astype(np.int64))
        lags = lags[(lags >= 1) & (lags <= n_max)]
        return np.unique(np.append(lags, n_max))
    if spacing == "span":
        n_points = int(np.ceil(np.log10(n_max) * per_decade)) + 1
        lags = np.unique(np.round(np.logspace(0, np.log10(n_max), max(n_points, 1))).astype(np.int64))
        return lags[(lags >= 1) & (lags <= n_max)]
    raise ValueError(f"unknown lag spacing {spacing!r} (decades or span)")


# ---- per-particle squared displacements -----------------------------------------------------------
def translational_sq(x_ref, x) -> np.ndarray:
    """|x - x_ref|^2 [m^2] of positions (..., 3) [m]: (...)."""
    dx = x - x_ref
    return np.sum(dx * dx, axis=-1)


def container_frame_sq(x_ref, x, offset_ref, offset, vector: bool = False) -> np.ndarray:
    """|x - x_ref|^2 [m^2] in the container frame: the change of the container offset w [m]
    (a scalar or (...) over the leading axes of (..., N, 3) positions) subtracted from dz, or
    with ``vector``, the change of its displacement (3,) or (..., 3) [m] subtracted from dx."""
    dx = x - x_ref
    du = np.asarray(offset, dtype=np.float64) - np.asarray(offset_ref, dtype=np.float64)
    if not vector:
        du = np.stack([np.zeros_like(du), np.zeros_like(du), du], axis=-1)
    d = [dx[..., k] - du[..., k][..., None] for k in range(3)]  # x - 0.0 = x: the z-only case bitwise
    return d[0] ** 2 + d[1] ** 2 + d[2] ** 2


def rotational_sq(radius, abs_integral_ref, abs_integral) -> np.ndarray:
    """(r (A - A_ref))^2 [m^2], A = int |omega| dt [rad] (..., N), radius (N,) [m]: the paper's rMSD term."""
    return (radius * (abs_integral - abs_integral_ref)) ** 2


def rotational_vector_sq(radius, integral_ref, integral) -> np.ndarray:
    """r^2 |Omega - Omega_ref|^2 [m^2], Omega = int omega dt [rad] (..., N, 3), radius (N,) [m]."""
    d = integral - integral_ref
    return radius**2 * np.sum(d * d, axis=-1)


def rotation_sin2(q_ref, q) -> np.ndarray:
    """sin^2(theta/2) of the rotation taking orientation ``q_ref`` to ``q`` (quaternions (..., 4),
    (w,x,y,z)): |vector part of q_ref^* q|^2 / (|q_ref|^2 |q|^2), free of the cancellation of
    1 - (q_ref . q)^2; q and -q give the same value."""
    w1, v1 = q_ref[..., :1], q_ref[..., 1:]
    w2, v2 = q[..., :1], q[..., 1:]
    v = w1 * v2 - w2 * v1 - np.cross(v1, v2)
    norm = np.sum(q_ref * q_ref, axis=-1) * np.sum(q * q, axis=-1)
    return np.sum(v * v, axis=-1) / norm


def body_point_sq(point_radius, q_ref, q) -> np.ndarray:
    """(8/3) R^2 sin^2(theta/2) [m^2]: the displacement of a point at distance R [m] (scalar or
    (N,)) from the centre, averaged over the body-fixed directions, for orientations (..., N, 4)."""
    return (8.0 / 3.0) * point_radius**2 * rotation_sin2(q_ref, q)


def squared_displacements(ref: dict, state: dict, radius, body_point_radius: float) -> dict:
    """Every quantity of :data:`QUANTITIES` per particle [m^2] between two states, dicts with
    ``position`` (..., N, 3) [m], ``container_offset`` [m], ``omega_abs_integral`` (..., N) [rad],
    ``omega_integral`` (..., N, 3) [rad], ``orientation`` (..., N, 4); radius (N,) [m];
    body_point_radius R [m] (0: each particle's radius). Returns name -> (..., N)."""
    big_r = radius if body_point_radius <= 0 else body_point_radius
    return {
        "translational": translational_sq(ref["position"], state["position"]),
        "translational_container": translational_container_sq(ref, state),
        "rotational": rotational_sq(radius, ref["omega_abs_integral"], state["omega_abs_integral"]),
        "rotational_vector": rotational_vector_sq(radius, ref["omega_integral"], state["omega_integral"]),
        "body_point": body_point_sq(big_r, ref["orientation"], state["orientation"]),
    }


def translational_container_sq(ref: dict, state: dict) -> np.ndarray:
    """The ``translational_container`` quantity, :func:`container_frame_sq` between two states: with the displacement vectors
    ``container_offset_vector`` (3,) [m] where both hold one, else the z offsets ``container_offset``."""
    if "container_offset_vector" in ref and "container_offset_vector" in state:
        return container_frame_sq(ref["position"], state["position"], ref["container_offset_vector"],
                                  state["container_offset_vector"], vector=True)
    return container_frame_sq(ref["position"], state["position"], ref["container_offset"], state["container_offset"])


# ---- the result type ------------------------------------------------------------------------------
@dataclass(frozen=True)
class MSDResults:
    """(r)MSD of one run at W waiting times and L lags, from either source.

    waiting_times (W,) [s] (shaking clock); lags (L,) [s]; means: name -> (W, L) [m^2] for the
    names of :data:`QUANTITIES` present (NaN where t_w + lag is beyond the run or not reached);
    lag_steps (L,) int (on the fly) or None; packing_fraction (W,) (centres) at each t_w, or None;
    per_particle_lags (P,) [s] and per_particle: name -> (W, P, N) [m^2] (on the fly only);
    body_point_radius R [m] (0: each particle's own radius); source ``"on-the-fly"`` or ``"frames"``.

    The quantities read as attributes too: ``results.translational`` is ``means["translational"]``
    (None when absent).
    """

    waiting_times: np.ndarray
    lags: np.ndarray
    means: dict
    lag_steps: np.ndarray | None = None
    packing_fraction: np.ndarray | None = None
    per_particle_lags: np.ndarray = field(default_factory=lambda: np.zeros(0))
    per_particle: dict = field(default_factory=dict)
    body_point_radius: float = 0.0
    source: str = "on-the-fly"

    def __getattr__(self, name):
        if name in QUANTITIES:
            return self.__dict__.get("means", {}).get(name)
        raise AttributeError(name)

    def get(self, kind: str):
        """The (W, L) curve of ``kind`` (one of :data:`QUANTITIES`), or None."""
        if kind not in QUANTITIES:
            raise KeyError(f"unknown MSD quantity {kind!r}; one of {', '.join(QUANTITIES)}")
        return self.means.get(kind)

    def has_rotation(self) -> bool:
        """True when a rotational curve with nonzero values is present."""
        return any(self.means.get(k) is not None and np.any(np.nan_to_num(self.means[k]) > 0) for k in ROTATIONAL)
