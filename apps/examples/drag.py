"""Air drag on every sphere, as an extra force compiled into the step (apps/examples/drag.toml).

    taichigran run apps/examples/drag.toml

F = -m (gamma + beta |v|) v: a linear (Stokes-like) term gamma [1/s] and a quadratic one
beta [1/m]; no torque. The arguments are those of every extra force (see
taichigran/engine/extra_forces.py): particle index i, position x [m], velocity v [m/s], angular
velocity omega [1/s], radius [m], mass [kg], shaking time t [s] and the parameters p (the
preset's params: p.gamma, p.beta).
"""

import taichi as ti


@ti.func
def air_drag(i, x, v, omega, radius, mass, t, p):
    force = -mass * (p.gamma + p.beta * v.norm()) * v
    return force, ti.Vector([0.0, 0.0, 0.0])
