"""The operations of one velocity-Verlet time step on one particle, and the fields they read.

Both schedules (:mod:`~taichigran.engine.cpu_schedule`, :mod:`~taichigran.engine.per_step_schedule`)
run the same operations in the same order (docs/model.md section 4: integration), so they give
identical results:

1. kick-drift: (final half kick of the previous step,) half kick, drift, the rebuild check;
   then the rotation accumulators (:func:`~taichigran.engine.integrator.rotate`);
2. forces at the wall positions of t + dt (after a requested neighbour-list rebuild), in two
   sweeps (:mod:`~taichigran.engine.forces`): the pair contacts each owner evaluates, then per
   particle the shares pushed to it, gravity g(t), the walls and the user's extra force terms;
3. after the last step, the final half kick.
"""

import taichi as ti

from .forces import ForceParameters, complete_force, owned_pair_forces
from .integrator import drift, half_kick, kick_factors

vec3 = ti.types.vector(3, ti.f64)


@ti.data_oriented
class StepOperations:
    """The per-particle step operations of n particles in a box of size ``box`` [m] (3,), and the
    fields they share:

    - ``laws``: the :data:`~taichigran.engine.forces.ForceParameters` (pair and wall contact law);
    - ``extra``: the :class:`~taichigran.engine.extra_forces.ExtraForceTerms` compiled into sweep 2;
    - ``dt`` [s]; ``lid_height`` [m] (the top wall's height above the floor, without w);
    - ``shaking``: 1 once the shaking clock runs (before, the container stands still at w = 0
      and gravity is g(0));
    - ``shaking_steps``: the steps on the shaking clock at the coming force evaluation;
    - ``wall_lo``, ``wall_hi``: the lower and upper corners of the container [m] and
      ``wall_velocity`` its velocity w' e_axis [m/s], ``g`` the gravitational acceleration
      [m/s^2] (vec3 each), at that force evaluation.

    ``motion``: the :class:`~taichigran.engine.container.ContainerMotion`; ``gravity``: the
    :class:`~taichigran.engine.gravity.GravitySchedule`.
    """

    def __init__(self, n, box, state, nlist, motion, gravity, extra):
        self.n = n
        self.extra = extra
        self.box = box
        self.state = state
        self.nlist = nlist
        self.motion = motion
        self.gravity = gravity
        self.laws = ForceParameters.field(shape=())
        self.g = ti.Vector.field(3, ti.f64, shape=())
        self.wall_lo = ti.Vector.field(3, ti.f64, shape=())
        self.wall_hi = ti.Vector.field(3, ti.f64, shape=())
        self.wall_velocity = ti.Vector.field(3, ti.f64, shape=())
        self.dt = ti.field(ti.f64, shape=())
        self.lid_height = ti.field(ti.f64, shape=())
        self.shaking = ti.field(ti.i32, shape=())
        self.shaking_steps = ti.field(ti.i64, shape=())

    def reset(self) -> None:
        """Zero the container state (a pooled engine taken over by a new Simulation)."""
        for f in (self.wall_lo, self.wall_hi, self.wall_velocity, self.g, self.shaking_steps):
            f.fill(0)

    # ---- the container ----------------------------------------------------------------------
    @ti.func
    def shaking_time(self, steps):
        """t = steps dt [s] on the shaking clock (0 before shaking)."""
        t = 0.0
        if self.shaking[None] > 0:
            t = ti.cast(steps, ti.f64) * self.dt[None]
        return t

    @ti.func
    def container(self, steps):
        """Wall corners lo, hi [m] and the container velocity [m/s] (vec3 each) after `steps`
        steps on the shaking clock: lo = u, hi = (Lx, Ly, H) + u, v = w' e_axis, with the
        displacement u = w e_axis, w = w(steps dt) (0 before shaking)."""
        u = vec3(0.0)
        v = vec3(0.0)
        if self.shaking[None] > 0:
            t = self.shaking_time(steps)
            u[ti.static(self.motion.axis)] = self.motion.offset(t)
            v[ti.static(self.motion.axis)] = self.motion.velocity(t)
        return u, vec3(self.box[0], self.box[1], self.lid_height[None]) + u, v

    @ti.func
    def gravity_at(self, steps):
        """g [m/s^2] (vec3) after `steps` steps on the shaking clock (g(0) before shaking)."""
        return self.gravity.acceleration(self.shaking_time(steps))

    @ti.func
    def advance_clock(self, advance):
        """Shaking clock, wall positions/velocity and gravity at the time of the coming force
        evaluation; the rows to rebuild (all, when a rebuild was requested)."""
        if advance and self.shaking[None] > 0:
            self.shaking_steps[None] += 1
        self.wall_lo[None], self.wall_hi[None], self.wall_velocity[None] = self.container(self.shaking_steps[None])
        self.g[None] = self.gravity_at(self.shaking_steps[None])
        self.nlist.rows_to_rebuild[None] = self.n if self.nlist.rebuild_request[None] else 0

    # ---- the neighbour list -----------------------------------------------------------------
    @ti.func
    def rebuild_if_requested(self):
        """Parallel-schedule rebuild: serial binning, then the rows in parallel (both loops run
        zero times unless a rebuild was requested)."""
        ti.loop_config(serialize=True)
        for _ in range(self.nlist.rebuild_request[None]):
            self.nlist.bin_particles(self.state)
        for i in range(self.nlist.rows_to_rebuild[None]):
            self.nlist.rebuild_particle(self.state, i)
        for i in range(self.nlist.rows_to_rebuild[None]):
            self.nlist.find_mirrors(i)
        if self.nlist.rebuild_request[None]:
            self.finish_rebuild(self.wall_lo[None])

    @ti.func
    def finish_rebuild(self, displacement):
        """Close a rebuild; displacement: the container's (vec3) [m] now."""
        self.nlist.rebuild_request[None] = 0
        self.nlist.rebuild_count[None] = self.nlist.rebuild_count[None] + 1
        self.nlist.ref_offset[0] = displacement

    # ---- per particle -------------------------------------------------------------------------
    @ti.func
    def final_kick_particle(self, i):
        """The half kick that ends a step call: v += dt/2 F/m, omega += dt/2 tau/I."""
        dtfm, dtirotate = kick_factors(self.state, i, 0.5 * self.dt[None])
        half_kick(self.state, i, self.state.force[i], self.state.torque[i], dtfm, dtirotate)

    @ti.func
    def kick_drift_particle(self, i, f, tau, finish_previous, displacement):
        """(The previous step's final half kick,) half kick and drift x += dt v of particle i
        under the force f [N] and torque tau [N m]; displacement: the container's (vec3) [m] now.
        Returns 1 when it moved too far for the list."""
        dtfm, dtirotate = kick_factors(self.state, i, 0.5 * self.dt[None])
        if finish_previous:
            half_kick(self.state, i, f, tau, dtfm, dtirotate)
        half_kick(self.state, i, f, tau, dtfm, dtirotate)
        drift(self.state, i, self.dt[None])
        return self.nlist.moved_too_far(self.state, i, displacement)

    @ti.func
    def owned_forces_particle(self, i, update_history, pair_tangential: ti.template(), deferred: ti.template()):
        """Sweep 1 of particle i: its owned pair contacts (pair_tangential: pair friction on;
        deferred: see :func:`~taichigran.engine.forces.owned_pair_forces`); returns i's side (f [N],
        tau [N m])."""
        return owned_pair_forces(self.state, self.nlist, self.laws[None], i, self.dt[None], update_history,
                                 pair_tangential, deferred)

    @ti.func
    def store_forces_particle(self, i, f, tau):
        """state.force[i] = f [N], state.torque[i] = tau [N m]."""
        self.state.force[i] = f
        self.state.torque[i] = tau

    @ti.func
    def complete_force_particle(self, i, f, tau, on_arrival: ti.template(), slots_from, lo, hi, v_wall, g, t,
                                update_history, pair_tangential: ti.template(), wall_tangential: ti.template()):
        """Sweep 2 of particle i, from its owned contacts' (f [N], tau [N m]): the pushed pair
        forces (on_arrival, slots_from: where they are, see
        :func:`~taichigran.engine.forces.pushed_pair_forces`), gravity g [m/s^2], the walls at
        lo, hi [m] moving at v_wall [m/s] (wall_tangential: wall friction on), the extra force
        terms at shaking time t [s]; returns the complete (f, tau)."""
        return complete_force(self.state, self.nlist, self.laws[None], self.extra, i, f, tau, on_arrival, slots_from,
                              lo, hi, v_wall, g, t, self.dt[None], update_history, pair_tangential, wall_tangential)

    @ti.func
    def finish_particle(self, i, f, tau, slots_from, lo, hi, v_wall, g, t, last, pair_tangential: ti.template(),
                        wall_tangential: ti.template()):
        """Sweep 2 of particle i from its owned contacts' (f [N], tau [N m]) (the pushes of the
        owners below slots_from summed on arrival, the others' in its slots; g [m/s^2], t the
        shaking time [s]), then the kicks and drift of the next step, or at the last step the
        final half kick, after storing the force and torque (only the call's last force
        evaluation is kept: the kicks within it take them from registers); returns 1 when it
        moved too far for the list."""
        f, tau = self.complete_force_particle(i, f, tau, True, slots_from, lo, hi, v_wall, g, t, 1, pair_tangential,
                                              wall_tangential)
        moved = 0
        if last:
            self.store_forces_particle(i, f, tau)
            self.final_kick_particle(i)
        else:
            moved = self.kick_drift_particle(i, f, tau, 1, lo)
        return moved
