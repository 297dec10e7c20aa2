"""A small polydisperse frictional packing in the shaken box, shared by the LAMMPS / numpy
reference / engine agreement tests.

60 spheres (d = 140 um +- 20 %, uniform) deposited one by one at random (x, y) onto the floor or
the spheres below them (ballistic deposition) in a 4 d x 4 d base, each sunk into its support by
a small overlap (0.3 um, release speed ~0.05 m/s), some pressed into the side walls, the top wall
just touching the highest sphere. Random velocities ~0.05 m/s and angular velocities ~300 1/s,
gravity on, the container shaken with A = 3e-5 m at 100 Hz: within a few hundred steps of
1e-7 s, contacts load, slide (pair xmu = 0.1), open and close, and the walls move.
"""

from __future__ import annotations

import math

import numpy as np

from taichigran.config import Config

OVERLAP = 0.3e-6  # [m] initial overlap of a deposited sphere with its support
VELOCITY = 0.01  # [m/s] r.m.s. velocity component
ANGULAR_VELOCITY = 100.0  # [1/s] r.m.s. angular velocity component
COMPRESSION = 300.0  # [1/s] rate of the converging velocity field -c (x - (L/2, L/2, 0))
WALL_FRACTION = 0.3  # probability per side axis that a sphere is placed against a wall


def _deposit(radius: np.ndarray, L: float, rng) -> np.ndarray:
    n = len(radius)
    x = np.zeros((n, 3))
    for i, r in enumerate(radius):
        xy = rng.uniform(r - OVERLAP, L - r + OVERLAP, size=2)
        for k in range(2):  # about half the spheres pressed into a side wall
            u = rng.uniform()
            if u < WALL_FRACTION / 2:
                xy[k] = r - OVERLAP
            elif u < WALL_FRACTION:
                xy[k] = L - r + OVERLAP
        z = r - OVERLAP  # on the floor
        if i:
            dxy = np.hypot(*(x[:i, :2] - xy).T)
            rs = radius[:i] + r
            hit = dxy < rs
            if hit.any():
                z = max(z, float((x[:i, 2][hit] + np.sqrt(rs[hit] ** 2 - dxy[hit] ** 2)).max()) - OVERLAP)
        x[i] = (xy[0], xy[1], z)
    return x


def small_box(*, phase: float = 0.0, shaking_time: float = 0.0, pair_xmu: float = 0.1, wall_xmu: float = 0.0,
              dampflag: int = 1, dt: float = 1e-7, n: int = 60, seed: int = 7) -> tuple[Config, dict]:
    """(Config, state): state has position, velocity, angular_velocity (N,3), radius, mass (N,) and
    shaking_time [s]; the packing sits in the container at its offset w(shaking_time)."""
    rng = np.random.default_rng(seed)
    d, poly, density = 140e-6, 0.2, 1600.0
    L = 4 * d
    radius = 0.5 * d * (1 + poly * rng.uniform(-1, 1, size=n))
    position = _deposit(radius, L, rng)
    Lz = float((position[:, 2] + radius).max()) - OVERLAP
    cfg = Config().replace({
        "particles.count": n,
        "particles.diameter": d,
        "particles.density": density,
        "particles.polydispersity": poly,
        "box.size": [L, L, Lz],
        "contact.xmu": pair_xmu,
        "wall.xmu": wall_xmu,
        "shaking.amplitude": 3e-5,
        "shaking.frequency": 100.0,
        "shaking.phase": phase,
        "contact.dampflag": dampflag,
        "run.dt": dt,
    })
    offset = cfg.shaking.amplitude * math.sin(2 * math.pi * cfg.shaking.frequency * shaking_time + phase)
    position[:, 2] += offset
    state = dict(
        position=position,
        velocity=rng.normal(scale=VELOCITY, size=(n, 3)) - COMPRESSION * (position - [L / 2, L / 2, 0.0]),
        angular_velocity=rng.normal(scale=ANGULAR_VELOCITY, size=(n, 3)),
        radius=radius,
        mass=density * (4.0 * math.pi / 3.0) * radius**3,
        shaking_time=shaking_time,
    )
    return cfg, state
