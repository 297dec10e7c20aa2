"""Force and torque on one particle: pair contacts from the Verlet list, gravity, six walls.

Each pair contact is evaluated once, by its *owner*, the particle of the lower index (the full
Verlet list names the pair in both rows, sorted by partner index; ``mirror`` links the two
slots). The evaluation is split in two sweeps so that no particle's force is written by two
threads:

1. ``owned_pair_forces`` (owner i): the contacts with the partners j > i. It sums i's side,
   keeps the shear history in i's slot (``nlist.shear_history``) and *pushes* j's side, -F and
   -r_j tor (F the force on i, tor the torque vector, zero when the spheres do not touch):
   either F and tor into j's slot of the pair (``nlist.pushed_force``, ``nlist.pushed_torque``)
   or, where the owners of j's pairs run in the order of their indices on one thread (the CPU
   workers' own particles), straight into j's sums (``nlist.arrived_force``,
   ``nlist.arrived_torque``): that reads and writes one vec3 pair per particle instead of two
   vec3 per contact, which counts where the step waits for memory (docs/performance.md).
2. ``complete_force`` (each i): adds the sums of the contributions pushed to it, (0 - F_1) -
   F_2 - ... in the order of the owners' indices, whether they arrived in the sums or in the
   slots (the same bits either way), adds gravity m g (g the vector of the gravity schedule, (0,
   0, -9.81) m/s^2 by default), then the six walls, in the order LAMMPS adds them (pairs,
   gravity, walls), then the user's extra force terms (:mod:`~taichigran.engine.extra_forces`),
   compiled in.
"""

import taichi as ti

from .contacts import ContactLaw, hooke_history
from .container import N_WALLS, wall_separation

vec3 = ti.types.vector(3, ti.f64)

#: The parameters of the force evaluation: the pair and the wall contact laws (gravity, which
#: may change with time, comes from the gravity schedule at each step).
ForceParameters = ti.types.struct(pair=ContactLaw, wall=ContactLaw)


@ti.func
def has_bit(mask, k):
    """Whether bit k of a wall history mask is set."""
    return ((mask >> k) & 1) == 1


@ti.func
def with_bit(mask, k, value):
    """mask with bit k set to `value`."""
    return (mask | (1 << k)) if value else (mask & ~(1 << k))


@ti.func
def owned_pair_forces(state: ti.template(), nlist: ti.template(), laws, i, dt, update_history,
                      tangential: ti.template(), deferred: ti.template()):
    """Sweep 1 for particle i: the contacts with its partners j > i, each evaluated once.

    Returns i's side (f, tau) [N, N m]; advances the histories in i's slots (an open contact's
    history is forgotten: zero); pushes the contact to j: F and tor into j's slot of the pair
    (zero for an open contact), or, where j's pushes are summed on arrival, -F and -r_j tor
    into j's sums (``nlist.arrived_force``, ``arrived_torque``; nothing for an open contact).
    ``deferred``: the CPU schedule's per-particle flags (1: that particle's pushes go to its
    slots, 0: they are summed on arrival), or False: every push goes to the slots (the per-step
    schedule, and the CPU workers' stolen chunks). With friction each owned slot keeps whether
    its contact slid at the last evaluation (``nlist.slid``), the hint of
    :func:`~taichigran.engine.contacts.hooke_history`. Without friction every listed pair is
    evaluated and the result masked by whether the spheres touch: the loop then has no branch
    that depends on the contacts, and the processor overlaps consecutive contacts instead of
    guessing which ones touch (with friction the contact is long enough that skipping the open
    ones pays)."""
    f = vec3(0.0)
    tau = vec3(0.0)
    xi = state.position[i]
    ri = state.radius[i]
    mi = state.mass[i]
    vi = state.velocity[i]
    omega_ri = ri * state.angular_velocity[i]
    for k in range(nlist.first_owned[i], nlist.count[i]):  # the partners j > i
        j = nlist.partner[nlist.slot(i, k)]
        delta_x = xi - state.position[j]
        rsq = delta_x[0] * delta_x[0] + delta_x[1] * delta_x[1] + delta_x[2] * delta_x[2]
        rj = state.radius[j]
        radsum = ri + rj
        touching = rsq < radsum * radsum
        on_arrival = True
        if ti.static(isinstance(deferred, bool)):
            on_arrival = False
        else:
            on_arrival = deferred[j] == 0
        fc = vec3(0.0)
        if ti.static(tangential):
            tor = vec3(0.0)
            s = vec3(0.0)
            if touching:
                hint = ti.cast(nlist.slid[nlist.slot(i, k)], ti.i32)
                fc, tor, s, slid = pair_contact(state, laws, mi, vi, omega_ri, j, delta_x, rsq, radsum,
                                                nlist.shear_history[nlist.slot(i, k)], dt, update_history, hint,
                                                tangential)
                if slid != hint:
                    nlist.slid[nlist.slot(i, k)] = ti.cast(slid, ti.u8)
                tau -= ri * tor
                if on_arrival:
                    nlist.arrived_force[j] = nlist.arrived_force[j] - fc
                    nlist.arrived_torque[j] = nlist.arrived_torque[j] - rj * tor
            nlist.shear_history[nlist.slot(i, k)] = s
            if not on_arrival:
                mirror = nlist.slot(j, nlist.mirror[nlist.slot(i, k)])
                nlist.pushed_force[mirror] = fc
                nlist.pushed_torque[mirror] = tor
        else:
            fc, _, _, _ = pair_contact(state, laws, mi, vi, omega_ri, j, delta_x, rsq, radsum, vec3(0.0), dt,
                                       update_history, 0, tangential)
            fc = ti.select(touching, fc, vec3(0.0))
            if on_arrival:
                nlist.arrived_force[j] = nlist.arrived_force[j] - fc
            else:
                nlist.pushed_force[nlist.slot(j, nlist.mirror[nlist.slot(i, k)])] = fc
        f += fc
    return f, tau


