"""Diagnostics of the state: particles outside the container, the kinetic energies, the touching
pairs, the forces on the walls (kernels launched between step calls, never inside one)."""

import numpy as np
import taichi as ti

from .container import N_WALLS
from .forces import wall_contact
from .integrator import INERTIA_FACTOR

vec3 = ti.types.vector(3, ti.f64)


@ti.data_oriented
class Diagnostics:
    """Kernels over the operations ``ops`` (a StepOperations) and the fields of their results."""

    def __init__(self, ops):
        self.ops = ops
        self.n = ops.n
        self.state = ops.state
        self.nlist = ops.nlist
        self.first_bad = ti.field(ti.i32, shape=())
        self.translational_energy = ti.field(ti.f64, shape=())
        self.rotational_energy = ti.field(ti.f64, shape=())
        self.touching_slots = ti.field(ti.f64, shape=())
        self.wall_force_sum = ti.Vector.field(3, ti.f64, shape=N_WALLS)

    def reset(self) -> None:
        for f in (self.first_bad, self.translational_energy, self.rotational_energy, self.touching_slots):
            f.fill(0)

    # ---- Python side --------------------------------------------------------------------------
    def first_particle_outside(self) -> int:
        """The lowest id of a particle outside the container (or NaN), -1 if there is none."""
        self._find_bad()
        return int(self.first_bad[None])

    def kinetic_energy(self) -> tuple[float, float]:
        """(translational, rotational) kinetic energy [J]: sum 1/2 m v^2, sum 1/2 I omega^2."""
        self._sums()
        return float(self.translational_energy[None]), float(self.rotational_energy[None])

    def touching_partners(self) -> float:
        """Listed partners in contact (r < r_i + r_j), summed over all rows (each pair twice);
        a requested neighbour-list rebuild is done first."""
        if self.nlist.rebuild_requested:
            self._refresh_list()
        self._sums()
        return float(self.touching_slots[None])

    def wall_forces(self) -> np.ndarray:
        """(6,3) forces [N] of the particles on the walls, from the current positions, velocities
        and histories (which it does not advance)."""
        self._wall_forces()
        return self.wall_force_sum.to_numpy()

    # ---- kernels ------------------------------------------------------------------------------
    @ti.kernel
    def _find_bad(self):
        self.first_bad[None] = -1
        lo = self.ops.wall_lo[None]
        hi = self.ops.wall_hi[None]
        ti.loop_config(serialize=True)
        for i in range(self.n):
            x = self.state.position[i]
            bad = 0
            for a in ti.static(range(3)):
                if not (x[a] >= lo[a] and x[a] <= hi[a]):  # also true for NaN
                    bad = 1
            if bad and self.first_bad[None] < 0:
                self.first_bad[None] = i

    @ti.kernel
    def _sums(self):
        """E_t = sum 1/2 m v^2, E_r = sum 1/2 (0.4 m r^2) omega^2, and the touching slots."""
        self.translational_energy[None] = 0.0
        self.rotational_energy[None] = 0.0
        self.touching_slots[None] = 0.0
        ti.loop_config(serialize=True)
        for i in range(self.n):
            m = self.state.mass[i]
            r = self.state.radius[i]
            v = self.state.velocity[i]
            w = self.state.angular_velocity[i]
            self.translational_energy[None] += 0.5 * m * v.dot(v)
            self.rotational_energy[None] += 0.5 * INERTIA_FACTOR * m * r * r * w.dot(w)
            touching = 0
            for k in range(self.nlist.count[i]):
                j = self.nlist.partner[self.nlist.slot(i, k)]
                d = self.state.position[i] - self.state.position[j]
                rs = r + self.state.radius[j]
                if d.dot(d) < rs * rs:
                    touching += 1
            self.touching_slots[None] += ti.cast(touching, ti.f64)

    @ti.kernel
    def _refresh_list(self):
        self.ops.advance_clock(0)
        self.ops.rebuild_if_requested()

    @ti.kernel
    def _wall_forces(self):
        """Minus the wall contacts' F_i (docs/model.md section 2: contact law, the wall as partner of infinite
        mass), summed per wall, with the wall friction on and the histories not advanced."""
        self.ops.advance_clock(0)
        for k in ti.static(range(N_WALLS)):
            self.wall_force_sum[k] = vec3(0.0)
        ti.loop_config(serialize=True)
        for i in range(self.n):
            for k in ti.static(range(N_WALLS)):
                fc, tor, s, touching = wall_contact(
                    self.state, self.ops.laws[None], i, k, self.ops.wall_lo[None], self.ops.wall_hi[None],
                    self.ops.wall_velocity[None], self.ops.dt[None], 0, True)
                if touching:
                    self.wall_force_sum[k] -= fc
