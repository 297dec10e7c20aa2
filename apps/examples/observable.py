"""Custom observables (apps/examples/observable.toml): the height of the bed's top above the
floor, from the state the run hands over (numpy), and the highest sphere top, by a Taichi kernel
of our own on the engine's fields.

    taichigran run apps/examples/observable.toml

An observable is f(ctx, **params) -> a number or an array of a fixed shape; ctx.state is the
simulation state (sim.get_state(): position (N,3) [m], radius (N,) [m], container_offset [m], ...,
rows in particle id order) and ctx.sim the Simulation itself. A kernel of your own can read the
engine's fields in ctx.sim.state (a ParticleState: position, velocity, radius, mass, ... as Taichi
fields, see taichigran/engine/state.py) without copying them out; their rows are in the engine's
spatial order, not by id: row k holds the particle ctx.sim.particle_ids[k] (a reduction such as
a sum or a maximum does not care). The value is stored in trajectory.h5 under
/observables/<hook name> with the unit of the preset.
"""

import numpy as np
import taichi as ti


def bed_top(ctx, fraction=0.95):
    """The height [m] below which `fraction` of the spheres' tops lie, above the container floor."""
    s = ctx.state
    top = s["position"][:, 2] + s["radius"] - s["container_offset"]
    return float(np.quantile(top, fraction))


@ti.kernel
def _highest(x: ti.template(), r: ti.template()) -> ti.f64:
    """max_i (z_i + r_i) [m] over the rows of the fields x (N, vec3) and r (N,)."""
    top = -np.inf
    for i in x:
        ti.atomic_max(top, x[i][2] + r[i])
    return top


def highest_top(ctx):
    """The highest sphere top [m] above the container floor, by a kernel on ctx.sim.state."""
    return _highest(ctx.sim.state.position, ctx.sim.state.radius) - ctx.sim.container_offset()
