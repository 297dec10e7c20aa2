"""A custom observable (apps/examples/observable.toml): the height of the bed's top above the
floor, from the state the run hands over (numpy; no Taichi needed).

    taichigran run apps/examples/observable.toml

An observable is f(ctx, **params) -> a number or an array of a fixed shape; ctx.state is the
simulation state (sim.get_state(): position (N,3) [m], radius (N,) [m], container_offset [m], ...)
and ctx.sim the Simulation itself (a Taichi kernel of your own can run on ctx.sim.state). The
value is stored in trajectory.h5 under /observables/<hook name> with the unit of the preset.
"""

import numpy as np


def bed_top(ctx, fraction=0.95):
    """The height [m] below which `fraction` of the spheres' tops lie, above the container floor."""
    s = ctx.state
    top = s["position"][:, 2] + s["radius"] - s["container_offset"]
    return float(np.quantile(top, fraction))
