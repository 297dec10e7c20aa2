"""Velocity Verlet for spheres, as LAMMPS ``fix nve/sphere`` (docs/model.md section 4: integration).

half kick   v += dt/2 F/m,  omega += dt/2 tau/I,  I = 0.4 m r^2
drift       x += dt v
rotate      besides LAMMPS, what the rotational observables need, with the half-step omega
            (the midpoint rule): int omega dt, int |omega| dt and the orientation quaternion
            q <- exp(omega dt / 2) q (exact rotation by |omega| dt about omega).

Updates are written ``a[i] = a[i] + b``: Taichi compiles ``a[i] += b`` on a field to an atomic
add unless i is the index of the enclosing parallel loop, which it is not in the CPU workers.
"""

import taichi as ti

INERTIA_FACTOR = 0.4  # solid sphere, I = 0.4 m r^2
vec4 = ti.types.vector(4, ti.f64)


@ti.func
def kick_factors(state: ti.template(), i, half_dt):
    """(dt/2 / m_i, (dt/2 / 0.4) / (r_i^2 m_i)): nve/sphere's dtfm and dtirotate."""
    r = state.radius[i]
    m = state.mass[i]
    return half_dt / m, (half_dt / INERTIA_FACTOR) / (r * r * m)


@ti.func
def half_kick(state: ti.template(), i, f, tau, dtfm, dtirotate):
    """v_i += dt/2 f/m_i and omega_i += dt/2 tau/I_i (LAMMPS' operation order) for the force f
    [N] and torque tau [N m] on i, with the factors of :func:`kick_factors` (dtfm = (dt/2)/m_i,
    dtirotate = (dt/2)/I_i, recomputed where used: cheaper than reading them from memory)."""
    state.velocity[i] = state.velocity[i] + dtfm * f
    state.angular_velocity[i] = state.angular_velocity[i] + dtirotate * tau


@ti.func
def quaternion_rotate(q, omega, dt):
    """q renormalized, then advanced by the rotation omega dt (space-frame angular velocity).

    The renormalization acts on the input, so that it runs alongside the rotation factor
    instead of after it; the result has |q| = 1 to within the rotation factor's error
    (|a| - 1 < 2e-15), which the next step removes."""
    w2 = omega.dot(omega)
    out = q
    if w2 > 0.0:
        # 1 / |q| = (3 - |q|^2) / 2 + O((|q|^2 - 1)^2), exact to round-off near |q| = 1
        n2 = q.dot(q)
        unit_q = q * (0.5 * (3.0 - n2))
        if ti.abs(n2 - 1.0) >= 1e-8:
            unit_q = q * (1.0 / ti.sqrt(n2))
        h2 = 0.25 * w2 * dt * dt  # (|omega| dt / 2)^2
        c = 0.0
        s = 0.0  # sin(h) / |omega|
        if h2 < 1e-4:  # Taylor to h^4: the error h^6/720 is below 1e-15
            c = 1.0 - 0.5 * h2 + h2 * h2 * (1.0 / 24.0)
            s = 0.5 * dt * (1.0 - h2 * (1.0 / 6.0) + h2 * h2 * (1.0 / 120.0))
        else:
            wmag = ti.sqrt(w2)
            c = ti.cos(0.5 * wmag * dt)
            s = ti.sin(0.5 * wmag * dt) / wmag
        a = vec4(c, s * omega[0], s * omega[1], s * omega[2])
        # Hamilton product a * unit_q
        out = vec4(
            a[0] * unit_q[0] - a[1] * unit_q[1] - a[2] * unit_q[2] - a[3] * unit_q[3],
            a[0] * unit_q[1] + a[1] * unit_q[0] + a[2] * unit_q[3] - a[3] * unit_q[2],
            a[0] * unit_q[2] - a[1] * unit_q[3] + a[2] * unit_q[0] + a[3] * unit_q[1],
            a[0] * unit_q[3] + a[1] * unit_q[2] - a[2] * unit_q[1] + a[3] * unit_q[0],
        )
    return out


@ti.func
def drift(state: ti.template(), i, dt):
    """x_i += dt v_i."""
    state.position[i] = state.position[i] + dt * state.velocity[i]


@ti.func
def rotate(state: ti.template(), i, dt):
    """The rotation accumulators and the orientation of particle i, advanced with its half-step
    omega_i (between the drift and the next kick)."""
    w = state.angular_velocity[i]
    if w[0] != 0.0 or w[1] != 0.0 or w[2] != 0.0:  # frictionless particles never spin
        state.omega_integral[i] = state.omega_integral[i] + dt * w
        state.omega_abs_integral[i] = state.omega_abs_integral[i] + dt * w.norm()
        state.orientation[i] = quaternion_rotate(state.orientation[i], w, dt)
