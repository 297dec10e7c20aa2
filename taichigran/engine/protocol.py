"""The preparation protocol (docs/model.md section 5: protocol): insert, settle, start shaking.

1. :func:`insert_particles`: random non-overlapping positions in the insertion region, at rest
   (or, settle.placement = "overlapping", uniform in the box with the overlaps relaxed away);
2. :func:`settle`: sediment under gravity until :func:`at_rest` (the settle criterion, read
   from ``cfg.settle``), checked every settle.check_interval (or for exactly settle.time);
3. :func:`start_shaking`: lower the lid to box.size[2] and start the shaking clock at t = 0.

The runner and the sandbox drive a :class:`~taichigran.engine.simulation.Simulation` through
these functions (the sandbox checks :func:`at_rest` between its redraws instead of calling
:func:`settle`); ``Simulation.insert_particles``, ``.settle`` and ``.start_shaking`` call them.
No Taichi here: the Simulation does the stepping.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SimulationError
from ..model import insertion


def insert_particles(sim) -> None:
    """Step 1 (settle.placement): random non-overlapping positions in the insertion region (the
    box up to the lid height), or uniform positions in the whole box with their overlaps relaxed
    away (``"overlapping"``, :func:`taichigran.model.insertion.relax_overlaps`; gravity acts only
    afterwards, in :func:`settle`); at rest, numbered in (z, y, x) cell order (neighbours near
    each other in memory)."""
    s = sim.get_state()
    radii, mass = s["radius"], s["mass"]
    lo = (0.0, 0.0, 0.0)
    hi = (sim.box[0], sim.box[1], sim.lid_height)
    if sim.cfg.settle.placement == "overlapping":
        pos, _ = insertion.relax_overlaps(insertion.uniform_positions(radii, lo, hi, sim.rng), radii, lo, hi)
    else:
        pos = insertion.random_positions(radii, lo, hi, sim.rng)
    order = insertion.spatial_order(pos, 2 * radii.max())
    sim.set_state(position=pos[order], velocity=np.zeros((sim.n, 3)), angular_velocity=np.zeros((sim.n, 3)),
                  radius=radii[order], mass=mass[order])


def free_fall_time(height: float, g: float) -> float:
    """sqrt(2 height / |g|) [s] (0 without gravity): the fall from the top of a region of that height [m]."""
    g = abs(g)
    return math.sqrt(2.0 * height / g) if g > 0 else 0.0


def kinetic_energy_ratio(sim) -> float:
    """Mean kinetic energy per particle over m g d (m, d: the mean sphere; g = |g(0)| of the
    config's gravity, :attr:`taichigran.config.Gravity.reference`: the bed settles under g(0))."""
    cfg = sim.cfg
    g = max(cfg.gravity.reference, 1e-30)
    return sum(sim.kinetic_energy()) / sim.n / (cfg.particle_mass * g * cfg.particles.diameter)


def at_rest(sim, since: float = 0.0) -> bool:
    """The settle criterion: at least the free-fall time of the insertion region has passed since
    ``since`` [s] (simulated time), and the mean kinetic energy per particle is below
    settle.ke_threshold * m g d."""
    t_min = free_fall_time(sim.lid_height, sim.cfg.gravity.reference)
    return sim.time - since >= t_min and kinetic_energy_ratio(sim) < sim.cfg.settle.ke_threshold


def settle(sim, progress=None) -> float:
    """Step 2: step until :func:`at_rest`, checked every settle.check_interval; progress(time,
    kinetic_energy_ratio) is called at each check. Returns the settling time [s]; raises
    SimulationError after settle.max_time. With settle.time > 0: exactly round(time / dt) steps,
    at rest or not (shaking a bed that still moves)."""
    s = sim.cfg.settle
    chunk = max(1, int(round(s.check_interval / sim.dt)))
    t0 = sim.time
    if s.time > 0:
        left = int(round(s.time / sim.dt))
        while left > 0:
            sim.step(min(chunk, left))
            left -= min(chunk, left)
            if progress is not None:
                progress(sim.time - t0, kinetic_energy_ratio(sim))
        return sim.time - t0
    while True:
        sim.step(chunk)
        if progress is not None:
            progress(sim.time - t0, kinetic_energy_ratio(sim))
        if at_rest(sim, since=t0):
            return sim.time - t0
        if sim.time - t0 >= s.max_time:
            raise SimulationError(
                f"the bed is not at rest after settle.max_time = {s.max_time:g} s (kinetic energy "
                f"per particle {kinetic_energy_ratio(sim):.3g} m g d, threshold {s.ke_threshold:g})"
            )


def start_shaking(sim) -> None:
    """Step 3: lower the lid to box.size[2] and start the shaking clock at t = 0; SimulationError
    when the bed reaches above box.size[2]."""
    x = sim.state.position.to_numpy()
    r = sim.state.radius.to_numpy()
    top = float(np.max(x[:, 2] + r))
    if top > sim.box[2]:
        raise SimulationError(
            f"the bed reaches z = {top:.4g} m, above the lid at box.size[2] = {sim.box[2]:.4g} m: "
            "too many particles for the box, or not settled"
        )
    sim.start_shaking_clock(float(sim.box[2]))
