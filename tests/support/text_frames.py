"""Random frames (the dicts of taichigran.io.dump.write_dump) for the text-format tests."""

import numpy as np


def random_frames(n=25, count=3, seed=3):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        out.append(dict(
            step=1000 * k,
            time=k * 1e-4 + 1e-9 / 3,
            box=np.array([[0.0, 1e-3], [-2e-5, 1e-3 + 2e-5], [np.pi * 1e-6, 2e-3]]),
            position=rng.uniform(0, 1e-3, size=(n, 3)),
            radius=rng.uniform(5e-5, 8e-5, size=n),
            velocity=rng.normal(size=(n, 3)) / 7,
            angular_velocity=rng.normal(size=(n, 3)) * 1e3,
        ))
    return out