@ti.func
def pair_contact(state: ti.template(), laws, mi, vi, omega_ri, j, delta_x, rsq, radsum, shear, dt,
                 update_history, slid_hint, tangential: ti.template()):
    """hooke_history for the pair (i, j) (docs/model.md section 2: contact law):
    m_eff = m_i m_j / (m_i + m_j), v_r = v_i - v_j, r_omega = r_i omega_i + r_j omega_j; returns
    (F_i [N], tor [N], new shear [m], slid). mi [kg], vi [m/s], omega_ri = r_i omega_i [m/s]:
    particle i's, read once for all its contacts; slid_hint: see
    :func:`~taichigran.engine.contacts.hooke_history`."""
    mj = state.mass[j]
    m_eff = mi * mj / (mi + mj)
    v_rel = vi - state.velocity[j]
    r_omega = omega_ri + state.radius[j] * state.angular_velocity[j]
    return hooke_history(delta_x, rsq, radsum, v_rel, r_omega, m_eff, laws.pair, shear, dt, update_history,
                         slid_hint, tangential)


@ti.func
def pushed_pair_forces(state: ti.template(), nlist: ti.template(), i, f, tau, on_arrival: ti.template(), slots_from,
                       tangential: ti.template()):
    """f, tau plus i's side of the pairs owned by its partners j < i: f + S_F and tau + S_tau,
    S_F = (0 - F_1) - F_2 - ... and S_tau = (0 - r_i tor_1) - r_i tor_2 - ... over the owners
    in the order of their indices, with the F and tor each owner pushed (zero for open
    contacts). on_arrival (compile-time): the pushes of the owners below ``slots_from`` were
    summed on arrival, in that order, into ``nlist.arrived_force``, ``arrived_torque`` (read and
    cleared here), and the others are in i's slots; else all of them are in i's slots. The
    sums are the same bits either way."""
    ri = state.radius[i]
    sum_f = vec3(0.0)
    sum_tau = vec3(0.0)
    if ti.static(on_arrival):
        sum_f = nlist.arrived_force[i]
        nlist.arrived_force[i] = vec3(0.0)
        if ti.static(tangential):
            sum_tau = nlist.arrived_torque[i]
            nlist.arrived_torque[i] = vec3(0.0)
    if slots_from < i:  # else no owner j < i pushed to the slots
        for k in range(nlist.first_owned[i]):  # the partners j < i
            if nlist.partner[nlist.slot(i, k)] >= slots_from:
                sum_f -= nlist.pushed_force[nlist.slot(i, k)]
                if ti.static(tangential):
                    sum_tau -= ri * nlist.pushed_torque[nlist.slot(i, k)]
    f += sum_f
    if ti.static(tangential):
        tau += sum_tau
    return f, tau


