"""A small taichigran trajectory written with TrajectoryWriter directly (numpy only, no run): the
input of the export and MDAnalysis tests."""

from __future__ import annotations

import math

import numpy as np

from taichigran.config import Config
from taichigran.io.h5md import TrajectoryWriter

AMPLITUDE, FREQUENCY = 3e-5, 100.0  # [m], [Hz]
TIMES = (0.0, 1.3e-3, 2.1e-3, 4.4e-3)  # [s], not evenly spaced


def shaken_trajectory(path, n: int = 30, seed: int = 5) -> dict:
    """Write ``path`` (an H5MD trajectory of ``n`` spheres, 4 frames at :data:`TIMES`, the
    container at w(t) = A sin(2 pi f t)) and return what it holds: cfg, radius, mass (N,),
    and per frame (T,...) arrays step, time, position, velocity, angular_velocity,
    orientation, box_edges, box_offset."""
    rng = np.random.default_rng(seed)
    L = np.array([6e-4, 5e-4, 8e-4])
    cfg = Config().replace({"particles.count": n, "box.size": L.tolist(), "shaking.amplitude": AMPLITUDE,
                            "shaking.frequency": FREQUENCY})
    radius = rng.uniform(4e-5, 6e-5, n)
    mass = 1050.0 * 4.0 / 3.0 * math.pi * radius**3
    t = np.asarray(TIMES)
    frames = len(t)
    w = AMPLITUDE * np.sin(2 * math.pi * FREQUENCY * t)
    box_offset = np.stack([np.zeros(frames), np.zeros(frames), w], axis=1)
    position = rng.uniform(radius[None, :, None], L - radius[None, :, None], (frames, n, 3)) + box_offset[:, None, :]
    q = rng.normal(size=(frames, n, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    data = dict(
        cfg=cfg, radius=radius, mass=mass, step=np.round(t / 1e-7).astype(np.int64), time=t, position=position,
        velocity=rng.normal(0, 0.05, (frames, n, 3)), angular_velocity=rng.normal(0, 300.0, (frames, n, 3)),
        orientation=q, box_edges=np.tile(L, (frames, 1)), box_offset=box_offset,
    )
    with TrajectoryWriter(path, radius=radius, mass=mass, config=cfg) as tw:
        for k in range(frames):
            tw.write_frame(int(data["step"][k]), float(t[k]), **{key: data[key][k] for key in (
                "position", "velocity", "angular_velocity", "orientation", "box_edges", "box_offset")})
    return data
