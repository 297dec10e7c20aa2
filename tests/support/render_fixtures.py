"""Shared data of the render tests: a small known configuration and synthetic run directories."""

import os

import numpy as np

from taichigran.config import Config
from taichigran.render.scene import Scene

BOX = 1e-3  # container edge [m]
BACKGROUND = (1.0, 1.0, 1.0)

#: sphere centres [m], radii [m] and pure, well separated colours of the known configuration
KNOWN_POSITION = np.array([
    [0.25e-3, 0.30e-3, 0.25e-3],
    [0.75e-3, 0.30e-3, 0.25e-3],
    [0.25e-3, 0.70e-3, 0.75e-3],
    [0.75e-3, 0.70e-3, 0.75e-3],
    [0.50e-3, 0.50e-3, 0.50e-3],
])
KNOWN_RADIUS = np.array([0.10e-3, 0.12e-3, 0.09e-3, 0.11e-3, 0.08e-3])
KNOWN_COLOR = np.array([
    [0.90, 0.10, 0.10],
    [0.10, 0.80, 0.10],
    [0.15, 0.25, 0.95],
    [0.95, 0.85, 0.10],
    [0.85, 0.15, 0.85],
])


def known_scene() -> Scene:
    return Scene(KNOWN_POSITION, KNOWN_RADIUS, KNOWN_COLOR, (0.0, 0.0, 0.0), (BOX, BOX, BOX), background=BACKGROUND)


def write_trajectory(directory, n_frames=3, seed=0, amplitude=2e-5):
    """A run directory with a trajectory.h5 (the shared writer) of a small bed of 64 spheres on a
    4x4x4 lattice in a 1 mm box, shaken by ``amplitude`` [m]; returns (directory, positions (T,N,3))."""
    from taichigran.io.h5md import OBSERVABLE_UNITS, TrajectoryWriter

    rng = np.random.default_rng(seed)
    d = 0.2e-3
    g = (np.arange(4) + 0.5) * d + 0.1e-3
    lattice = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    n = len(lattice)
    radius = np.full(n, 0.45 * d)
    cfg = Config().replace({"particles.count": n, "particles.diameter": 0.9 * d, "box.size": [BOX, BOX, BOX]})
    os.makedirs(directory, exist_ok=True)
    positions = []
    with TrajectoryWriter(os.path.join(directory, "trajectory.h5"), radius=radius, mass=np.ones(n), config=cfg) as w:
        for k in range(n_frames):
            t = 1e-3 * k
            offset = amplitude * np.sin(2 * np.pi * 100.0 * t)
            pos = lattice + rng.normal(0.0, 2e-6, lattice.shape)
            pos[:, 2] += offset
            positions.append(pos)
            w.write_frame(1000 * k, t, position=pos, velocity=rng.normal(0, 1e-3, (n, 3)),
                          angular_velocity=rng.normal(0, 5.0, (n, 3)), orientation=np.tile([1.0, 0, 0, 0], (n, 1)),
                          box_edges=[BOX, BOX, BOX], box_offset=[0.0, 0.0, offset])
            values = {name: 0.0 for name in OBSERVABLE_UNITS}
            values["packing_fraction_centers"] = 0.55 + 0.01 * k
            w.write_observables(1000 * k, t, values)
    return directory, np.array(positions)
