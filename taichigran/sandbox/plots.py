"""The sandbox's live plots: matplotlib axes (ticks, units, labels, legends, log scales) drawn
into an image the window shows beside the spheres.

Panels, top to bottom (the intruder's and the user's only when there is something to show):

- packing fraction phi(t): the paper's (solid volume over the centres' bounding box) and the
  box-independent bulk value (the plateau of the solid-fraction profile), both of
  :class:`taichigran.analysis.packing.PackingFraction`;
- kinetic energy per sphere over m g0 d, log scale (the settle criterion's ratio with g0 the
  preset's gravity, so that it stays comparable while the gravity slider moves);
- the mean-squared displacement <dr^2>/d^2 against the lag tau [s], log-log, one curve per
  waiting time t_w, read from the record's on-the-fly accumulator
  (:class:`taichigran.run.msd.MSDAccumulator`): each curve grows to longer lags as the record
  goes on;
- the solid-fraction profile phi(z) against the height z/d above the floor (the latest sample);
- the intruder's height z/d above the floor and the bed's top against t;
- the user's plots (``Lab.plot``, the console), one panel each.

Time t [s] is the simulated time since the sandbox started; a dotted line marks where a record
began. Drawing a whole figure takes a matplotlib second on a loaded machine, so the image is
drawn in two layers (blitting): the axes, ticks, labels and legends are drawn when their limits
must change (chosen with room to grow, :func:`grown_limits`), at most ``draw_share`` of the
wall time; the curves are drawn onto a copy of that background at every redraw (milliseconds).
Sampling (:meth:`LivePlots.sample`) is cheap except the packing fractions (milliseconds to a
second at N = 20,000), sampled at most ``profile_share`` of the wall time.
"""

from __future__ import annotations

import math
import time

import numpy as np

#: samples kept per curve
CAPACITY = 600
CENTERS_COLOR = "tab:red"
BULK_COLOR = "tab:blue"
ENERGY_COLOR = "tab:green"
INTRUDER_COLOR = "tab:purple"
USER_COLOR = "tab:brown"
STYLE = {"font.size": 7, "axes.labelsize": 7, "legend.fontsize": 6, "xtick.labelsize": 6, "ytick.labelsize": 6,
         "axes.linewidth": 0.6, "lines.linewidth": 1.0, "xtick.direction": "in", "ytick.direction": "in",
         "legend.frameon": False, "mathtext.fontset": "dejavusans"}
TIME_LABEL = "t [s] (simulated, since the sandbox started)"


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


def msd_curves(accumulator, diameter: float, quantity: str = "translational") -> list:
    """[(t_w [s], lags (L',) [s], <dr^2>/d^2 (L',))] for each waiting time of the accumulator,
    with the lags reached so far (its finite, positive values; none yet: empty arrays)."""
    if accumulator is None:
        return []
    out = []
    means = accumulator.means[quantity]
    for w, tw in enumerate(accumulator.waiting_times):
        y = means[w] / diameter**2
        ok = np.isfinite(y) & (y > 0)
        out.append((float(tw), accumulator.lags[ok], y[ok]))
    return out


