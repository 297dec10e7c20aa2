"""The look shared by the figures: rcParams, figure sizes, colours, guide lines, saving.

Conventions: successive waiting times light (early) to dark (late) in one colour family per
ensemble (the paper's order: A = 3e-5 blue, 2e-5 green, 1e-5 orange); grey guide lines ~dt and
~dt^2; figures are headless ``matplotlib.figure.Figure`` objects (Agg canvas; pyplot is never
imported), written as ``STEM.png`` (300 dpi) and ``STEM.pdf``.
"""

from __future__ import annotations

import contextlib
import os

import numpy as np

from ..io.files import written

# colour families per ensemble, in the paper's order (A = 3e-5 blue, 2e-5 green, 1e-5 orange)
FAMILIES = ("Blues", "Greens", "Oranges", "Purples", "Reds", "Greys")
FAMILY_COLORS = ("tab:blue", "tab:green", "tab:orange", "tab:purple", "tab:red", "0.3")

STYLE = {
    "font.size": 8,
    "axes.labelsize": 9,
    "axes.titlesize": 9,
    "legend.fontsize": 7,
    "legend.frameon": False,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "xtick.direction": "in",
    "ytick.direction": "in",
    "xtick.top": True,
    "ytick.right": True,
    "xtick.minor.visible": True,
    "ytick.minor.visible": True,
    "lines.linewidth": 1.2,
    "axes.linewidth": 0.8,
    "savefig.dpi": 300,
    "pdf.fonttype": 42,
    "ps.fonttype": 42,
    "mathtext.fontset": "dejavusans",
}

SINGLE = 3.4  # inches, one journal column
DOUBLE = 7.0


@contextlib.contextmanager
def style():
    """The figures' rcParams (matplotlib.rc_context)."""
    import matplotlib

    with matplotlib.rc_context(STYLE):
        yield


def new_figure(width=SINGLE, height=2.6, **kwargs):
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained", **kwargs)


def save(fig, stem: str) -> list:
    """Write STEM.png and STEM.pdf (each whole or not at all); returns the two paths."""
    import logging

    os.makedirs(os.path.dirname(os.path.abspath(stem)), exist_ok=True)
    paths = []
    # fontTools (PDF font subsetting) logs harmless warnings about the fonts' timestamps
    font_log = logging.getLogger("fontTools")
    level = font_log.level
    font_log.setLevel(logging.ERROR)
    try:
        for ext in ("png", "pdf"):
            path = f"{stem}.{ext}"
            with written(path) as tmp:  # a full disk: a WriteError naming the file, no partial figure
                fig.savefig(tmp, format=ext, dpi=300 if ext == "png" else None,
                            metadata={"Software": "taichigran"} if ext == "png" else None)
            paths.append(path)
    finally:
        font_log.setLevel(level)
    return paths


def waiting_time_colors(n: int, family: str = "Blues"):
    """``n`` colours light (early) to dark (late) from a sequential colormap."""
    import matplotlib

    cmap = matplotlib.colormaps[family]
    if n <= 1:
        return [cmap(0.8)]
    return [cmap(v) for v in np.linspace(0.35, 0.95, n)]


def family(index: int) -> tuple:
    """(sequential colormap name, solid colour) of ensemble ``index``."""
    return FAMILIES[index % len(FAMILIES)], FAMILY_COLORS[index % len(FAMILY_COLORS)]


LEGEND_CHARS = 45  # labels longer than this get a smaller font, so that the legend fits its axes


def legend(ax, **kwargs):
    """The legend of the labelled artists on ``ax``, None when it has none (matplotlib would
    warn); long labels (ensembles told apart by their config values) in a smaller font."""
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return None
    longest = max(len(label) for label in labels)
    if "fontsize" not in kwargs and longest > LEGEND_CHARS:
        kwargs["fontsize"] = max(4.0, 7.0 * LEGEND_CHARS / longest)
    return ax.legend(**kwargs)


