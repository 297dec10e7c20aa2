"""Translational and rotational mean-squared displacements at successive waiting times.

All classes take frames as arrays (rows in particle id order) and average over particles and
over the time origins of each waiting time t_w (docs/model.md section 6: observables):

- :class:`MSD`: < |x_i(t_w + dt) - x_i(t_w)|^2 >, in the lab frame or in the container frame
  (the container offset w(t) subtracted from z, or its displacement vector u(t) (T,3) from the
  positions: horizontal shaking moves the container along x);
- :class:`RotationalMSD`: the paper's rMSD < ((d_i/2) int_{t_w}^{t_w+dt} |omega_i| dt')^2 >
  and the vector form < (d_i/2)^2 |int omega_i dt'|^2 >;
- :class:`BodyPointMSD`: the displacement of a point fixed in the particle at distance R from
  its centre, from the orientation quaternions: < |R (Q_i(t_w+dt) - Q_i(t_w)) e|^2 >.

Waiting times and origins: for each t_w the origins are the frames with
t_w <= t <= t_w + origin_window (origin_window = 0: the first frame at or after t_w);
``waiting_times=None`` uses every frame as an origin (the stationary multi-origin average;
LAMMPS ``compute msd`` is the special case of the single origin t_w = 0). Lags are whole
multiples of the frame interval (frames must be evenly spaced), log-spaced by default.

The lag grid and the per-particle formulas are the core of :mod:`taichigran.model.msd`, shared
with the on-the-fly accumulator; :func:`msd_from_frames` gathers every quantity into the same
:class:`~taichigran.model.msd.MSDResults` that a run's ``/observables/msd`` reads back as.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..model.msd import (
    MSDResults,
    body_point_sq,
    container_frame_sq,
    log_spaced_lags,
    rotational_sq,
    rotational_vector_sq,
    translational_sq,
)
from ._base import Compute, as_array, new_axes, result


# ---- helpers ------------------------------------------------------------------------------
def _offsets(container_offset, n_frames: int) -> tuple[np.ndarray, bool]:
    """(the offsets, whether they are vectors): w(t) (T,) [m] along z or u(t) (T,3) [m]."""
    w = as_array("container_offset", container_offset, ndim=(1, 2))
    if w.ndim == 2 and w.shape[1] != 3:
        raise InputError(f"container_offset must be (T,) z offsets or (T,3) displacements, got shape {w.shape}")
    if w.shape[0] != n_frames:
        raise InputError(f"container_offset has {w.shape[0]} values for {n_frames} frames")
    return w, w.ndim == 2


def container_frame(position, container_offset) -> np.ndarray:
    """Positions (T,N,3) [m] in the container frame: the container offset w(t) (T,) [m]
    subtracted from z, or its displacement u(t) (T,3) [m] from the positions."""
    pos = np.array(position, dtype=float, copy=True)
    w, vector = _offsets(container_offset, pos.shape[0])
    if vector:
        pos -= w[:, None, :]
    else:
        pos[..., 2] -= w[:, None]
    return pos


def integrate_angular_velocity(times, angular_velocity):
    """Cumulative integrals from the first frame, trapezoidal rule over the frames:
    returns (int |omega| dt (T,N) [rad], int omega dt (T,N,3) [rad]).

    Exact for an angular velocity constant or linear in time between frames; for frames sparser
    than the rotational dynamics it underestimates int |omega| dt (use the engine's accumulated
    ``omega_abs_integral``/``omega_integral`` or the on-the-fly MSD instead)."""
    t = as_array("times", times, ndim=1)
    w = as_array("angular_velocity", angular_velocity, ndim=3, last=3)
    if w.shape[0] != t.shape[0]:
        raise InputError(f"angular_velocity has {w.shape[0]} frames for {t.shape[0]} times")
    dt = np.diff(t)[:, None]
    speed = np.linalg.norm(w, axis=2)
    abs_int = np.zeros(speed.shape)
    abs_int[1:] = np.cumsum(0.5 * (speed[1:] + speed[:-1]) * dt, axis=0)
    vec_int = np.zeros(w.shape)
    vec_int[1:] = np.cumsum(0.5 * (w[1:] + w[:-1]) * dt[..., None], axis=0)
    return abs_int, vec_int


def quaternion_to_matrix(q) -> np.ndarray:
    """Rotation matrices (...,3,3) of unit quaternions (...,4) (w,x,y,z), body -> lab."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


