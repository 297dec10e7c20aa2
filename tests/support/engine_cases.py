"""Small configurations of the paper's material for the engine tests."""

import math

import numpy as np

from taichigran.config import Config


def small_config(**overrides) -> Config:
    """A Config with the paper's contact law in a 1 mm box; overrides as dotted keys."""
    base = {"particles.count": 2, "box.size": [1e-3, 1e-3, 1e-3], "run.dt": 1e-7}
    base.update(overrides)
    return Config().replace(base)


def sphere_mass(cfg: Config, radius: float) -> float:
    """m = rho 4/3 pi r^3 [kg]."""
    return cfg.particles.density * 4.0 / 3.0 * math.pi * radius**3


def frictional_pile(n=120, seed=5, **over):
    """A Simulation of n polydisperse frictional spheres, inserted, with random velocities and
    spins (contacts open and close, the list is rebuilt often); overrides as dotted keys."""
    from taichigran import Simulation

    cfg = small_config(**{"particles.count": n, "box.size": [0.8e-3, 0.8e-3, 1.5e-3], "run.dt": 1e-7,
                          "contact.xmu": 0.3, "wall.xmu": 0.2, "run.seed": seed,
                          "particles.polydispersity": 0.15, **over})
    sim = Simulation(cfg)
    sim.insert_particles()
    rng = np.random.default_rng(seed)
    sim.set_state(velocity=rng.normal(0, 0.05, (n, 3)), angular_velocity=rng.normal(0, 300, (n, 3)))
    return sim


TRAJECTORY_FIELDS = ("position", "velocity", "angular_velocity", "force", "torque", "orientation", "omega_integral",
                     "omega_abs_integral")


def trajectory(sim, chunks):
    """Step sim by each chunk of steps in turn; after each, the (N, 23) array of positions,
    velocities, angular velocities, forces and torques (those of the call's last force
    evaluation, which the next call's first kick uses), orientations and rotation integrals."""
    out = []
    for c in chunks:
        sim.step(c)
        s = sim.get_state()
        out.append(np.concatenate([s[k].reshape(sim.n, -1) for k in TRAJECTORY_FIELDS], axis=1))
    return out
