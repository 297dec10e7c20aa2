"""Particle sizes and random non-overlapping insertion (numpy, seeded, deterministic)."""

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
    most INSERTION_FRACTION of it (random sequential addition jams near 0.38)."""
    if cfg.box.insertion_height > 0:
        return cfg.box.insertion_height
    lx, ly, lz = cfg.box.size
    solid = float(np.sum(sphere_volume(radii)))
    return max(lz, solid / (INSERTION_FRACTION * lx * ly) + 2 * radii.max())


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