# ---- the lag/origin machinery ---------------------------------------------------------------
class _LaggedAverage(Compute):
    """Shared parameters: waiting_times [s] (None: every frame is an origin), lags [s] (None:
    log-spaced multiples of the frame interval up to the longest reachable), origin_window [s],
    lags_per_decade."""

    def __init__(self, waiting_times=None, lags=None, origin_window: float = 0.0, lags_per_decade: int = 10):
        self.waiting_times = None if waiting_times is None else np.atleast_1d(np.asarray(waiting_times, dtype=float))
        self.lags = None if lags is None else np.atleast_1d(np.asarray(lags, dtype=float))
        if not (origin_window >= 0):
            raise InputError(f"origin_window must be >= 0, got {origin_window!r}")
        if lags_per_decade < 1:
            raise InputError("lags_per_decade must be >= 1")
        self.origin_window = float(origin_window)
        self.lags_per_decade = int(lags_per_decade)

    def _params(self):
        return {
            "waiting_times": self.waiting_times,
            "lags": self.lags,
            "origin_window": self.origin_window,
            "lags_per_decade": self.lags_per_decade,
        }

    def _setup(self, times):
        t = as_array("times", times, ndim=1)
        if len(t) < 2:
            raise InputError(f"an MSD needs at least 2 frames, got {len(t)}")
        step = np.diff(t)
        interval = float(np.median(step))
        if not interval > 0 or np.any(np.abs(step - interval) > 1e-6 * interval):
            raise InputError("frames are not evenly spaced in time (lags must be multiples of one frame interval)")
        n = len(t)
        tol = 1e-9 * interval
        origins = []
        if self.waiting_times is None:
            origins.append(np.arange(n - 1))
        else:
            for tw in self.waiting_times:
                inside = np.nonzero((t >= tw - tol) & (t <= tw + self.origin_window + tol))[0]
                if len(inside) == 0:
                    later = np.nonzero(t >= tw - tol)[0]
                    inside = later[:1]
                if len(inside) == 0:
                    raise InputError(f"waiting time {tw:g} s is after the last frame ({t[-1]:g} s)")
                origins.append(inside)
        first = np.array([o[0] for o in origins])
        if self.lags is None:
            ks = log_spaced_lags(n - 1 - int(first.min()), self.lags_per_decade, "span")
        else:
            ks = np.unique(np.round(self.lags / interval).astype(np.int64))
            ks = ks[ks >= 1]
            if len(ks) == 0:
                raise InputError(f"all requested lags are shorter than the frame interval {interval:g} s")
        self._t, self._n, self._origins, self._ks, self._interval = t, n, origins, ks, interval
        self._tw = t[first]

    def _average(self, per_particle):
        """(W,L) mean over origins and particles of per_particle(i0, i1) -> (n, N); NaN where no
        origin reaches the lag; also the (W,L) origin counts."""
        out = np.full((len(self._origins), len(self._ks)), np.nan)
        counts = np.zeros(out.shape, dtype=np.int64)
        for w, orig in enumerate(self._origins):
            for l, k in enumerate(self._ks):
                i0 = orig[orig + k < self._n]
                if len(i0) == 0:
                    continue
                values = 0.0
                # chunk the origins to bound memory (n_origins x N x 3)
                chunk = 64
                for s in range(0, len(i0), chunk):
                    values = values + per_particle(i0[s : s + chunk], i0[s : s + chunk] + k).mean(axis=1).sum()
                out[w, l] = values / len(i0)
                counts[w, l] = len(i0)
        self._counts = counts
        return out

    @result
    def waiting_times_used(self) -> np.ndarray:
        """(W,) [s]: the time of the first origin of each waiting time."""
        return self._tw

    @result
    def lag_times(self) -> np.ndarray:
        """(L,) [s]: the lags dt."""
        return self._ks * self._interval

    @result
    def n_origins(self) -> np.ndarray:
        """(W,L) int: the number of time origins averaged at each (t_w, dt)."""
        return self._counts


