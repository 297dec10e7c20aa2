"""The 2-D overlay: a colour-bar panel beside the 3-D view and a text label (time, phi) on it.

Drawn with matplotlib's Agg canvas (no display needed), then composited into the RGB image.
"""

from __future__ import annotations

import numpy as np

from ..model.packing import undefined_reason
from .colors import display_unit

DPI = 100.0
#: Height of the label strip at the top of the view, in font sizes.
LABEL_LINES = 2.3


def font_pixels(height: int) -> float:
    """Label font size [pixels] for an image ``height`` pixels tall."""
    return float(min(max(height / 40.0, 9.0), 30.0))


def panel_width(height: int) -> int:
    """Width [pixels] of the colour-bar panel for an image ``height`` pixels tall."""
    return int(round(7.0 * font_pixels(height)))


def _figure(width: int, height: int):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width / DPI, height / DPI), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def _rgba(fig) -> np.ndarray:
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[:, :, :4].astype(np.float32) / 255.0


def colorbar_panel(height: int, width: int, cmap: str, vmin: float, vmax: float, label: str, unit: str,
                   background=(1.0, 1.0, 1.0)) -> np.ndarray:
    """An (height, width, 3) uint8 panel with a vertical colour bar for [vmin, vmax] (SI ``unit``,
    shown in a readable multiple) titled ``label``."""
    import matplotlib
    from matplotlib.colorbar import ColorbarBase
    from matplotlib.colors import Normalize

    scale, shown = display_unit(unit, vmin, vmax)
    fig = _figure(width, height)
    fig.patch.set_facecolor(background)
    fs = font_pixels(height) * 72.0 / DPI
    bar_w = 1.3 * font_pixels(height) / width
    ax = fig.add_axes([0.12, 0.08, bar_w, 0.84])
    cb = ColorbarBase(ax, cmap=matplotlib.colormaps[cmap], norm=Normalize(vmin * scale, vmax * scale), orientation="vertical")
    cb.ax.tick_params(labelsize=fs * 0.9, length=fs * 0.3, pad=fs * 0.2)
    cb.outline.set_linewidth(0.6)
    text = f"{label} [{shown}]" if shown else label
    cb.set_label(text, fontsize=fs, labelpad=fs * 0.4)
    return np.round(_rgba(fig)[:, :, :3] * 255.0).astype(np.uint8)


def draw_label(image: np.ndarray, text: str, color=(0.1, 0.1, 0.12)) -> np.ndarray:
    """``image`` (H,W,3) uint8 with ``text`` written at its top-left corner (a copy)."""
    height, width = image.shape[:2]
    px = font_pixels(height)
    strip = int(round(px * (LABEL_LINES - 0.3)))
    fig = _figure(width, strip)
    fig.patch.set_alpha(0.0)
    fig.text(px * 0.6 / width, 0.5, text, fontsize=px * 72.0 / DPI, color=color, va="center", ha="left", family="DejaVu Sans")
    rgba = _rgba(fig)
    out = image.astype(np.float32) / 255.0
    top = int(round(px * 0.3))
    region = out[top:top + strip]
    a = rgba[: len(region), :, 3:4]
    region[:] = region * (1.0 - a) + rgba[: len(region), :, :3] * a
    return np.round(out * 255.0).astype(np.uint8)


def frame_label(time: float, packing_fraction: float, extra: str = "") -> str:
    """"t = 0.1234 s   φ = 0.6012 (centres' box)" (the paper's packing fraction; unknown values and
    undefined ones, :func:`taichigran.model.packing.undefined_reason`, left out)."""
    parts = []
    if np.isfinite(time):
        parts.append(f"t = {time:.4f} s")
    if undefined_reason("centers", packing_fraction) is None:
        parts.append(f"φ = {packing_fraction:.4f} (centres' box)")
    if extra:
        parts.append(extra)
    return "   ".join(parts)
