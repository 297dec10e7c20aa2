"""The regimes of the compaction phi(t) (the paper: (I) fast densification, (II) slower
densification, (III) no further densification).

The rule, on the local slope of phi against log t, s(t) = dphi/dlog10 t (a straight-line fit
over ``half_width`` decades around each time, on the times t > 0 of the curve):

- no densification at all (the gain phi(end) - phi(start) below ``min_gain``): regime III
  throughout;
- else s_max = the largest slope; regime I runs from the start to the first time after the
  slope's maximum at which s falls below ``fast`` s_max (default 1/2); regime II from there to the
  first later time at which s falls below ``slow`` s_max (default 1/10); regime III after that.
  A boundary not reached within the curve is None (the curve ends in that regime).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ._base import Compute, as_array, result


class CompactionRegimes(Compute):
    """Regimes I/II/III of a packing-fraction curve phi(t).

    Parameters
    ----------
    fast, slow : float
        Fractions of the largest slope ending regime I and regime II (0.5, 0.1).
    half_width : float
        Half-width [decades of t] of the local slope fit (0.2).
    min_gain : float
        Below this total gain of phi the curve has no densification (0.002).
    """

    def __init__(self, fast: float = 0.5, slow: float = 0.1, half_width: float = 0.2, min_gain: float = 0.002):
        if not (0 < slow < fast < 1):
            raise InputError(f"need 0 < slow < fast < 1, got fast = {fast!r}, slow = {slow!r}")
        if not half_width > 0:
            raise InputError(f"half_width must be positive, got {half_width!r}")
        self.fast, self.slow, self.half_width, self.min_gain = float(fast), float(slow), float(half_width), float(min_gain)

    def _params(self):
        return {"fast": self.fast, "slow": self.slow, "half_width": self.half_width, "min_gain": self.min_gain}

    def compute(self, time, phi):
        """time (T,) [s] increasing; phi (T,) (NaN values skipped). The gain runs from the value
        at t = 0 (the bed at rest before shaking) where the curve has one, else from its first
        point: the lift-off of the first periods is no densification."""
        t = as_array("time", time, ndim=1)
        y = as_array("phi", phi, ndim=1)
        if t.shape != y.shape:
            raise InputError(f"time {t.shape} and phi {y.shape} differ in length")
        at_rest = np.isfinite(y) & (t == 0)
        start = float(y[at_rest][-1]) if at_rest.any() else None
        ok = np.isfinite(t) & np.isfinite(y) & (t > 0)
        t, y = t[ok], y[ok]
        if len(t) < 3:
            raise InputError("the regimes of phi(t) need at least 3 points at t > 0")
        x = np.log10(t)
        slope = np.full(len(t), np.nan)
        for k, xk in enumerate(x):
            sel = np.abs(x - xk) <= self.half_width + 1e-12
            if sel.sum() < 3:
                sel = np.zeros(len(x), bool)
                sel[max(0, k - 1):min(len(x), k + 2)] = True
            xm = x[sel] - x[sel].mean()
            if np.sum(xm**2) > 0:
                slope[k] = float(np.sum(xm * (y[sel] - y[sel].mean())) / np.sum(xm**2))
        self._time, self._slope = t, slope
        self._gain = float(y[-1] - (y[0] if start is None else start))
        self._densifies = self._gain >= self.min_gain and np.any(slope > 0)
        self._t12 = self._t23 = None
        if self._densifies:
            k_max = int(np.nanargmax(slope))
            s_max = float(slope[k_max])
            after = np.nonzero((np.arange(len(t)) > k_max) & (slope < self.fast * s_max))[0]
            if after.size:
                k12 = int(after[0])
                self._t12 = float(t[k12])
                later = np.nonzero((np.arange(len(t)) > k12) & (slope < self.slow * s_max))[0]
                if later.size:
                    self._t23 = float(t[int(later[0])])
            self._s_max = s_max
        else:
            self._s_max = float(np.nanmax(slope)) if np.any(np.isfinite(slope)) else float("nan")
        return self._mark_computed()

    @result
    def time(self) -> np.ndarray:
        """(T',) [s] the times t > 0 used."""
        return self._time

    @result
    def slope(self) -> np.ndarray:
        """(T',) dphi/dlog10 t."""
        return self._slope

    @result
    def densifies(self) -> bool:
        """Whether the curve densifies at all (gain >= min_gain)."""
        return bool(self._densifies)

    @result
    def boundary_I_II(self):
        """t [s] where regime I ends, or None."""
        return self._t12

    @result
    def boundary_II_III(self):
        """t [s] where regime II ends, or None."""
        return self._t23

    def regime_at(self, t: float) -> str:
        """"I", "II" or "III" at time t [s]."""
        if not self.densifies:
            return "III"
        if self.boundary_I_II is None or t < self.boundary_I_II:
            return "I"
        if self.boundary_II_III is None or t < self.boundary_II_III:
            return "II"
        return "III"

    def as_dict(self) -> dict:
        """Plain-JSON summary: the boundaries [s], the largest slope, the gain, the rule's fractions."""
        s = self._s_max
        return {
            "densifies": self.densifies,
            "gain": self._gain,
            "max_slope_per_decade": float(s) if np.isfinite(s) else None,
            "boundary_I_II": self.boundary_I_II,
            "boundary_II_III": self.boundary_II_III,
            "final_regime": self.regime_at(float(self._time[-1])),
            "rule": {"fast": self.fast, "slow": self.slow, "half_width_decades": self.half_width, "min_gain": self.min_gain},
        }


def period_means(time, phi, period: float | None):
    """Means of phi over consecutive whole shaking periods: time (T,) [s] increasing, phi (T,),
    period [s] (None or 0: the samples themselves). The first block starts at the first time
    t > 0; each mean is stamped at its block's end. Returns (t (B,) [s], mean (B,)); NaN values
    are skipped, a block without a finite value is dropped. At the settled start (t = 0) the bed
    is at rest and needs no average: t = 0 is returned as it is, first."""
    t, y = np.asarray(time, float), np.asarray(phi, float)
    ok = np.isfinite(t) & np.isfinite(y)
    t, y = t[ok], y[ok]
    head_t, head_y = t[t <= 0][-1:], y[t <= 0][-1:]
    t, y = t[t > 0], y[t > 0]
    if not period or len(t) == 0:
        return np.concatenate([head_t, t]), np.concatenate([head_y, y])
    block = np.floor((t - 1e-12 * period) / period).astype(np.int64)
    ends, means = [], []
    for b in np.unique(block):
        sel = block == b
        ends.append((b + 1) * period)
        means.append(float(np.mean(y[sel])))
    return np.concatenate([head_t, ends]), np.concatenate([head_y, means])


def resolution(time, phi, period: float | None) -> float:
    """The smallest change of phi(t) a curve resolves [same unit as phi]: the standard deviation of
    one period mean (:func:`period_means`) about the next, sqrt(var(d) / 2) of the first
    differences d of the period means over the second half of the curve (where it is flattest;
    their median, the trend, removed). It holds both the fluctuations of the packing and the
    step of the definition itself (one sphere entering a counting region moves ``core`` by its
    volume over the region's). NaN with fewer than 3 period means there."""
    t, m = period_means(time, phi, period)
    m = m[t > 0]
    m = m[len(m) // 2:]
    if len(m) < 3:
        return float("nan")
    d = np.diff(m)
    return float(np.sqrt(np.mean((d - np.median(d)) ** 2) / 2.0))