@ti.func
def wall_contact(state: ti.template(), laws, i, k: ti.template(), lo, hi, v_wall, dt, update_history,
                 tangential: ti.template()):
    """Contact of particle i with wall k (0..5), the pair law with the wall as a partner of
    infinite mass (docs/model.md section 2: contact law): m_eff = m_i, r_j = 0, del = x_i -
    (closest point of the wall plane), overlap = r_i - |del|, v_r = v_i - v_wall,
    r_omega = r_i omega_i. Returns (F_i [N], tor [N], new shear [m], touching)."""
    delta_x, rsq = wall_separation(state.position[i], k, lo, hi)
    ri = state.radius[i]
    fc = vec3(0.0)
    tor = vec3(0.0)
    s = vec3(0.0)
    touching = rsq <= ri * ri
    if touching:
        shear = vec3(0.0)
        if ti.static(tangential):
            if has_bit(state.wall_sheared[i], k):
                shear = state.wall_shear[i, k]
        fc, tor, s, _ = hooke_history(delta_x, rsq, ri, state.velocity[i] - v_wall, ri * state.angular_velocity[i],
                                      state.mass[i], laws.wall, shear, dt, update_history, 0, tangential)
    return fc, tor, s, touching


@ti.func
def add_wall_forces(state: ti.template(), laws, i, f, tau, lo, hi, v_wall, dt, update_history,
                    tangential: ti.template()):
    """f, tau plus the force and torque of the six walls on i, added wall by wall (as LAMMPS'
    wall fixes do); lo/hi: wall coordinates [m] (vec3), v_wall: the walls' velocity [m/s]. With
    friction the walls i touches or holds a history with are visited in a loop that the compiler
    keeps, so that the (long) tangential law is compiled once for all six."""
    ri = state.radius[i]
    if ti.static(not tangential):
        for k in ti.static(range(N_WALLS)):
            fc, _, _, touching = wall_contact(state, laws, i, k, lo, hi, v_wall, dt, update_history, tangential)
            if touching:
                f += fc
    else:
        mask = state.wall_sheared[i]
        history = mask & ((1 << N_WALLS) - 1)  # bit k: wall k may hold a history with i (-1: any)
        active = history  # bit k: wall k touches i or may hold a history with it
        for k in ti.static(range(N_WALLS)):
            _, rsq = wall_separation(state.position[i], k, lo, hi)
            if rsq <= ri * ri:
                active |= 1 << k
        if active != 0:
            new_mask = history  # the walls visited below set or clear their bits; no others are set
            wall = 0
            while (active >> wall) != 0:  # up to the highest active wall
                if has_bit(active, wall):
                    fc, tor, s, touching = wall_contact(state, laws, i, wall, lo, hi, v_wall, dt, update_history,
                                                        tangential)
                    if touching:
                        f += fc
                        tau -= ri * tor
                    state.wall_shear[i, wall] = s
                    new_mask = with_bit(new_mask, wall, s.any())
                wall += 1
            if new_mask != mask:
                state.wall_sheared[i] = new_mask
    return f, tau


@ti.func
def complete_force(state: ti.template(), nlist: ti.template(), laws, extra: ti.template(), i, f, tau,
                   on_arrival: ti.template(), slots_from, lo, hi, v_wall, g, t, dt, update_history,
                   pair_tangential: ti.template(), wall_tangential: ti.template()):
    """Sweep 2 for particle i (after sweep 1 of the owners of all its pairs): F_i and tau_i are the owned
    pair contacts, the pushed ones (on_arrival, slots_from: where they are, see
    :func:`pushed_pair_forces`), gravity m g (g [m/s^2], vec3), the walls, then the ``extra``
    force terms (an :class:`~taichigran.engine.extra_forces.ExtraForceTerms`) at shaking time t [s]."""
    f, tau = pushed_pair_forces(state, nlist, i, f, tau, on_arrival, slots_from, pair_tangential)
    f += state.mass[i] * g  # along z: f_z + m (-g_z) = f_z - m g_z, bitwise
    f, tau = add_wall_forces(state, laws, i, f, tau, lo, hi, v_wall, dt, update_history, wall_tangential)
    return extra.add(state, i, t, f, tau)
