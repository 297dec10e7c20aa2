"""The simulation state: per-particle Taichi fields (f64), allocated in one SNode tree.

Rows are particle ids 0..N-1. Shapes below: (N,) scalar, (N,3) vector.

| field | shape | unit | meaning |
|---|---|---|---|
| position | (N,3) | m | centre x |
| velocity | (N,3) | m/s | v |
| angular_velocity | (N,3) | 1/s | omega (lab frame) |
| force, torque | (N,3) | N, N m | F, tau from the last force evaluation (stored at the end of a step call) |
| orientation | (N,4) | - | unit quaternion (w, x, y, z), body -> lab |
| omega_integral | (N,3) | rad | int omega dt |
| omega_abs_integral | (N,) | rad | int abs(omega) dt |
| radius, mass | (N,) | m, kg | r, m |
| wall_shear | (N,6,3) | m | shear history with each wall |
| wall_sheared | (N,) | - | bit k set where wall_shear[i, k] may be nonzero (clear: it is zero) |
"""

import numpy as np
import taichi as ti

from .container import N_WALLS

VECTOR_FIELDS = ("position", "velocity", "angular_velocity", "force", "torque", "omega_integral")
SCALAR_FIELDS = ("radius", "mass", "omega_abs_integral")


@ti.data_oriented
class ParticleState:
    """Per-particle fields for N spheres."""

    def __init__(self, n: int):
        self.n = int(n)
        fb = ti.FieldsBuilder()
        v3 = lambda: ti.Vector.field(3, ti.f64)  # noqa: E731
        self.position = v3()
        self.velocity = v3()
        self.angular_velocity = v3()
        self.force = v3()
        self.torque = v3()
        self.omega_integral = v3()
        self.orientation = ti.Vector.field(4, ti.f64)
        self.radius = ti.field(ti.f64)
        self.mass = ti.field(ti.f64)
        self.omega_abs_integral = ti.field(ti.f64)
        self.wall_sheared = ti.field(ti.i32)
        # what a neighbour's contact reads sits together; own-only data in separate blocks
        fb.dense(ti.i, self.n).place(self.position, self.radius)  # read for every listed pair
        fb.dense(ti.i, self.n).place(self.velocity, self.angular_velocity, self.mass)  # touching pairs
        fb.dense(ti.i, self.n).place(self.force, self.torque)  # CPU: stored at a step call's end
        fb.dense(ti.i, self.n).place(self.wall_sheared)
        fb.dense(ti.i, self.n).place(self.orientation, self.omega_integral, self.omega_abs_integral)
        self.wall_shear = ti.Vector.field(3, ti.f64)
        fb.dense(ti.ij, (self.n, N_WALLS)).place(self.wall_shear)
        self._tree = fb.finalize()

    def to_numpy(self) -> dict:
        out = {name: getattr(self, name).to_numpy() for name in VECTOR_FIELDS + SCALAR_FIELDS}
        out["orientation"] = self.orientation.to_numpy()
        return out

    def load(self, arrays: dict) -> None:
        """Copy the given numpy arrays (names as in the table) into the fields."""
        for name, value in arrays.items():
            getattr(self, name).from_numpy(np.ascontiguousarray(value, dtype=np.float64))

    def destroy(self) -> None:
        if self._tree is not None:
            self._tree.destroy()
            self._tree = None
