"""A tiny preset-driven run started from a LAMMPS data file whose atom ids are random in space,
for the tests of the engine's internal order (every output must be in id order)."""

from __future__ import annotations

import math

import numpy as np

from taichigran.config import Config

from .hdf5 import h5_tree

L = 8e-4  # [m] the container's edge


def lammps_shuffled_run(folder, monkeypatch, policy) -> dict:
    """Run 60 spheres for 2,000 steps of 1 us from a data file (ids in random spatial order, moving
    at ~0.2 m/s: they collide)
    with the engine's reorder policy ``policy``; returns ``trajectory`` (every dataset of
    trajectory.h5 by path), ``input_position`` (N,3) [m] (the file's, by id) and ``reorders``."""
    from taichigran.engine import simulation as simulation_module
    from taichigran.io import lammps as lmp_io
    from taichigran.run.runner import Run

    rng = np.random.default_rng(2)
    n = 60
    radius = rng.uniform(6.3e-5, 7.7e-5, n)  # d = 140 um +- 10 %: particles.polydispersity = 0.1
    side = np.arange(4) * 2e-4 + 1e-4
    grid = np.stack(np.meshgrid(side, side, side, indexing="ij"), axis=-1).reshape(-1, 3)
    position = grid[rng.permutation(len(grid))[:n]] + rng.uniform(-1e-5, 1e-5, (n, 3))  # ids random in space
    state = dict(position=position, velocity=rng.normal(0, 0.2, (n, 3)), angular_velocity=rng.normal(0, 1000.0, (n, 3)),
                 radius=radius, mass=1600.0 * 4.0 / 3.0 * math.pi * radius**3)
    cfg = Config().replace({
        "particles.count": n, "particles.polydispersity": 0.1, "box.size": [L, L, L], "run.dt": 1e-6, "run.threads": 1, "shaking.duration": 2e-3,
        "output.frame_interval": 5e-4, "output.observable_interval": 5e-4, "output.msd_waiting_times": [0.0],
        "output.msd_per_particle_lags": [5e-4], "output.analyze": False, "contact.xmu": 0.1,
    })
    folder.mkdir(parents=True, exist_ok=True)
    lmp_io.write_data(folder / "bed.data", state, cfg, box=[[0.0, L], [0.0, L], [0.0, L]])
    made = []
    original = simulation_module.Simulation.__init__

    def init(self, *args, **kwargs):
        original(self, *args, **kwargs)
        self.reorder_policy = policy
        made.append(self)

    monkeypatch.setattr(simulation_module.Simulation, "__init__", init)
    try:
        Run.create(cfg.replace({"initial.from": str(folder / "bed.data")}), folder / "run", quiet=True).execute()
    finally:
        monkeypatch.undo()
    return {"trajectory": h5_tree(folder / "run" / "trajectory.h5"), "input_position": position,
            "reorders": sum(s.reorders for s in made)}
