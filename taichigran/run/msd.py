"""On-the-fly translational and rotational mean-squared displacements (docs/model.md section 6: observables).

Lags from one time step to the run length at several waiting times cannot come from stored frames
(20,000 x 3 doubles a frame), so :class:`MSDAccumulator` keeps, for each waiting time t_w, a copy
of the particles' reference data at t_w and evaluates every quantity when the run passes
t_w + lag, for log-spaced lags. It works on the numpy arrays of ``Simulation.get_state()`` only.
The quantities, the lag grid and the per-particle formulas are those of :mod:`taichigran.model.msd`
(the frame-based analysis uses the same core); results are a :class:`~taichigran.model.msd.MSDResults`.

The reported values are means over the particles (W, L) and per-particle values (W, P, N) at a
few lags. Lags not reached within the run stay NaN.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..model.msd import QUANTITIES, MSDResults, log_spaced_lags, squared_displacements
from .triggers import At


_REF_KEYS = ("position", "omega_abs_integral", "omega_integral", "orientation")


def lag_steps_of_run(n_steps: int, lags_per_decade: int, per_particle_lag_steps) -> np.ndarray:
    """The accumulator's lags [steps] (L,): the log grid from one step to the run length ``n_steps``
    (whatever the waiting times), plus the per-particle lags within the run."""
    grid = log_spaced_lags(int(n_steps), lags_per_decade, "decades")
    extra = [int(s) for s in per_particle_lag_steps if int(s) <= n_steps]
    return np.unique(np.concatenate([grid, np.asarray(extra, dtype=np.int64)])).astype(np.int64)


class MSDAccumulator:
    """(r)MSD at ``waiting_steps`` for lags ``lag_steps``, accumulated from states at event steps.

    Parameters
    ----------
    dt : float
        Time step [s].
    n_steps : int
        Length of the shaking run in time steps (the lags reach it).
    waiting_steps : sequence of int
        Waiting times t_w in steps on the shaking clock (0 <= t_w <= n_steps).
    lags_per_decade : int
        Log spacing of the lags (from one step to ``n_steps``).
    per_particle_lag_steps : sequence of int
        Lags (steps, >= 1) at which per-particle values are kept; they are added to the lag grid.
        Lags beyond the run stay NaN.
    radius : (N,) numpy.ndarray
        Particle radii [m].
    body_point_radius : float
        Radius R [m] of the body-fixed point (0: each particle's radius).

    Drive it with :meth:`update` at every step of :attr:`event_steps` (the :attr:`trigger`), in
    increasing order; the results so far are :attr:`means` (dict name -> (W, L)), :attr:`per_particle`
    (dict name -> (W, P, N)) and :attr:`packing_fraction` (W,), together :attr:`results`.
    """

    def __init__(self, *, dt, n_steps, waiting_steps, lags_per_decade, per_particle_lag_steps, radius,
                 body_point_radius=0.0, packing_fraction=None):
        self.dt = float(dt)
        self.n_steps = int(n_steps)
        self.waiting_steps = np.asarray(sorted(set(int(s) for s in waiting_steps)), dtype=np.int64)
        if self.waiting_steps.size and (self.waiting_steps[0] < 0 or self.waiting_steps[-1] > self.n_steps):
            raise InputError("msd waiting times must lie within the shaking run")
        self.per_particle_lag_steps = np.asarray([int(s) for s in per_particle_lag_steps], dtype=np.int64)
        if np.any(self.per_particle_lag_steps < 1):
            raise InputError("per-particle msd lags must be at least one time step")
        self.lag_steps = lag_steps_of_run(self.n_steps, lags_per_decade, self.per_particle_lag_steps)
        self.radius = np.asarray(radius, dtype=np.float64)
        self.body_point_radius = float(body_point_radius)
        self._packing = packing_fraction
        nw, nl, npp, n = len(self.waiting_steps), len(self.lag_steps), len(self.per_particle_lag_steps), len(self.radius)
        self.means = {q: np.full((nw, nl), np.nan) for q in QUANTITIES}
        self.per_particle = {q: np.full((nw, npp, n), np.nan) for q in QUANTITIES}
        self.packing_fraction = np.full(nw, np.nan)
        self._refs: dict[int, dict] = {}
        self._lag_index = {int(s): i for i, s in enumerate(self.lag_steps)}
        self._pp_index = {}
        for p, s in enumerate(self.per_particle_lag_steps):
            self._pp_index.setdefault(int(s), []).append(p)
        self._last_step = -1

    # ---- schedule ---------------------------------------------------------------------------------
    @property
    def lags(self) -> np.ndarray:
        """(L,) lags [s]."""
        return self.lag_steps * self.dt

    @property
    def waiting_times(self) -> np.ndarray:
        """(W,) waiting times [s]."""
        return self.waiting_steps * self.dt

    @property
    def event_steps(self) -> np.ndarray:
        """Sorted unique steps at which :meth:`update` must see the state."""
        ev = [self.waiting_steps]
        for s in self.waiting_steps:
            lag = self.lag_steps[s + self.lag_steps <= self.n_steps]
            ev.append(s + lag)
        return np.unique(np.concatenate(ev)).astype(np.int64) if ev else np.zeros(0, np.int64)

    @property
    def trigger(self) -> At:
        return At(self.event_steps)

    def layout(self) -> dict:
        """Axes of the results, for :class:`~taichigran.io.h5md.TrajectoryWriter`."""
        return {
            "waiting_times": self.waiting_times, "lags": self.lags, "lag_steps": self.lag_steps,
            "per_particle_lags": self.per_particle_lag_steps * self.dt, "body_point_radius": self.body_point_radius,
        }

    @property
    def results(self) -> MSDResults:
        """The results accumulated so far (copies), as the trajectory stores them."""
        return MSDResults(
            waiting_times=self.waiting_times, lags=self.lags, lag_steps=self.lag_steps.copy(),
            means={q: v.copy() for q, v in self.means.items()}, packing_fraction=self.packing_fraction.copy(),
            per_particle_lags=self.per_particle_lag_steps * self.dt,
            per_particle={q: v.copy() for q, v in self.per_particle.items()},
            body_point_radius=self.body_point_radius, source="on-the-fly",
        )

    # ---- accumulation -----------------------------------------------------------------------------
    @staticmethod
    def reference(state: dict) -> dict:
        """The reference data kept at a waiting time (copies of the state arrays)."""
        ref = {k: np.array(state[k], dtype=np.float64, copy=True) for k in _REF_KEYS}
        ref["container_offset"] = float(state["container_offset"])
        if "container_offset_vector" in state:
            ref["container_offset_vector"] = np.array(state["container_offset_vector"], dtype=np.float64)
        return ref

    def update(self, step: int, state: dict) -> dict:
        """Process the state at shaking step ``step``. Returns what changed:
        ``{"means": bool, "packing_fraction": bool, "per_particle": {name: [(w, p, values)]}}``."""
        step = int(step)
        if step <= self._last_step:
            raise ValueError(f"msd update at step {step} after step {self._last_step}")
        self._last_step = step
        changed = {"means": False, "packing_fraction": False, "per_particle": {}}
        for w, sw in enumerate(self.waiting_steps):
            sw = int(sw)
            if sw == step:
                self._refs[w] = self.reference(state)
                if self._packing is not None:
                    self.packing_fraction[w] = self._packing(state["position"], self.radius)
                    changed["packing_fraction"] = True
            elif sw < step and w in self._refs:
                lag = step - sw
                li = self._lag_index.get(lag)
                pps = self._pp_index.get(lag, [])
                if li is None and not pps:
                    continue
                sq = squared_displacements(self._refs[w], state, self.radius, self.body_point_radius)
                for q, values in sq.items():
                    if li is not None:
                        self.means[q][w, li] = values.mean()
                        changed["means"] = True
                    for p in pps:
                        self.per_particle[q][w, p] = values
                        changed["per_particle"].setdefault(q, []).append((w, p, values))
                if lag >= self._last_needed_lag(sw):
                    del self._refs[w]  # all lags of this waiting time done
        return changed

    def _last_needed_lag(self, sw: int) -> int:
        lags = [int(s) for s in self.lag_steps if sw + s <= self.n_steps]
        lags += [int(s) for s in self.per_particle_lag_steps if sw + s <= self.n_steps]
        return max(lags, default=0)

    # ---- checkpoint -------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        """Everything needed to continue bitwise (numpy arrays and ints)."""
        d = {"last_step": np.int64(self._last_step), "packing_fraction": self.packing_fraction.copy(),
             "ref_waiting_indices": np.asarray(sorted(self._refs), dtype=np.int64)}
        for q in QUANTITIES:
            d[f"means/{q}"] = self.means[q].copy()
            d[f"per_particle/{q}"] = self.per_particle[q].copy()
        for w, ref in self._refs.items():
            for k, v in ref.items():
                d[f"refs/{w}/{k}"] = np.asarray(v)
        return d

    def load_state_dict(self, d: dict) -> None:
        self._last_step = int(d["last_step"])
        self.packing_fraction = np.array(d["packing_fraction"], dtype=np.float64)
        for q in QUANTITIES:
            self.means[q] = np.array(d[f"means/{q}"], dtype=np.float64)
            self.per_particle[q] = np.array(d[f"per_particle/{q}"], dtype=np.float64)
        self._refs = {}
        for w in np.asarray(d["ref_waiting_indices"], dtype=np.int64):
            w = int(w)
            ref = {k: np.array(d[f"refs/{w}/{k}"], dtype=np.float64) for k in _REF_KEYS}
            ref["container_offset"] = float(d[f"refs/{w}/container_offset"])
            if f"refs/{w}/container_offset_vector" in d:  # absent in checkpoints of older versions
                ref["container_offset_vector"] = np.array(d[f"refs/{w}/container_offset_vector"], dtype=np.float64)
            self._refs[w] = ref
