"""Small configurations of the paper's material for the engine tests."""

import math

from taichigran.config import Config


def small_config(**overrides) -> Config:
    """A Config with the paper's contact law in a 1 mm box; overrides as dotted keys."""
    base = {"particles.count": 2, "box.size": [1e-3, 1e-3, 1e-3], "run.dt": 1e-7}
    base.update(overrides)
    return Config().replace(base)


def sphere_mass(cfg: Config, radius: float) -> float:
    """m = rho 4/3 pi r^3 [kg]."""
    return cfg.particles.density * 4.0 / 3.0 * math.pi * radius**3
