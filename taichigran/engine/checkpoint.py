"""A Simulation's checkpoint: everything a bitwise-identical continuation needs, as a flat dict
of numpy arrays and scalars (written to ``checkpoint.h5`` by :mod:`taichigran.io.checkpoint`).

Keys: ``state/<field>`` (the :mod:`~taichigran.engine.state` arrays and ``state/wall_shear``),
``neighbors/<array>`` (:meth:`NeighborList.to_numpy
<taichigran.engine.neighbors.NeighborList.to_numpy>`), the clocks (step_count, shaking_steps,
shaking, lid_height, forces_valid), the shaking and friction parameters (amplitude, frequency,
phase, xmu, wall_xmu), the container motion's and the gravity schedule's parameters
(``motion/<name>``, ``gravity/<name>``: their ``parameters()``), n and the random generator's
state (rng_state, its repr as bytes), and the engine's row order
(:mod:`~taichigran.engine.ordering`): ``order/ids`` (the particle id of each row),
``order/reference_spread`` and ``order/reorders``. A checkpoint without ``motion/`` keys
(written before they existed) restores amplitude, frequency and phase.

All per-particle arrays are in particle id order, and ``neighbors/partner`` holds ids; a pair's
shear history is in the slot of its owner, the particle of the lower row (``order/ids``), so a
restore puts the rows back in the same order and continues bitwise. A checkpoint without
``order/ids`` (written before the engine kept an order) is taken as in row order and reordered.
"""

import ast

import numpy as np

from ..errors import InputError


def get_checkpoint(sim) -> dict:
    """The checkpoint dict of ``sim``."""
    order = sim._order
    ck = {f"state/{k}": order.to_ids(v) for k, v in sim.state.to_numpy().items()}
    ck["state/wall_shear"] = order.to_ids(sim.state.wall_shear.to_numpy())
    neighbors = sim.nlist.to_numpy()
    neighbors["partner"] = order.ids[neighbors["partner"]].astype(np.int32)
    for k in ("partner", "shear", "count", "x_ref"):
        neighbors[k] = order.to_ids(neighbors[k])
    ck.update({f"neighbors/{k}": v for k, v in neighbors.items()})
    ck["order/ids"] = order.ids.copy()
    ck["order/reference_spread"] = order.reference_spread
    ck["order/reorders"] = order.reorders
    ck.update(
        step_count=sim.step_count, shaking_steps=sim.shaking_steps, shaking=int(sim.shaking),
        lid_height=sim.lid_height, forces_valid=int(sim._forces_valid),
        amplitude=sim.motion.amplitude, frequency=sim.motion.frequency, phase=sim.motion.phase,
        xmu=sim.cfg.contact.xmu, wall_xmu=sim.cfg.wall.xmu, n=sim.n,
        rng_state=np.frombuffer(repr(sim.rng.bit_generator.state).encode(), dtype=np.uint8),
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
    order = sim._order
    in_order = "order/ids" in ck
    order.set_ids(ck["order/ids"] if in_order else np.arange(n), float(ck.get("order/reference_spread", -1.0)))
    order.reorders = int(ck.get("order/reorders", 0))
    neighbors = {k.split("/", 1)[1]: v for k, v in ck.items() if k.startswith("neighbors/")}
    for k in ("partner", "shear", "count", "x_ref"):
        neighbors[k] = order.to_rows(np.asarray(neighbors[k]))
    neighbors["partner"] = order.rows[neighbors["partner"]].astype(np.int32)
    state = {k.split("/", 1)[1]: order.to_rows(np.asarray(v)) for k, v in ck.items() if k.startswith("state/")}
    if neighbors["partner"].shape != (n, sim.nlist.capacity):
        neighbors = sim.nlist.repack_rows(neighbors, state["position"], state["radius"])
    sim.state.wall_shear.from_numpy(np.ascontiguousarray(state.pop("wall_shear")))
    sim.state.load(state)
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
    sim.rng.bit_generator.state = ast.literal_eval(bytes(np.asarray(ck["rng_state"], dtype=np.uint8)).decode())
    if not in_order and sim._keeps_order():
        sim.reorder()
