"""The sandbox's live plots: phi(t) and the kinetic energy, drawn as lines on the GGUI canvas.

GGUI has no plot widget; a plot here is a ring buffer of samples (:class:`History`) and a
polyline in a rectangle of the canvas (:class:`Plot`), drawn with ``canvas.lines`` on a
``canvas.triangles`` background: a few hundred vertices copied per redraw, no image.

- phi(t): the paper's packing fraction (centres' bounding box) and the box-independent bulk
  value (the plateau of the solid-fraction profile), both of
  :class:`taichigran.analysis.packing.PackingFraction`; the bulk profile costs milliseconds
  to a second, so it is sampled at most once per ``phi_cost_share`` of the wall time spent;
- the kinetic energy, translational plus rotational, per particle over m g d (the settle
  criterion's ratio, :func:`taichigran.engine.protocol.kinetic_energy_ratio`), log10, sampled
  every redraw.

Time is the simulation time [s] since insertion (settling, then shaking).
"""

from __future__ import annotations

import math
import time

import numpy as np

#: samples kept per curve
CAPACITY = 300
#: (red, green, blue) of the curves
CENTERS_COLOR = (0.85, 0.25, 0.15)
BULK_COLOR = (0.15, 0.35, 0.85)
ENERGY_COLOR = (0.15, 0.55, 0.25)
BACKGROUND = (1.0, 1.0, 1.0)
FRAME_COLOR = (0.55, 0.55, 0.6)


class History:
    """The last ``capacity`` samples (time [s], one value per name) of a live curve."""

    def __init__(self, names, capacity: int = CAPACITY):
        self.names = tuple(names)
        self.capacity = int(capacity)
        self.clear()

    def clear(self) -> None:
        self._time = np.full(self.capacity, np.nan)
        self._values = np.full((len(self.names), self.capacity), np.nan)
        self._count = 0

    def append(self, t: float, **values) -> None:
        k = self._count % self.capacity
        self._time[k] = t
        for i, name in enumerate(self.names):
            self._values[i, k] = values[name]
        self._count += 1

    def __len__(self) -> int:
        return min(self._count, self.capacity)

    @property
    def time(self) -> np.ndarray:
        """(M,) sample times [s], oldest first."""
        return self._ordered(self._time)

    def values(self, name: str) -> np.ndarray:
        """(M,) samples of ``name``, oldest first."""
        return self._ordered(self._values[self.names.index(name)])

    def latest(self, name: str) -> float:
        return float(self.values(name)[-1]) if len(self) else math.nan

    def _ordered(self, a: np.ndarray) -> np.ndarray:
        if self._count <= self.capacity:
            return a[: self._count].copy()
        k = self._count % self.capacity
        return np.concatenate([a[k:], a[:k]])


