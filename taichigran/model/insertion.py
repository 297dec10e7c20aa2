"""Particle sizes and random placement (numpy, seeded, deterministic): random sequential
insertion without overlap, or uniform centres with overlaps relaxed away (:func:`relax_overlaps`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from .spheres import sphere_volume

if TYPE_CHECKING:  # model/ is below config/: the type only, for the reader
    from ..config import Config

INSERTION_FRACTION = 0.2  # solid fraction of the automatic insertion region


def draw_radii(cfg: Config, rng: np.random.Generator) -> np.ndarray:
    """Radii [m] (N,) from particles.diameter, .polydispersity and .distribution."""
    p = cfg.particles
    n = p.count
    if p.polydispersity == 0:
        return np.full(n, 0.5 * p.diameter)
    if p.distribution == "uniform":
        scale = 1.0 + p.polydispersity * rng.uniform(-1.0, 1.0, n)
    else:  # gaussian, truncated at 2.5 sigma
        scale = 1.0 + p.polydispersity * rng.standard_normal(n)
        bad = np.abs(scale - 1.0) > 2.5 * p.polydispersity
        while bad.any():
            scale[bad] = 1.0 + p.polydispersity * rng.standard_normal(int(bad.sum()))
            bad = np.abs(scale - 1.0) > 2.5 * p.polydispersity
    return 0.5 * p.diameter * scale


def insertion_height(cfg: Config, radii: np.ndarray) -> float:
    """Height [m] of the insertion region: the box, or taller so that the particles occupy at
    most INSERTION_FRACTION of it (random sequential addition jams near 0.38); the box itself
    for settle.placement = "overlapping"."""
    return region_height(cfg, float(np.sum(sphere_volume(radii))), float(radii.max()))


def region_height(cfg: Config, solid: float, r_max: float) -> float:
    """:func:`insertion_height` for spheres of volume ``solid`` [m^3] in all, the largest of
    radius ``r_max`` [m] (the plan's and the validation's estimate, without the drawn radii)."""
    if cfg.settle.placement == "overlapping":
        return cfg.box.size[2]
    if cfg.box.insertion_height > 0:
        return cfg.box.insertion_height
    lx, ly, lz = cfg.box.size
    return max(lz, solid / (INSERTION_FRACTION * lx * ly) + 2 * r_max)


def random_positions(radii: np.ndarray, lo, hi, rng: np.random.Generator, max_attempts: int = 2000) -> np.ndarray:
    """Centres (N,3) [m] of non-overlapping spheres placed at random in the box [lo, hi]
    (random sequential addition on a hash grid), sorted into z-layer/y/x cell order so that
    neighbours are near each other in memory. Raises InputError if they do not fit."""
    n = len(radii)
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    cell = 2.0 * radii.max()
    dims = np.maximum(1, np.floor((hi - lo) / cell)).astype(int)
    grid: dict[tuple, list] = {}
    pos = np.empty((n, 3))
    order = np.argsort(-radii, kind="stable")  # large ones first
    attempts = 0
    for idx in order:
        r = radii[idx]
        span = hi - lo - 2 * r
        if np.any(span < 0):
            raise InputError(f"a particle of radius {r:g} m does not fit in the insertion region")
        for _ in range(max_attempts):
            attempts += 1
            x = lo + r + span * rng.random(3)
            c = np.minimum(dims - 1, ((x - lo) / cell).astype(int))
            ok = True
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    for dz in (-1, 0, 1):
                        for j in grid.get((c[0] + dx, c[1] + dy, c[2] + dz), ()):
                            d = pos[j] - x
                            if d @ d < (r + radii[j]) ** 2:
                                ok = False
                                break
                        if not ok:
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if ok:
                pos[idx] = x
                grid.setdefault((c[0], c[1], c[2]), []).append(idx)
                break
        else:
            raise InputError(
                f"could not insert {n} particles without overlap in a region of "
                f"{hi - lo} m (placed {sum(len(v) for v in grid.values())}); use a taller box.insertion_height"
            )
    return pos


def spatial_order(pos: np.ndarray, cell: float) -> np.ndarray:
    """Permutation sorting positions by (z, y, x) cell."""
    c = np.floor((pos - pos.min(axis=0)) / cell).astype(np.int64)
    return np.lexsort((c[:, 0], c[:, 1], c[:, 2]))


#: the largest overlap [fraction of the smallest diameter] :func:`relax_overlaps` leaves
RELAXED_OVERLAP = 1e-3


def uniform_positions(radii: np.ndarray, lo, hi, rng: np.random.Generator) -> np.ndarray:
    """Centres (N,3) [m] drawn uniformly in the box [lo, hi] shrunk by each radius (overlaps allowed)."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    span = hi - lo - 2 * radii[:, None]
    if np.any(span < 0):
        raise InputError(f"a particle of radius {radii.max():g} m does not fit in the box")
    return lo + radii[:, None] + span * rng.random((len(radii), 3))


