"""The per-step schedule: two kernel launches per time step (the GPU's, and the CPU's while
``force_hooks`` are set).

``kick_drift`` (kicks, drift, rotations: one parallel loop) and ``forces`` (clock and walls,
a requested rebuild, then the two force sweeps as two parallel loops), with the
:class:`~taichigran.engine.step.StepOperations` the CPU workers run as well. ``forces`` with
update_history = 0 and advance = 0 is also the setup force evaluation of both schedules (as
LAMMPS' setup: the histories are not advanced).
"""

import taichi as ti

from .integrator import rotate


@ti.data_oriented
class PerStepSchedule:
    """The per-step kernels over the operations ``ops`` (a StepOperations)."""

    def __init__(self, ops):
        self.ops = ops
        self.n = ops.n

    def run(self, n_steps: int, pair_tangential: bool, wall_tangential: bool, hooks, sim) -> None:
        """n_steps steps and the final half kick; pair_tangential, wall_tangential: pair and wall
        friction on; hooks: the force hooks, each called as hook(sim) after every force evaluation."""
        for k in range(n_steps):
            self.kick_drift(finish_previous=1 if k else 0)
            self.forces(update_history=1, advance=1, pair_tangential=pair_tangential, wall_tangential=wall_tangential)
            for hook in hooks:
                hook(sim)
        self.final_kick()

    @ti.kernel
    def kick_drift(self, finish_previous: ti.i32):
        for i in range(self.n):
            f = self.ops.state.force[i]
            tau = self.ops.state.torque[i]
            if self.ops.kick_drift_particle(i, f, tau, finish_previous, self.ops.wall_lo[None]):
                self.ops.nlist.rebuild_request[None] = 1
            rotate(self.ops.state, i, self.ops.dt[None])

    @ti.kernel
    def forces(self, update_history: ti.i32, advance: ti.i32, pair_tangential: ti.template(),
               wall_tangential: ti.template()):
        self.ops.advance_clock(advance)
        t = self.ops.shaking_time(self.ops.shaking_steps[None])
        self.ops.rebuild_if_requested()
        for i in range(self.n):
            f, tau = self.ops.owned_forces_particle(i, update_history, pair_tangential, False)
            self.ops.store_forces_particle(i, f, tau)
        for i in range(self.n):
            f, tau = self.ops.complete_force_particle(i, self.ops.state.force[i], self.ops.state.torque[i], False, 0,
                                                      self.ops.wall_lo[None], self.ops.wall_hi[None],
                                                      self.ops.wall_velocity[None], self.ops.g[None], t,
                                                      update_history, pair_tangential, wall_tangential)
            self.ops.store_forces_particle(i, f, tau)

    @ti.kernel
    def final_kick(self):
        for i in range(self.n):
            self.ops.final_kick_particle(i)