def grown_limits(values, current=None, log: bool = False, grow: float = 0.0, floor=None) -> tuple:
    """Axis limits for ``values`` (any finite ones; none: ``current`` or (0, 1)): ``current``
    while it holds them and is not more than four times (log: 1e3 times) their span, else new
    ones, padded (log: to whole decades) and with ``grow`` of the span of room above (a time
    axis). A span of a few percent of the values (log: a decade) counts as theirs when they
    have less. ``floor``: the lowest lower limit allowed."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v) & ((v > 0) if log else True)]
    if not len(v):
        return current if current is not None else ((1e-3, 1.0) if log else (0.0, 1.0))
    lo, hi = float(v.min()), float(v.max())
    if log:
        lo, hi = math.log10(lo), math.log10(hi)
    if current is not None:
        c0, c1 = (math.log10(c) for c in current) if log else current
        needed = max(hi - lo, 1.0 if log else max(0.05 * max(abs(lo), abs(hi)), 1e-12))
        if c0 <= lo and hi <= c1 and (c1 - c0) <= 4.0 * needed:
            return current
    span = hi - lo
    if log:
        a, b = math.floor(lo - 0.05), math.ceil(hi + grow * max(span, 1.0) + 0.05)
        return 10.0**a, 10.0**max(b, a + 1)
    from matplotlib.ticker import MaxNLocator

    span = span if span > 0 else max(abs(hi), 1e-9) * 0.1
    a, b = MaxNLocator(nbins=4).view_limits(lo - 0.08 * span, hi + (0.08 + grow) * span)
    if floor is not None:
        a = max(a, floor)
    return float(a), float(b)


class LivePlots:
    """The samples and the image of the sandbox's plots (see the module docstring).

    profile_share: the largest share of the wall time the packing fractions may take (their next
    sample waits ``cost / share`` s after one that took ``cost``); draw_share: the same for
    drawing the axes; 0: every call."""

    def __init__(self, capacity: int = CAPACITY, profile_share: float = 0.05, draw_share: float = 0.05):
        self.phi = History(("centers", "bulk"), capacity)
        self.energy = History(("ratio",), capacity)
        self.intruder = History(("height", "top"), capacity)
        self.user: dict = {}
        self.units: dict = {}
        self.capacity = int(capacity)
        self.profile_share = float(profile_share)
        self.draw_share = float(draw_share)
        self.profile = None  # (z / d (B,), phi (B,)) of the last packing sample
        self.marks: list = []  # times [s] where a record began
        self.msd: list = []  # msd_curves of the record
        self.box_height = 1.0  # the box's height / d (the intruder panel's range)
        self.draw_cost = 0.0  # [s] of the last drawing of the axes
        self.draws = 0  # drawings of the axes so far
        self._next_profile = 0.0
        self._next_draw = 0.0
        self._figure = None  # (key, figure, {panel: axes}, {panel: [lines]}, background)
        self._limits: dict = {}

    def clear(self) -> None:
        for h in (self.phi, self.energy, self.intruder, *self.user.values()):
            h.clear()
        self.user, self.units = {}, {}
        self.profile, self.marks, self.msd = None, [], []
        self._next_profile = 0.0
        self._figure = None

    def mark(self, t: float) -> None:
        """A record began at sandbox time t [s]."""
        self.marks.append(float(t))
        self._figure = None

    # ---- samples ----------------------------------------------------------------------------------
    def sample(self, lab, now: float | None = None, state: dict | None = None) -> None:
        """Record the lab's state at its time (``state``: its ``sim.get_state()``, if at hand)."""
        from ..analysis.packing import PackingFraction
        from ..engine.protocol import kinetic_energy_ratio
        from ..model.box import Box
        from ..run.operations import EventContext

        sim = lab.sim
        t = lab.time
        d = lab.preset.particles.diameter
        self.box_height = float(sim.box[2]) / d
        ratio = kinetic_energy_ratio(sim) * sim.cfg.gravity.reference / max(lab.preset.gravity.reference, 1e-30)
        self.energy.append(t, ratio=ratio if ratio > 0 else math.nan)
        s = state
        if lab.intruder is not None:
            s = s if s is not None else sim.get_state()
            floor = s["container_offset_vector"][2]
            others = np.ones(sim.n, bool)
            others[lab.intruder] = False
            top = float(np.max(s["position"][others, 2] + s["radius"][others]) - floor) if others.any() else math.nan
            self.intruder.append(t, height=lab.intruder_height(s) / d, top=top / d)
        for name, (func, unit) in list(lab.user_plots.items()):
            ctx = EventContext(sim, sim.shaking_steps, sim.shaking_time, log=lab.log)
            try:
                value = float(np.asarray(func(ctx), dtype=float))
            except Exception as exc:  # a plot that fails is dropped, with the reason
                lab.refuse(f"plot {name} dropped: {type(exc).__name__}: {exc}")
                del lab.user_plots[name]
                self.user.pop(name, None)
                continue
            self.units[name] = unit
            self.user.setdefault(name, History(("value",), self.capacity)).append(t, value=value)
        self.msd = msd_curves(lab.record.msd if lab.record is not None else None, d)
        now = time.perf_counter() if now is None else now
        if now < self._next_profile:
            return
        s = s if s is not None else sim.get_state()
        lower, upper = sim.container_bounds()
        t0 = time.perf_counter()
        pf = PackingFraction().compute(s["position"], s["radius"], Box(lower, upper))
        self.phi.append(t, centers=pf.centers, bulk=pf.bulk)
        profile = pf.profile
        self.profile = ((profile.bin_centers - lower[2]) / d, np.asarray(profile.solid_fraction))
        if self.profile_share > 0:
            self._next_profile = now + (time.perf_counter() - t0) / self.profile_share

    # ---- the curves of each panel -----------------------------------------------------------------
    def panels(self) -> list:
        """The panels to draw, top to bottom."""
        names = ["phi", "energy", "msd", "profile"]
        if len(self.intruder):
            names.append("intruder")
        return names + [f"user:{name}" for name in self.user]

    def curves(self, name: str) -> list:
        """[(x, y)] of the panel's curves, in the order of its lines."""
        if name == "phi":
            t = self.phi.time
            return [(t, self.phi.values("centers")), (t, self.phi.values("bulk"))]
        if name == "energy":
            return [(self.energy.time, self.energy.values("ratio"))]
        if name == "msd":
            return [(lags, y) for _, lags, y in self.msd]
        if name == "profile":
            z, phi = self.profile if self.profile is not None else (np.zeros(0), np.zeros(0))
            out = [(phi, z)]
            if len(self.intruder):
                h = self.intruder.latest("height")
                out.append((np.array([0.0, 1.0]), np.array([h, h])))
            return out
        if name == "intruder":
            t = self.intruder.time
            return [(t, self.intruder.values("height")), (t, self.intruder.values("top"))]
        h = self.user[name.split(":", 1)[1]]
        return [(h.time, h.values("value"))]

    def _wanted_limits(self, name: str, current) -> tuple:
        """(xlim, ylim) of a panel for its curves now (``current``: the ones it has, or None)."""
        cur_x, cur_y = current if current is not None else (None, None)
        curves = self.curves(name)
        xs = np.concatenate([c[0] for c in curves]) if curves else np.zeros(0)
        ys = np.concatenate([c[1] for c in curves]) if curves else np.zeros(0)
        if name == "msd":
            return grown_limits(xs, cur_x, log=True), grown_limits(ys, cur_y, log=True)
        if name == "profile":
            return (0.0, 0.8), grown_limits(self.profile[0] if self.profile is not None else [], cur_y, floor=0.0)
        if name == "intruder":
            return grown_limits(xs, cur_x, grow=0.3), (0.0, self.box_height)
        return grown_limits(xs, cur_x, grow=0.3), grown_limits(ys, cur_y, log=name == "energy")

    # ---- the image --------------------------------------------------------------------------------
    def image(self, width: int, height: int, now: float | None = None) -> np.ndarray:
        """(height, width, 4) uint8 RGBA: the axes (drawn again when a panel's limits or the
        panels change, at most ``draw_share`` of the wall time) with the curves now."""
        import matplotlib

        now = time.perf_counter() if now is None else now
        names = self.panels()
        key = (width, height, tuple(names), len(self.msd))
        with matplotlib.rc_context(STYLE):
            stale = self._figure is None or self._figure[0] != key
            if not stale and now >= self._next_draw:
                stale = any(self._wanted_limits(n, self._limits.get(n)) != self._limits.get(n) for n in names)
            if stale:
                t0 = time.perf_counter()
                self._draw_axes(key, names)
                self.draw_cost = time.perf_counter() - t0
                self.draws += 1
                if self.draw_share > 0:
                    self._next_draw = now + self.draw_cost / self.draw_share
            _, fig, axes, lines, background = self._figure
            fig.canvas.restore_region(background)
            for name in names:
                for line, (x, y) in zip(lines[name], self.curves(name)):
                    line.set_data(x, y)
                    axes[name].draw_artist(line)
            return np.asarray(fig.canvas.buffer_rgba()).copy()

    def _draw_axes(self, key, names) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        width, height = key[:2]
        if self._figure is not None and self._figure[0][:3] == key[:3]:
            fig, axes = self._figure[1], self._figure[2]
        else:
            dpi = 100.0
            fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi, facecolor="white")
            FigureCanvasAgg(fig)
            grid = fig.subplots(len(names), 1, squeeze=False)[:, 0]
            fig.subplots_adjust(left=0.19, right=0.97, top=0.99, bottom=0.045, hspace=0.6)
            axes = dict(zip(names, grid))
        lines = {}
        for name in names:
            ax = axes[name]
            ax.clear()
            self._limits[name] = self._wanted_limits(name, None if self._figure is None else self._limits.get(name))
            lines[name] = self._decorate(ax, name)
            xlim, ylim = self._limits[name]
            ax.set_xlim(*xlim)
            ax.set_ylim(*ylim)
        fig.canvas.draw()
        self._figure = (key, fig, axes, lines, fig.canvas.copy_from_bbox(fig.bbox))

    def _decorate(self, ax, name: str) -> list:
        """The labels, scales and legend of a panel; returns its (animated, empty) lines."""

        def line(**kw):
            artist, = ax.plot([], [], animated=True, **kw)
            return artist

        def time_axis():
            ax.set_xlabel(TIME_LABEL, labelpad=1)
            for t in self.marks:
                ax.axvline(t, color="0.55", lw=0.6, ls=":")
            ax.ticklabel_format(axis="x", style="plain", useOffset=False)

        if name == "phi":
            out = [line(color=CENTERS_COLOR, label="centres' box (paper)"), line(color=BULK_COLOR, label="bulk plateau")]
            ax.set_ylabel("packing fraction φ")
            time_axis()
        elif name == "energy":
            out = [line(color=ENERGY_COLOR, label="translational + rotational")]
            ax.set_yscale("log")
            ax.set_ylabel("E_kin / (N m g₀ d)")
            time_axis()
        elif name == "msd":
            shades = _shades(len(self.msd))
            out = [line(color=shades[k], marker=".", ms=2, label=f"t_w = {tw:g} s") for k, (tw, _, _) in enumerate(self.msd)]
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("lag τ [s]", labelpad=1)
            ax.set_ylabel("MSD ⟨Δr²⟩ / d²")
            if not self.msd:
                ax.text(0.5, 0.5, "the record's on-the-fly (r)MSD:\nonce shaking", ha="center", va="center",
                        transform=ax.transAxes, color="0.4")
        elif name == "profile":
            out = [line(color=BULK_COLOR, label="latest state")]
            if len(self.intruder):
                out.append(line(color=INTRUDER_COLOR, lw=0.8, ls="--", label="intruder's centre"))
            ax.set_xlabel("solid fraction φ(z)", labelpad=1)
            ax.set_ylabel("height z / d")
        elif name == "intruder":
            out = [line(color=INTRUDER_COLOR, label="intruder's centre"), line(color="0.45", ls="--", label="bed's top")]
            ax.set_ylabel("height z / d")
            time_axis()
        else:
            key = name.split(":", 1)[1]
            out = [line(color=USER_COLOR, label=key)]
            unit = self.units.get(key, "")
            ax.set_ylabel(f"{key} [{unit}]" if unit else key)
            time_axis()
        if out:
            ax.legend(handles=out, loc="upper left" if name == "msd" else "best", ncol=2 if name == "msd" else 1)
        return out


def _shades(n: int) -> list:
    """n blues, light (early waiting times) to dark (late), as the paper's figures."""
    from matplotlib import colormaps

    cmap = colormaps["Blues"]
    return [cmap(0.45 + 0.5 * k / max(1, n - 1)) for k in range(max(1, n))]