def overlapping_pairs(pos: np.ndarray, radii: np.ndarray, reach: float = 0.0):
    """The pairs i < j whose surfaces are closer than ``reach`` [m] (0: the overlapping ones):
    (i (P,), j (P,), unit normal n_ij (P,3) from j to i, overlap r_i + r_j - |x_i - x_j| (P,) [m],
    > -reach), found on a cell grid of edge 2 max(r) + reach."""
    n = len(radii)
    cell = 2.0 * radii.max() + reach
    c = np.floor((pos - pos.min(axis=0)) / cell).astype(np.int64) + 1
    dims = c.max(axis=0) + 2
    key = (c[:, 2] * dims[1] + c[:, 1]) * dims[0] + c[:, 0]
    order = np.argsort(key, kind="stable")
    sorted_keys = key[order]
    pi, pj = [], []
    for dz in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                nk = key + (dz * dims[1] + dy) * dims[0] + dx
                start = np.searchsorted(sorted_keys, nk, "left")
                count = np.searchsorted(sorted_keys, nk, "right") - start
                total = int(count.sum())
                if total == 0:
                    continue
                i = np.repeat(np.arange(n), count)
                within = np.arange(total) - np.repeat(np.cumsum(count) - count, count)
                j = order[np.repeat(start, count) + within]
                keep = i < j
                pi.append(i[keep])
                pj.append(j[keep])
    i = np.concatenate(pi) if pi else np.zeros(0, np.int64)
    j = np.concatenate(pj) if pj else np.zeros(0, np.int64)
    normal, overlap = _pair_geometry(pos, radii, i, j)
    near = overlap > -reach
    return i[near], j[near], normal[near], overlap[near]


def _pair_geometry(pos, radii, i, j):
    """Unit normals (P,3) from j to i and overlaps (P,) [m] of the pairs (i, j)."""
    d = pos[i] - pos[j]
    dist = np.sqrt(np.sum(d * d, axis=1))
    return d / np.maximum(dist, 1e-300)[:, None], radii[i] + radii[j] - dist


def relax_overlaps(pos: np.ndarray, radii: np.ndarray, lo, hi, tolerance: float = RELAXED_OVERLAP,
                   max_iterations: int = 10000) -> tuple[np.ndarray, int]:
    """Remove the overlaps of spheres (centres (N,3) [m], radii (N,) [m]) in the box [lo, hi] by
    steepest descent on the overlap energy E = sum_pairs delta_ij^2 / 2 + sum_walls delta_iw^2 / 2:
    each step moves the two spheres of every overlapping pair apart along its normal by a quarter
    of its overlap each (an isolated overlap halves per step), and a sphere out of a wall by its
    whole overlap, until the largest overlap is below ``tolerance`` times the smallest diameter
    (LAMMPS users relax such a start with ``minimize`` on a soft pair style or ``fix
    nve/limit``). The candidate pairs are those within a margin of 0.2 d_min, found again when a
    sphere has moved half the margin. Returns (relaxed centres (N,3), iterations). Raises
    InputError when it does not converge (a packing too dense to relax: above random close
    packing)."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    x = np.array(pos, dtype=float)
    n = len(radii)
    d_min = 2.0 * float(radii.min())
    limit, margin = tolerance * d_min, 0.2 * d_min
    r = radii[:, None]
    built, i, j = None, None, None
    worst = float("inf")
    for it in range(max_iterations):
        if built is None or np.max(np.sum((x - built) ** 2, axis=1)) > (margin / 2) ** 2:
            i, j, _, _ = overlapping_pairs(x, radii, reach=margin)
            built = x.copy()
        normal, overlap = _pair_geometry(x, radii, i, j)
        below, above = np.maximum(lo + r - x, 0.0), np.maximum(x + r - hi, 0.0)
        worst = max(float(overlap.max(initial=0.0)), float(below.max(initial=0.0)), float(above.max(initial=0.0)))
        if worst <= limit:
            return x, it
        push = 0.25 * np.maximum(overlap, 0.0)[:, None] * normal
        step = np.stack([np.bincount(i, push[:, k], n) - np.bincount(j, push[:, k], n) for k in range(3)], axis=1)
        x += step + below - above
    raise InputError(f"the overlapping placement did not relax in {max_iterations} steps (largest overlap "
                     f"{worst:.3g} m): the spheres fill too much of the box for a loose start")
