"""Force and torque on one particle: pair contacts from the Verlet list, gravity, six walls.

Evaluated as a gather (each thread owns one particle and writes only its own force, torque and
history rows), in the order LAMMPS adds them: pair forces, gravity, walls.
"""

import taichi as ti

from .contacts import hooke_history
from .container import N_WALLS, wall_separation

vec3 = ti.types.vector(3, ti.f64)

ContactParameters = ti.types.struct(
    kn=ti.f64, kt=ti.f64, gamma_n=ti.f64, gamma_t=ti.f64, xmu=ti.f64,
    wall_kn=ti.f64, wall_kt=ti.f64, wall_gamma_n=ti.f64, wall_gamma_t=ti.f64, wall_xmu=ti.f64,
    g=ti.f64,
)


@ti.func
def may_be_sheared(mask, k):
    """Whether bit k of a history mask is set (slots from 32 on have no bit: always true)."""
    return k >= 32 or ((mask >> k) & 1) == 1


@ti.func
def marked(mask, k, sheared):
    """mask with bit k set to `sheared` (slots from 32 on have no bit)."""
    out = mask
    if k < 32:
        out = (mask | (1 << k)) if sheared else (mask & ~(1 << k))
    return out


@ti.func
def pair_forces(state: ti.template(), nlist: ti.template(), prm, i, dt, update_history,
                tangential: ti.template()):
    """Sum of the contact forces and torques of i's partners; advances/clears their histories.

    A history is read only where the row's mask says it may be nonzero, so open contacts cost
    no history traffic."""
    f = vec3(0.0)
    tau = vec3(0.0)
    xi = state.position[i]
    ri = state.radius[i]
    mask = nlist.sheared[i] if ti.static(tangential) else 0
    new_mask = mask
    for k in range(nlist.count[i]):
        j = nlist.partner[i, k]
        delta_x = xi - state.position[j]
        rsq = delta_x[0] * delta_x[0] + delta_x[1] * delta_x[1] + delta_x[2] * delta_x[2]
        rj = state.radius[j]
        radsum = ri + rj
        if rsq < radsum * radsum:
            mi = state.mass[i]
            mj = state.mass[j]
            m_eff = mi * mj / (mi + mj)
            v_rel = state.velocity[i] - state.velocity[j]
            r_omega = ri * state.angular_velocity[i] + rj * state.angular_velocity[j]
            shear = vec3(0.0)
            if ti.static(tangential):
                if may_be_sheared(mask, k):
                    shear = nlist.shear[i, k]
            fc, tor, s = hooke_history(
                delta_x, rsq, radsum, v_rel, r_omega, m_eff,
                prm.kn, prm.kt, prm.gamma_n, prm.gamma_t, prm.xmu,
                shear, dt, update_history, tangential,
            )
            f += fc
            if ti.static(tangential):
                tau -= ri * tor
                nlist.shear[i, k] = s
                new_mask = marked(new_mask, k, s.any())
        elif ti.static(tangential):
            # the contact is open: forget its history
            if may_be_sheared(mask, k):
                nlist.shear[i, k] = vec3(0.0)
                new_mask = marked(new_mask, k, False)
    if ti.static(tangential):
        if new_mask != mask:
            nlist.sheared[i] = new_mask
    return f, tau


@ti.func
def wall_contact(state: ti.template(), prm, i, k: ti.template(), lo, hi, v_wall, dt, update_history,
                 tangential: ti.template()):
    """Contact of particle i with wall k: (F_i [N], tor [N], new shear [m], touching)."""
    delta_x, rsq = wall_separation(state.position[i], k, lo, hi)
    ri = state.radius[i]
    fc = vec3(0.0)
    tor = vec3(0.0)
    s = vec3(0.0)
    touching = rsq <= ri * ri
    if touching:
        shear = vec3(0.0)
        if ti.static(tangential):
            if may_be_sheared(state.wall_sheared[i], k):
                shear = state.wall_shear[i, k]
        fc, tor, s = hooke_history(
            delta_x, rsq, ri, state.velocity[i] - v_wall, ri * state.angular_velocity[i],
            state.mass[i], prm.wall_kn, prm.wall_kt, prm.wall_gamma_n, prm.wall_gamma_t,
            prm.wall_xmu, shear, dt, update_history, tangential,
        )
    return fc, tor, s, touching


@ti.func
def add_wall_forces(state: ti.template(), prm, i, f, tau, lo, hi, v_wall, dt, update_history,
                    tangential: ti.template()):
    """f, tau plus the force and torque of the six walls on i, added wall by wall (as LAMMPS'
    wall fixes do); lo/hi: wall coordinates [m] (vec3), v_wall: the walls' velocity [m/s]."""
    ri = state.radius[i]
    mask = state.wall_sheared[i] if ti.static(tangential) else 0
    new_mask = mask
    for k in ti.static(range(N_WALLS)):
        fc, tor, s, touching = wall_contact(state, prm, i, k, lo, hi, v_wall, dt, update_history, tangential)
        if touching:
            f += fc
            if ti.static(tangential):
                tau -= ri * tor
        if ti.static(tangential):
            if touching or may_be_sheared(mask, k):
                state.wall_shear[i, k] = s
                new_mask = marked(new_mask, k, s.any())
    if ti.static(tangential):
        if new_mask != mask:
            state.wall_sheared[i] = new_mask
    return f, tau


@ti.func
def particle_force(state: ti.template(), nlist: ti.template(), prm, i, lo, hi, v_wall, dt,
                   update_history, pair_tangential: ti.template(), wall_tangential: ti.template()):
    """F_i and tau_i: pair contacts, then gravity m g along -z, then the walls."""
    f, tau = pair_forces(state, nlist, prm, i, dt, update_history, pair_tangential)
    f[2] -= state.mass[i] * prm.g
    f, tau = add_wall_forces(state, prm, i, f, tau, lo, hi, v_wall, dt, update_history, wall_tangential)
    state.force[i] = f
    state.torque[i] = tau