class MSD(_LaggedAverage):
    """Translational MSD(t_w, dt) = < |x_i(t_w + dt) - x_i(t_w)|^2 > [m^2] from frames.

    Parameters: see the module docstring (waiting_times, lags, origin_window, lags_per_decade).

    >>> msd = MSD(waiting_times=[0.0, 0.5]).compute(times, positions, container_offset=w)
    >>> msd.lag_times, msd.msd, msd.msd_container          # (L,), (W,L), (W,L)
    """

    def compute(self, times, position, container_offset=None):
        """times (T,) [s] evenly spaced; position (T,N,3) [m] lab frame; container_offset (T,)
        [m]: w(t), subtracted from z for :attr:`msd_container`, or (T,3) [m]: the displacement
        u(t), subtracted from the positions (None: not computed)."""
        self._setup(times)
        pos = as_array("position", position, ndim=3, last=3)
        if pos.shape[0] != self._n:
            raise InputError(f"position has {pos.shape[0]} frames for {self._n} times")
        self._msd = self._average(lambda a, b: translational_sq(pos[a], pos[b]))
        if container_offset is not None:
            w, vector = _offsets(container_offset, self._n)
            self._msd_c = self._average(lambda a, b: container_frame_sq(pos[a], pos[b], w[a], w[b], vector=vector))
        else:
            self._msd_c = None
        return self._mark_computed()

    @result
    def msd(self) -> np.ndarray:
        """(W,L) [m^2] lab frame (NaN where no origin reaches the lag)."""
        return self._msd

    @result
    def msd_container(self):
        """(W,L) [m^2] container frame (z - w(t), or x - u(t)), or None without a container offset."""
        return self._msd_c

    def plot(self, ax=None, container: bool = False):
        return _plot_curves(ax, self.lag_times, self._msd_c if container else self._msd, self._tw, r"MSD [m$^2$]")


class RotationalMSD(_LaggedAverage):
    """The paper's rMSD and its vector form [m^2] from frames.

    rMSD(t_w, dt) = < ((d_i/2) int_{t_w}^{t_w+dt} |omega_i| dt')^2 >       (paper, eq. 6)
    vector form   = < (d_i/2)^2 |int_{t_w}^{t_w+dt} omega_i dt'|^2 >

    The integrals come from the cumulative ``omega_abs_integral`` (T,N) and ``omega_integral``
    (T,N,3) [rad] when given (the engine accumulates them every step), else from the sampled
    ``angular_velocity`` by :func:`integrate_angular_velocity`.
    """

    def compute(self, times, radius, angular_velocity=None, omega_abs_integral=None, omega_integral=None):
        """times (T,) [s]; radius (N,) [m] (d/2); angular_velocity (T,N,3) [1/s]; or the
        cumulative integrals omega_abs_integral (T,N), omega_integral (T,N,3) [rad]."""
        self._setup(times)
        if omega_abs_integral is None or omega_integral is None:
            if angular_velocity is None:
                raise InputError("RotationalMSD needs angular_velocity or the omega integrals")
            a, v = integrate_angular_velocity(self._t, angular_velocity)
            omega_abs_integral = a if omega_abs_integral is None else omega_abs_integral
            omega_integral = v if omega_integral is None else omega_integral
        a = as_array("omega_abs_integral", omega_abs_integral, ndim=2)
        v = as_array("omega_integral", omega_integral, ndim=3, last=3)
        r = np.broadcast_to(as_array("radius", radius, ndim=(0, 1)), a.shape[1:])
        if a.shape[0] != self._n or v.shape[0] != self._n:
            raise InputError("the omega integrals must have one row per frame")
        self._rmsd = self._average(lambda i, j: rotational_sq(r, a[i], a[j]))
        self._rmsd_vec = self._average(lambda i, j: rotational_vector_sq(r, v[i], v[j]))
        return self._mark_computed()

    @result
    def rmsd(self) -> np.ndarray:
        """(W,L) [m^2] the paper's rMSD."""
        return self._rmsd

    @result
    def rmsd_vector(self) -> np.ndarray:
        """(W,L) [m^2] the vector form."""
        return self._rmsd_vec

    def plot(self, ax=None, vector: bool = False):
        return _plot_curves(ax, self.lag_times, self._rmsd_vec if vector else self._rmsd, self._tw, r"rMSD [m$^2$]")


