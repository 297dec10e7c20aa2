"""A Simulation's checkpoint: everything a bitwise-identical continuation needs, as a flat dict
of numpy arrays and scalars (written to ``checkpoint.h5`` by :mod:`taichigran.io.checkpoint`).

Keys: ``state/<field>`` (the :mod:`~taichigran.engine.state` arrays and ``state/wall_shear``),
``neighbors/<array>`` (:meth:`NeighborList.to_numpy
<taichigran.engine.neighbors.NeighborList.to_numpy>`), the clocks (step_count, shaking_steps,
shaking, lid_height, forces_valid), the shaking and friction parameters (amplitude, frequency,
phase, xmu, wall_xmu), the container motion's and the gravity schedule's parameters
(``motion/<name>``, ``gravity/<name>``: their ``parameters()``), n and the random generator's
state (rng_state, its repr as bytes). A checkpoint without ``motion/`` keys (written before
they existed) restores amplitude, frequency and phase.
"""

import ast

import numpy as np

from ..errors import InputError


def get_checkpoint(sim) -> dict:
    """The checkpoint dict of ``sim``."""
    ck = {f"state/{k}": v for k, v in sim.state.to_numpy().items()}
    ck["state/wall_shear"] = sim.state.wall_shear.to_numpy()
    ck.update({f"neighbors/{k}": v for k, v in sim.nlist.to_numpy().items()})
    ck.update(
        step_count=sim.step_count, shaking_steps=sim.shaking_steps, shaking=int(sim.shaking),
        lid_height=sim.lid_height, forces_valid=int(sim._forces_valid),
        amplitude=sim.motion.amplitude, frequency=sim.motion.frequency, phase=sim.motion.phase,
        xmu=sim.cfg.contact.xmu, wall_xmu=sim.cfg.wall.xmu, n=sim.n,
        rng_state=np.frombuffer(repr(sim._rng.bit_generator.state).encode(), dtype=np.uint8),
    )
    ck.update({f"motion/{k}": float(v) for k, v in sim.motion.parameters().items()})
    ck.update({f"gravity/{k}": np.asarray(v) for k, v in sim.gravity.parameters().items()})
    return ck


def set_checkpoint(sim, ck: dict) -> None:
    """Restore a :func:`get_checkpoint` dict into ``sim`` (same particle count; the neighbour
    rows are refitted when they were written with another skin or list capacity)."""
    n = sim.n
    if int(ck["n"]) != n:
        raise InputError(f"checkpoint holds {int(ck['n'])} particles, the config {n}")
    neighbors = {k.split("/", 1)[1]: v for k, v in ck.items() if k.startswith("neighbors/")}
    if neighbors["partner"].shape != (n, sim.nlist.capacity):
        neighbors = sim.nlist.repack_rows(neighbors, ck["state/position"], ck["state/radius"])
    sim.state.load({k.split("/", 1)[1]: v for k, v in ck.items()
                    if k.startswith("state/") and k != "state/wall_shear"})
    sim.state.wall_shear.from_numpy(np.ascontiguousarray(ck["state/wall_shear"]))
    sim.state.wall_sheared.fill(-1)  # any wall may hold a history until the next force evaluation
    sim.nlist.load(neighbors)
    sim._restore_clocks(step_count=int(ck["step_count"]), shaking_steps=int(ck["shaking_steps"]),
                        shaking=bool(int(ck["shaking"])), lid_height=float(ck["lid_height"]),
                        forces_valid=bool(int(ck["forces_valid"])))
    motion = {k.split("/", 1)[1]: float(v) for k, v in ck.items() if k.startswith("motion/")}
    if not motion:
        motion = {k: float(ck[k]) for k in ("amplitude", "frequency", "phase")}
    sim.set_shaking(**motion)
    gravity = {k.split("/", 1)[1]: np.asarray(v) for k, v in ck.items() if k.startswith("gravity/")}
    if gravity:
        sim.gravity.set_parameters(**gravity)
    sim.set_friction(float(ck["xmu"]), float(ck["wall_xmu"]))
    sim._rng.bit_generator.state = ast.literal_eval(bytes(np.asarray(ck["rng_state"], dtype=np.uint8)).decode())
