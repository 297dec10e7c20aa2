"""The volume and mass of a sphere, the one copy of each formula (numpy arrays or floats)."""

from __future__ import annotations

import math

import numpy as np


def sphere_volume(radius) -> np.ndarray:
    """4/3 pi r^3 [m^3] of each radius [m] (a float array of the radii's shape)."""
    return 4.0 / 3.0 * np.pi * np.asarray(radius, dtype=float) ** 3


def sphere_mass(radius, density: float):
    """density 4/3 pi r^3 [kg] of each radius [m] (density [kg/m^3]): an array for an array of
    radii, a float for one. The product is taken in this order, left to right, as the engine has
    always computed its masses (another order can round the last bit differently)."""
    return density * 4.0 / 3.0 * math.pi * radius**3
