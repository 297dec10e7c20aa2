"""What the sandbox does to the set of spheres: pour more, put in an intruder, remove a region.

Plain numpy on a :class:`Spheres` (the per-particle arrays in id order, in the container's
frame: positions relative to its lower corner, velocities relative to its velocity). The
sandbox builds a new Simulation from the result (:meth:`taichigran.sandbox.lab.Lab.edit`); the
functions here only decide where spheres go and which go away.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError
from ..model import insertion

#: the gap [in sphere diameters] between the bed's top and the poured layer or a dropped intruder
GAP = 0.25


@dataclass(frozen=True)
class Spheres:
    """position (N,3) [m] in the container frame, velocity (N,3) [m/s] relative to the container,
    angular_velocity (N,3) [rad/s], orientation (N,4) quaternions, radius (N,) [m]."""

    position: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    orientation: np.ndarray
    radius: np.ndarray

    @classmethod
    def from_state(cls, state: dict) -> "Spheres":
        """The spheres of ``Simulation.get_state()``, carried into the container frame."""
        u = np.asarray(state["container_offset_vector"], dtype=np.float64)
        v = np.asarray(state["container_velocity_vector"], dtype=np.float64)
        return cls(np.asarray(state["position"]) - u, np.asarray(state["velocity"]) - v,
                   np.array(state["angular_velocity"]), np.array(state["orientation"]), np.array(state["radius"]))

    @property
    def n(self) -> int:
        return len(self.radius)

    def top(self) -> float:
        """The bed's top [m]: the highest sphere surface (0 without spheres)."""
        return float(np.max(self.position[:, 2] + self.radius)) if self.n else 0.0

    def keep(self, mask) -> "Spheres":
        mask = np.asarray(mask, dtype=bool)
        return Spheres(*(a[mask] for a in (self.position, self.velocity, self.angular_velocity, self.orientation,
                                            self.radius)))

    def append(self, position, radius) -> "Spheres":
        """These spheres plus new ones at ``position`` (M,3) [m] of ``radius`` (M,) [m], at rest
        in the container, not spinning."""
        position = np.atleast_2d(np.asarray(position, dtype=np.float64))
        radius = np.atleast_1d(np.asarray(radius, dtype=np.float64))
        m = len(radius)
        q = np.tile([1.0, 0.0, 0.0, 0.0], (m, 1))
        return Spheres(np.vstack([self.position, position]), np.vstack([self.velocity, np.zeros((m, 3))]),
                       np.vstack([self.angular_velocity, np.zeros((m, 3))]), np.vstack([self.orientation, q]),
                       np.concatenate([self.radius, radius]))

    def moved(self, velocity_shift) -> "Spheres":
        """The velocities plus ``velocity_shift`` (3,) [m/s] (into another container's frame)."""
        return replace(self, velocity=self.velocity + np.asarray(velocity_shift, dtype=np.float64))


def pour(spheres: Spheres, radii, box, lid: float, rng: np.random.Generator) -> Spheres:
    """``spheres`` plus new ones of ``radii`` (M,) [m] at random non-overlapping places in the
    layer between the bed's top (plus a small gap) and the lid at height ``lid`` [m], across the
    box ``box`` (3,) [m]; they fall from there. InputError when they do not fit in that layer."""
    radii = np.asarray(radii, dtype=np.float64)
    gap = GAP * 2.0 * float(np.max(radii))
    lo = np.array([0.0, 0.0, spheres.top() + gap])
    hi = np.array([box[0], box[1], lid])
    free = hi[2] - lo[2]
    needed = float(np.sum(4.0 / 3.0 * np.pi * radii**3)) / (insertion.INSERTION_FRACTION * box[0] * box[1])
    if free < max(needed, 2.0 * float(np.max(radii))):
        raise InputError(f"no room to pour {len(radii)} spheres: {free * 1e3:.3g} mm between the bed's top and the lid, "
                         f"{needed * 1e3:.3g} mm needed")
    position = insertion.random_positions(radii, lo, hi, rng)
    return spheres.append(position, radii)


def intruder(spheres: Spheres, radius: float, box, lid: float, where: str = "bottom") -> tuple[Spheres, int]:
    """``spheres`` with an intruder of ``radius`` [m] in the middle of the box (3,) [m]: on the
    floor (``where="bottom"``, the Brazil-nut start; the spheres it would overlap are removed)
    or just above the bed's top (``"top"``, below the lid at ``lid`` [m]). Returns the spheres
    and the intruder's index (the last). InputError when it does not fit in the box."""
    box = np.asarray(box, dtype=np.float64)
    if 2.0 * radius >= min(box[0], box[1]):
        raise InputError(f"an intruder of diameter {2e3 * radius:.3g} mm does not fit in the box's "
                         f"{box[0] * 1e3:.3g} x {box[1] * 1e3:.3g} mm cross-section")
    if where == "bottom":
        center = np.array([0.5 * box[0], 0.5 * box[1], radius * (1.0 + 1e-3)])
        distance = np.linalg.norm(spheres.position - center, axis=1)
        spheres = spheres.keep(distance >= radius + spheres.radius)
    elif where == "top":
        center = np.array([0.5 * box[0], 0.5 * box[1], spheres.top() + GAP * 2.0 * radius + radius])
    else:
        raise InputError(f"intruder: where must be 'bottom' or 'top', got {where!r}")
    if center[2] + radius > lid:
        raise InputError(f"an intruder of diameter {2e3 * radius:.3g} mm does not fit below the lid "
                         f"(bed top {spheres.top() * 1e3:.3g} mm, lid {lid * 1e3:.3g} mm)")
    out = spheres.append(center, [radius])
    return out, out.n - 1


def inside_sphere(spheres: Spheres, center, radius: float) -> np.ndarray:
    """(N,) bool: the spheres whose centre lies within ``radius`` [m] of ``center`` (3,) [m]."""
    return np.linalg.norm(spheres.position - np.asarray(center, dtype=np.float64), axis=1) < radius


def inside_box(spheres: Spheres, lower, upper) -> np.ndarray:
    """(N,) bool: the spheres whose centre lies in the box [lower, upper] (each (3,) [m])."""
    x = spheres.position
    return np.all((x >= np.asarray(lower, dtype=np.float64)) & (x <= np.asarray(upper, dtype=np.float64)), axis=1)
