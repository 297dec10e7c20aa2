"""The container as a value: an axis-aligned box given by its lower and upper corners [m].

The one box convention of the numpy side (analysis, I/O, runs). The others it converts from and to:
H5MD's ``edges``/``offset`` (edge lengths and lower corner, :meth:`Box.from_h5md`,
:attr:`Box.edges`), LAMMPS's (3, 2) ``[[xlo, xhi], [ylo, yhi], [zlo, zhi]]`` bounds
(:meth:`Box.from_bounds`, :meth:`Box.bounds`) and the engine's ``Simulation.container_bounds()``
pair (``Box(*sim.container_bounds())``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Box:
    """lower, upper: the corners [m], shape (3,) for one box or (T, 3) for the boxes of T frames
    (``box[i]`` is the box of frame i)."""

    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self):
        lower = np.asarray(self.lower, dtype=np.float64)
        upper = np.asarray(self.upper, dtype=np.float64)
        if lower.shape != upper.shape or lower.ndim not in (1, 2) or lower.shape[-1] != 3:
            raise ValueError(f"box corners must both have shape (3,) or (T, 3), got {lower.shape} and {upper.shape}")
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)

    @classmethod
    def from_h5md(cls, edges, offset) -> "Box":
        """From H5MD's edge lengths and lower corner (``/particles/all/box/edges``, ``offset``)."""
        offset = np.asarray(offset, dtype=np.float64)
        return cls(offset, offset + np.asarray(edges, dtype=np.float64))

    @classmethod
    def from_bounds(cls, bounds) -> "Box":
        """From LAMMPS-style bounds (3, 2) (or (T, 3, 2)): [[xlo, xhi], [ylo, yhi], [zlo, zhi]]."""
        b = np.asarray(bounds, dtype=np.float64)
        return cls(b[..., 0], b[..., 1])

    @property
    def edges(self) -> np.ndarray:
        """Edge lengths upper - lower [m] (H5MD ``edges``)."""
        return self.upper - self.lower

    def bounds(self) -> np.ndarray:
        """LAMMPS-style bounds (3, 2) (or (T, 3, 2)) [m]."""
        return np.stack([self.lower, self.upper], axis=-1)

    def __len__(self) -> int:
        if self.lower.ndim == 1:
            raise TypeError("a single box has no length")
        return self.lower.shape[0]

    def __getitem__(self, i) -> "Box":
        if self.lower.ndim == 1:
            raise TypeError("a single box cannot be indexed")
        return Box(self.lower[i], self.upper[i])
