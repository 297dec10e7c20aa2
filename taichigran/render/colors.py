"""Per-particle colour values (height, speed, spin, omega_y, displacement, coordination) and colour maps.

Values are computed in SI units from a :class:`~taichigran.render.frames.Frame`; the colour bar
shows them in a readable unit (mm, um, mm/s) chosen from the range.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class ColorMode:
    """label: colour-bar title; unit: SI unit of the values; cmap: matplotlib colour map (none
    starts at black, so that zero values stay visible as shaded spheres);
    symmetric: the range is [-m, m] (signed quantities); needs: the frame field it reads."""

    label: str
    unit: str
    cmap: str
    symmetric: bool = False
    needs: str = "position"


COLOR_MODES = {
    "height": ColorMode("height above floor", "m", "viridis"),
    "speed": ColorMode("speed in container frame", "m/s", "plasma", needs="velocity"),
    "spin": ColorMode("spin |ω|", "rad/s", "cividis", needs="angular_velocity"),
    "omega_y": ColorMode("ω_y", "rad/s", "coolwarm", symmetric=True, needs="angular_velocity"),
    "displacement": ColorMode("displacement from first frame", "m", "YlOrRd"),
    "coordination": ColorMode("neighbours within 1.02 (r_i + r_j)", "", "turbo"),
}

#: Range of the coordination colour scale (contacts per sphere).
COORDINATION_RANGE = (0.0, 12.0)


def check_mode(mode: str) -> ColorMode:
    """The :class:`ColorMode` named ``mode``; InputError for an unknown name."""
    if mode not in COLOR_MODES:
        raise InputError(f"unknown colour mode '{mode}': use one of {', '.join(COLOR_MODES)}")
    return COLOR_MODES[mode]


def color_values(mode: str, frame, reference=None) -> np.ndarray:
    """Per-particle values (N,) in SI units for colour mode ``mode``.

    frame: a Frame (position (N,3) [m], velocity, angular_velocity, radius, box,
    container_velocity); reference: the Frame displacements are measured from (``displacement``),
    its container offset subtracted so that the container's shaking does not count.
    """
    spec = check_mode(mode)
    data = getattr(frame, spec.needs)
    if data is None:
        raise InputError(f"colour mode '{mode}' needs the particles' {spec.needs.replace('_', ' ')}, which this trajectory lacks")
    if mode == "height":
        return frame.position[:, 2] - frame.box.lower[2]
    if mode == "speed":
        v = np.array(frame.velocity, float)
        v[:, 2] -= frame.container_velocity
        return np.linalg.norm(v, axis=1)
    if mode == "spin":
        return np.linalg.norm(frame.angular_velocity, axis=1)
    if mode == "omega_y":
        return np.asarray(frame.angular_velocity[:, 1], float)
    if mode == "displacement":
        ref = reference if reference is not None else frame
        d = frame.position - ref.position
        d -= np.asarray(frame.box.lower, float) - np.asarray(ref.box.lower, float)  # u(t): along x for horizontal shaking
        return np.linalg.norm(d, axis=1)
    return coordination(frame.position, frame.radius).astype(float)


def coordination(position: np.ndarray, radius: np.ndarray, tolerance: float = 1.02) -> np.ndarray:
    """Number of neighbours j of each sphere i with |x_i - x_j| < tolerance (r_i + r_j).

    position: (N,3) [m]; radius: (N,) [m]. A cell grid of edge 2 tolerance max(r) in numpy:
    each sphere is compared with the spheres of the 27 cells around its own. Returns (N,) int.
    """
    position = np.asarray(position, float)
    radius = np.asarray(radius, float)
    n = len(position)
    counts = np.zeros(n, np.int64)
    if n < 2:
        return counts
    cell = 2.0 * tolerance * float(radius.max())
    origin = position.min(axis=0)
    ijk = np.floor((position - origin) / cell).astype(np.int64)
    dims = ijk.max(axis=0) + 3  # one empty layer on each side: neighbour cells never wrap
    ijk += 1
    key = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    n_cells = int(dims.prod())
    start = np.searchsorted(sorted_key, np.arange(n_cells), side="left")
    occupancy = np.searchsorted(sorted_key, np.arange(n_cells), side="right") - start
    max_occupancy = int(occupancy.max())
    idx = np.arange(n)
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                neighbour_cell = key + (dx * dims[1] + dy) * dims[2] + dz
                first, count = start[neighbour_cell], occupancy[neighbour_cell]
                for k in range(max_occupancy):
                    has = k < count
                    if not has.any():
                        break
                    i = idx[has]
                    j = order[first[has] + k]
                    cutoff = tolerance * (radius[i] + radius[j])
                    d2 = np.sum((position[i] - position[j]) ** 2, axis=1)
                    counts[i] += (d2 < cutoff * cutoff) & (i != j)
    return counts


def value_range(mode: str, values) -> tuple[float, float]:
    """A colour range (vmin, vmax) covering the value arrays ``values`` (one or several (N,)):
    [min, max] for height, [0, 99th percentile] for magnitudes, [-m, m] with m the 99th
    percentile of |value| for signed modes, and :data:`COORDINATION_RANGE` for coordination."""
    spec = check_mode(mode)
    if mode == "coordination":
        return COORDINATION_RANGE
    v = np.concatenate([np.ravel(a) for a in values]) if isinstance(values, (list, tuple)) else np.ravel(values)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return (0.0, 1.0)
    if spec.symmetric:
        m = float(np.percentile(np.abs(v), 99))
        m = m if m > 0 else 1.0
        return (-m, m)
    if mode == "height":
        lo, hi = float(v.min()), float(v.max())
    else:
        lo, hi = 0.0, float(np.percentile(v, 99))
    if hi <= lo:
        hi = lo + (abs(lo) if lo != 0 else 1.0)
    return (lo, hi)


def colormap(name: str, values: np.ndarray, vmin: float, vmax: float) -> np.ndarray:
    """RGB (N,3) in [0,1] of ``values`` (N,) through matplotlib colour map ``name`` on [vmin, vmax]."""
    import matplotlib

    try:
        cmap = matplotlib.colormaps[name]
    except KeyError:
        raise InputError(f"unknown colour map '{name}'") from None
    t = (np.asarray(values, float) - vmin) / (vmax - vmin if vmax != vmin else 1.0)
    return np.asarray(cmap(np.clip(t, 0.0, 1.0)))[:, :3]


def display_unit(unit: str, vmin: float, vmax: float) -> tuple[float, str]:
    """(scale, unit label) to show values of SI ``unit`` spanning [vmin, vmax] readably."""
    m = max(abs(vmin), abs(vmax))
    prefixes = {"m": [(1.0, "m"), (1e3, "mm"), (1e6, "µm")], "m/s": [(1.0, "m/s"), (1e3, "mm/s"), (1e6, "µm/s")]}
    if unit not in prefixes:
        return 1.0, unit
    for scale, name in prefixes[unit]:
        if m * scale >= 1.0:
            return scale, name
    return prefixes[unit][-1]