def positive(x, y):
    """The points of (x, y) with both finite and positive (for log axes)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    return x[ok], y[ok]


def add_guides(ax, lags, curves, powers=(1, 2)):
    """Grey guide lines ~dt^2 (early lags) and ~dt (late lags), a factor 4 below the lowest of
    ``curves`` (a list of (L,) arrays on ``lags``) at their start, so that they sit by the data."""
    lags = np.asarray(lags, float)
    rows = [np.asarray(c, float) for c in curves if np.shape(c) == lags.shape]
    rows = [c for c in rows if np.sum(np.isfinite(c) & (c > 0) & (lags > 0)) >= 2]
    if not rows:
        return
    def low(logx):
        vals = []
        for c in rows:
            ok = np.isfinite(c) & (c > 0) & (lags > 0)
            lx, ly = np.log10(lags[ok]), np.log10(c[ok])
            if lx[0] <= logx <= lx[-1]:
                vals.append(np.interp(logx, lx, ly))
        return min(vals) if vals else None
    ok_all = np.concatenate([np.log10(lags[np.isfinite(c) & (c > 0) & (lags > 0)]) for c in rows])
    lo, hi = ok_all.min(), ok_all.max()
    span = hi - lo
    if span <= 0:
        return
    seg = min(1.0, 0.3 * span)
    styles = {1: ("-.", r"$\propto \Delta t$"), 2: (":", r"$\propto \Delta t^2$")}
    for p in powers:
        a = lo + 0.05 * span if p == 2 else hi - 0.05 * span - seg
        # the guide must stay below the data over its whole segment
        ys = [low(a + f * seg) for f in np.linspace(0, 1, 6)]
        ys = [(y - p * f * seg) for y, f in zip(ys, np.linspace(0, 1, 6)) if y is not None]
        if not ys:
            continue
        ya = min(ys) - np.log10(4.0)
        ts = 10 ** np.array([a, a + seg])
        ax.loglog(ts, 10**ya * (ts / ts[0]) ** p, color="0.45", ls=styles[p][0], lw=1.0, label=styles[p][1])


def draw_field_panel(ax, field, kind: str, length_unit: float = 1e-3, cax_fig=None):
    """Draw one field panel of a computed :class:`~taichigran.analysis.fields.VelocityField`."""
    import matplotlib

    xe = np.asarray(field.x_edges) / length_unit
    ze = np.asarray(field.z_edges) / length_unit
    xc, zc = 0.5 * (xe[1:] + xe[:-1]), 0.5 * (ze[1:] + ze[:-1])
    X, Z = np.meshgrid(xc, zc)
    unit = {1e-3: "mm", 1e-6: r"$\mu$m", 1.0: "m"}.get(length_unit, f"{length_unit:g} m")
    mappable = None
    if kind in ("velocity", "angular"):
        vec = field.velocity_xz if kind == "velocity" else field.angular_velocity_xz
        mag = np.linalg.norm(vec, axis=-1)
        finite = mag[np.isfinite(mag)]
        # robust scales: a few extreme bins (wall contacts) must not flatten the rest
        top = float(np.percentile(finite, 98)) if finite.size else 1.0
        top = top if top > 0 else (float(finite.max()) if finite.size and finite.max() > 0 else 1.0)
        mappable = ax.pcolormesh(xe, ze, mag, cmap="magma_r", vmin=0, vmax=top, shading="flat", rasterized=True)
        ok = np.isfinite(mag) & (mag > 0)
        if ok.any():
            ref = float(np.percentile(mag[ok], 90)) or top
            length = np.minimum(mag / ref, 1.6)  # arrow length in bin widths, capped
            u = np.where(ok, vec[..., 0] / np.where(ok, mag, 1.0) * length, 0.0)
            w = np.where(ok, vec[..., 1] / np.where(ok, mag, 1.0) * length, 0.0)
            ax.quiver(X[ok], Z[ok], u[ok], w[ok], angles="xy", scale_units="xy",
                      scale=1.0 / (0.9 * (xe[1] - xe[0])), width=0.005, color="k", pivot="mid")
        if kind == "velocity":
            label = (r"$|\mathbf{v} - \langle\mathbf{v}\rangle(t)|$ [m s$^{-1}$]" if field.subtract == "affine"
                     else r"$|\mathbf{v} - w'(t)\hat{z}|$ [m s$^{-1}$]")
        else:
            label = r"$|(\omega_x, \omega_z)|$ [s$^{-1}$]"
    elif kind == "omega_y":
        wy = field.angular_velocity_y
        lim = float(np.percentile(np.abs(wy[np.isfinite(wy)]), 98)) if np.any(np.isfinite(wy)) else 1.0
        lim = lim if lim > 0 else 1.0
        mappable = ax.pcolormesh(xe, ze, wy, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="flat", rasterized=True)
        label = r"$\omega_y$ [s$^{-1}$]"
    else:
        raise ValueError(f"unknown field kind {kind!r}")
    ax.set_aspect("equal")
    ax.set_xlim(xe[0], xe[-1])
    ax.set_ylim(ze[0], ze[-1])
    ax.set_xlabel(f"$x$ [{unit}]")
    ax.set_ylabel(f"$z$ [{unit}]")
    ax.minorticks_off()
    fmt = matplotlib.ticker.ScalarFormatter(useMathText=True)
    fmt.set_powerlimits((-2, 3))
    ax.figure.colorbar(mappable, ax=ax, label=label, shrink=0.9, pad=0.02, format=fmt, extend="max" if kind != "omega_y" else "both")