def polyline_segments(x, y, lower, upper, y_range) -> np.ndarray:
    """(2 (M-1), 2) float32 canvas points, pairs of segment ends for ``canvas.lines``: the
    curve (x, y) scaled into the rectangle lower..upper (canvas coordinates 0..1, y up), x over
    its own range, y over ``y_range``; non-finite samples are left out."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if len(x) < 2:
        return np.zeros((0, 2), np.float32)
    x0, x1 = x[0], x[-1]
    u = (x - x0) / (x1 - x0) if x1 > x0 else np.zeros_like(x)
    y0, y1 = y_range
    v = np.clip((y - y0) / (y1 - y0), 0.0, 1.0) if y1 > y0 else np.full_like(y, 0.5)
    points = np.column_stack([lower[0] + u * (upper[0] - lower[0]), lower[1] + v * (upper[1] - lower[1])])
    return np.repeat(points, 2, axis=0)[1:-1].astype(np.float32)


def value_range(*curves, pad: float = 0.05, min_span: float = 0.0) -> tuple[float, float]:
    """(lo, hi) over the finite values of ``curves``, padded by ``pad`` of the span (at least
    ``min_span``); (0, 1) when there are none."""
    finite = [c[np.isfinite(c)] for c in curves]
    finite = np.concatenate(finite) if finite else np.zeros(0)
    if not len(finite):
        return 0.0, 1.0
    lo, hi = float(finite.min()), float(finite.max())
    span = max(hi - lo, min_span)
    mid = 0.5 * (lo + hi)
    return mid - 0.5 * span * (1 + 2 * pad), mid + 0.5 * span * (1 + 2 * pad)


class Plot:
    """A rectangle of the canvas (lower, upper corners in 0..1, y up) with up to a few curves."""

    def __init__(self, lower, upper, colors, capacity: int = CAPACITY):
        import taichi as ti

        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)
        self.colors = tuple(colors)
        self._curves = [ti.Vector.field(2, ti.f32, shape=2 * (capacity - 1)) for _ in self.colors]
        self._background = ti.Vector.field(2, ti.f32, shape=6)
        self._frame = ti.Vector.field(2, ti.f32, shape=8)
        (x0, y0), (x1, y1) = self.lower, self.upper
        self._background.from_numpy(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y0], [x1, y1], [x0, y1]], np.float32))
        corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], np.float32)
        self._frame.from_numpy(np.stack([corners, np.roll(corners, -1, axis=0)], axis=1).reshape(8, 2))

    def draw(self, canvas, time, curves, y_range, width: float = 0.005) -> None:
        """Draw ``curves`` (one (M,) array per colour) against ``time`` (M,)."""
        canvas.triangles(self._background, color=BACKGROUND)
        canvas.lines(self._frame, 0.0015, color=FRAME_COLOR)
        for field, color, y in zip(self._curves, self.colors, curves):
            seg = polyline_segments(time, y, self.lower, self.upper, y_range)
            if not len(seg):
                continue
            full = np.empty((field.shape[0], 2), np.float32)
            full[: len(seg)] = seg
            full[len(seg):] = seg[-1]  # unused pairs collapse onto the last point
            field.from_numpy(full)
            canvas.lines(field, width, color=color)


class LivePlots:
    """phi(t) (centres' box and bulk) and log10 of the kinetic energy ratio of a running sandbox.

    phi_cost_share: the largest share of the wall time the bulk profile may take (its next
    sample waits ``cost / share`` seconds after one that took ``cost``); 0 samples every call.
    """

    def __init__(self, capacity: int = CAPACITY, phi_cost_share: float = 0.1):
        self.phi = History(("centers", "bulk"), capacity)
        self.energy = History(("log10_ratio",), capacity)
        self.phi_cost_share = float(phi_cost_share)
        self._next_phi = 0.0
        self._plots = None

    def clear(self) -> None:
        self.phi.clear()
        self.energy.clear()
        self._next_phi = 0.0

    def sample(self, sim, now: float | None = None) -> None:
        """Record the state of ``sim`` (a :class:`~taichigran.engine.simulation.Simulation`) at its time."""
        from ..analysis.packing import PackingFraction
        from ..engine.protocol import kinetic_energy_ratio
        from ..model.box import Box

        t = sim.time
        ratio = kinetic_energy_ratio(sim)
        self.energy.append(t, log10_ratio=math.log10(ratio) if ratio > 0 else math.nan)
        now = time.perf_counter() if now is None else now
        if now < self._next_phi:
            return
        s = sim.get_state()
        lower, upper = sim.container_bounds()
        t0 = time.perf_counter()  # the profile's cost (the state copy is the redraw's anyway)
        pf = PackingFraction().compute(s["position"], s["radius"], Box(lower, upper))
        self.phi.append(t, centers=pf.centers, bulk=pf.bulk)
        if self.phi_cost_share > 0:
            self._next_phi = now + (time.perf_counter() - t0) / self.phi_cost_share

    def draw(self, canvas, lower=(0.01, 0.02), upper=(0.26, 0.36)) -> None:
        """Both plots, stacked in the canvas rectangle lower..upper (phi above, energy below)."""
        if self._plots is None:
            mid = 0.5 * (lower[1] + upper[1])
            gap = 0.02 * (upper[1] - lower[1])
            self._plots = (Plot((lower[0], mid + gap), upper, (CENTERS_COLOR, BULK_COLOR), self.phi.capacity),
                           Plot(lower, (upper[0], mid - gap), (ENERGY_COLOR,), self.energy.capacity))
        phi_plot, energy_plot = self._plots
        c, b = self.phi.values("centers"), self.phi.values("bulk")
        phi_plot.draw(canvas, self.phi.time, (c, b), self.phi_range)
        energy_plot.draw(canvas, self.energy.time, (self.energy.values("log10_ratio"),), self.energy_range)

    @property
    def phi_range(self) -> tuple[float, float]:
        return value_range(self.phi.values("centers"), self.phi.values("bulk"), min_span=0.01)

    @property
    def energy_range(self) -> tuple[float, float]:
        return value_range(self.energy.values("log10_ratio"), min_span=1.0)

    def legend(self) -> list[str]:
        """Short text lines for the panel: what the curves are, their latest values and ranges."""
        lo, hi = self.phi_range
        elo, ehi = self.energy_range
        t = self.energy.time
        span = f"t = {t[0]:.3g}..{t[-1]:.3g} s" if len(t) else "no samples yet"
        return [
            f"plots below: {span}",
            f"phi(t), plot {lo:.3f}..{hi:.3f}:",
            f"  centres' box (paper, red) {self.phi.latest('centers'):.4f}",
            f"  bulk plateau (blue) {self.phi.latest('bulk'):.4f}",
            f"log10 E_kin/(N m g d), plot {elo:.1f}..{ehi:.1f}:",
            f"  translational + rotational (green) {self.energy.latest('log10_ratio'):.2f}",
        ]