class BodyPointMSD(_LaggedAverage):
    """Mean-squared displacement [m^2] of a point fixed in each particle at distance R from its
    centre (a light scatterer), from the orientation quaternions:
    < |R (Q_i(t_w+dt) - Q_i(t_w)) e|^2 >.

    Parameters
    ----------
    point_radius : float, optional
        R [m]; default each particle's radius.
    body_vector : (3,) array, optional
        The body-frame unit vector e of the point. Default None: the average over points
        spread uniformly on the sphere of radius R, (R^2/3) ||Q(t_w+dt) - Q(t_w)||_F^2
        = (4 R^2/3)(1 - cos theta), theta the rotation angle between the two orientations
        (small angles: (2/3) R^2 theta^2).
    waiting_times, lags, origin_window, lags_per_decade : see the module docstring.
    """

    def __init__(self, point_radius=None, body_vector=None, **kwargs):
        super().__init__(**kwargs)
        if point_radius is not None and not (point_radius > 0):
            raise InputError(f"point_radius must be positive, got {point_radius!r}")
        self.point_radius = point_radius
        if body_vector is not None:
            e = np.asarray(body_vector, dtype=float)
            if e.shape != (3,) or not np.linalg.norm(e) > 0:
                raise InputError("body_vector must be a nonzero 3-vector")
            body_vector = e / np.linalg.norm(e)
        self.body_vector = body_vector

    def _params(self):
        return {"point_radius": self.point_radius, "body_vector": self.body_vector, **super()._params()}

    def compute(self, times, orientation, radius=None):
        """times (T,) [s]; orientation (T,N,4) unit quaternions (w,x,y,z) body->lab;
        radius (N,) [m] (used for R when point_radius is None)."""
        self._setup(times)
        q = as_array("orientation", orientation, ndim=3, last=4)
        if q.shape[0] != self._n:
            raise InputError(f"orientation has {q.shape[0]} frames for {self._n} times")
        q = q / np.linalg.norm(q, axis=2, keepdims=True)
        if self.point_radius is not None:
            big_r = float(self.point_radius)
        elif radius is not None:
            big_r = np.broadcast_to(as_array("radius", radius, ndim=(0, 1)), q.shape[1:2])
        else:
            raise InputError("BodyPointMSD needs point_radius or the particle radii")
        if self.body_vector is None:
            self._msd = self._average(lambda i, j: body_point_sq(big_r, q[i], q[j]))
        else:
            lab = np.einsum("tnab,b->tna", quaternion_to_matrix(q), self.body_vector)  # Q e, unit vectors
            self._msd = self._average(lambda i, j: big_r**2 * translational_sq(lab[i], lab[j]))
        return self._mark_computed()

    @result
    def msd(self) -> np.ndarray:
        """(W,L) [m^2] body-point MSD."""
        return self._msd

    def plot(self, ax=None):
        return _plot_curves(ax, self.lag_times, self._msd, self._tw, r"body-point MSD [m$^2$]")


def _plot_curves(ax, lags, curves, waiting_times, ylabel):
    from .figure_style import waiting_time_colors

    ax = new_axes(ax)
    colors = waiting_time_colors(len(curves))
    for c, y, tw in zip(colors, curves, waiting_times):
        ok = np.isfinite(y) & (y > 0)
        ax.loglog(lags[ok], y[ok], color=c, lw=1.2, label=rf"$t_w$ = {tw:.3g} s")
    ax.set_xlabel(r"lag $\Delta t$ [s]")
    ax.set_ylabel(ylabel)
    return ax


# ---- every quantity from stored frames -----------------------------------------------------------
def msd_from_frames(frames, waiting_times=None, lags=None, origin_window=0.0, lags_per_decade=10) -> MSDResults:
    """:class:`~taichigran.model.msd.MSDResults` (source ``"frames"``) from
    :class:`~taichigran.analysis.data.Frames`: translational (lab and, with the container offset,
    container frame: the displacement vector ``container_offset_vector`` where the frames hold
    it, else the z offset), rotational (int omega dt by the trapezoidal rule over the frames) and body
    point (R = each particle's radius, when orientations are present); the packing fraction
    (centres) at each t_w. Parameters as for :class:`MSD`."""
    from .packing import packing_fraction_centers

    kw = dict(waiting_times=waiting_times, lags=lags, origin_window=origin_window, lags_per_decade=lags_per_decade)
    offset = frames.container_offset if frames.container_offset_vector is None else frames.container_offset_vector
    m = MSD(**kw).compute(frames.time, frames.position, offset)
    means = {"translational": np.array(m.msd)}
    if m.msd_container is not None:
        means["translational_container"] = np.array(m.msd_container)
    if frames.angular_velocity is not None:
        r = RotationalMSD(**kw).compute(frames.time, frames.radius, angular_velocity=frames.angular_velocity)
        means["rotational"] = np.array(r.rmsd)
        means["rotational_vector"] = np.array(r.rmsd_vector)
    if frames.orientation is not None:
        b = BodyPointMSD(**kw).compute(frames.time, frames.orientation, frames.radius)
        means["body_point"] = np.array(b.msd)
    tw_index = np.searchsorted(frames.time, m.waiting_times_used)
    phi = packing_fraction_centers(frames.position[tw_index], frames.radius)
    return MSDResults(
        waiting_times=np.array(m.waiting_times_used), lags=np.array(m.lag_times), means=means,
        packing_fraction=np.atleast_1d(phi), body_point_radius=0.0, source="frames",
    )
