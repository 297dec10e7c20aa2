"""Protocol: insertion, settling, a bed at rest, shaking."""

import numpy as np
import pytest

from taichigran import Simulation
from taichigran.errors import InputError
from support.engine_cases import small_config, sphere_mass


def test_insertion_is_random_and_non_overlapping():
    cfg = small_config(**{"particles.count": 300, "particles.polydispersity": 0.2, "box.size": [1e-3, 1e-3, 1e-3]})
    sim = Simulation(cfg)
    sim.insert_particles()
    s = sim.get_state()
    x, r = s["position"], s["radius"]
    d = np.linalg.norm(x[:, None] - x[None], axis=-1) + np.eye(len(r))
    assert np.all(d >= r[:, None] + r[None, :])
    assert np.all(x[:, :2] >= r[:, None]) and np.all(x[:, :2] <= 1e-3 - r[:, None])
    assert r.min() >= 0.8 * 70e-6 and r.max() <= 1.2 * 70e-6 and r.std() > 0
    # the same seed gives the same packing, another seed another
    again = Simulation(cfg)
    again.insert_particles()
    assert np.array_equal(again.get_state()["position"], x)
    other = Simulation(cfg.replace({"run.seed": 2}))
    other.insert_particles()
    assert not np.array_equal(other.get_state()["position"], x)


def test_settled_bed_weight_rests_on_the_floor():
    # a frictionless bed comes to rest after 0.2-1.4 s here, depending on the seed and on the
    # round-off of the summation order (six seeds, docs/performance.md 2026-12-23): give it 2 s
    cfg = small_config(**{"particles.count": 250, "box.size": [1e-3, 1e-3, 1.5e-3], "run.dt": 5e-7,
                          "settle.ke_threshold": 1e-9, "settle.max_time": 2.0})
    sim = Simulation(cfg)
    sim.insert_particles()
    t = sim.settle()
    assert t > 0.0
    weight = sim.get_state()["mass"].sum() * cfg.gravity.g
    # momentum balance: averaged over a while (the bed still breathes a little), the floor
    # carries the weight
    samples = []
    for _ in range(20):
        sim.step(200)
        samples.append(sim.wall_forces())
    f = np.mean(samples, axis=0)
    assert f[4, 2] == pytest.approx(-weight, rel=1e-4)  # the particles push the floor down
    assert np.abs(f[5]).max() == 0.0  # nothing touches the (raised) lid
    # frictionless side walls carry no vertical load
    assert np.abs(f[:4, 2]).max() == 0.0
    assert sim.coordination_number() > 3.0


@pytest.mark.parametrize("gamma, lifts", [(0.8, False), (1.25, True)])
def test_single_sphere_lifts_off_only_above_gamma_one(gamma, lifts):
    cfg = small_config(**{"particles.count": 1, "shaking.frequency": 100.0, "run.dt": 1e-7})
    omega = 2 * np.pi * cfg.shaking.frequency
    amplitude = gamma * cfg.gravity.g / omega**2
    cfg = cfg.replace({"shaking.amplitude": amplitude, "shaking.phase": 0.0})
    sim = Simulation(cfg)
    r = cfg.particles.diameter / 2
    z_eq = r - sphere_mass(cfg, r) * cfg.gravity.g / cfg.wall.kn
    sim.set_state(position=np.array([[5e-4, 5e-4, z_eq]]))
    sim.start_shaking()
    # move with the container from the start (w'(0) = A omega), so no kick starts the test
    sim.set_state(velocity=np.array([[0, 0, amplitude * omega]]))
    max_gap = -1.0
    for _ in range(200):  # two periods
        sim.step(500)
        lo, _ = sim.container_bounds()
        max_gap = max(max_gap, sim.get_state()["position"][0, 2] - r - lo[2])
    assert (max_gap > 1e-7) == lifts
    if not lifts:
        assert max_gap < 0  # always in contact


def test_unstable_time_step_is_refused_with_the_limit():
    cfg = small_config(**{"run.dt": 2e-5})
    m = sphere_mass(cfg, cfg.particles.diameter / 2)
    omega = np.sqrt(cfg.wall.kn / m)  # the stiffest normal spring: a sphere on a wall
    zeta = cfg.wall.gamma_n / (2 * omega)
    limit = 2 / omega * (np.sqrt(1 + zeta**2) - zeta)
    with pytest.raises(InputError, match=rf"run.dt = 2e-05 s is unstable: the wall normal spring needs dt < {limit:.3g} s"):
        Simulation(cfg)
    # with wall friction the tangential spring (7/2 kt, rotation included) is far stiffer
    omega_t = np.sqrt(3.5 * cfg.wall.kt / m)
    zeta_t = 3.5 * cfg.wall.gamma_t / (2 * omega_t)
    limit_t = 2 / omega_t * (np.sqrt(1 + zeta_t**2) - zeta_t)
    with pytest.raises(InputError, match=rf"wall tangential spring needs dt < {limit_t:.3g} s"):
        Simulation(small_config(**{"run.dt": 1e-6, "wall.xmu": 0.1}))
    Simulation(small_config(**{"run.dt": 0.9 * limit_t, "wall.xmu": 0.1}))
    Simulation(small_config(**{"run.dt": 0.9 * limit}))  # frictionless: stable


def test_a_2000_particle_box_inserts_settles_and_shakes():
    cfg = small_config(**{"particles.count": 2000, "box.size": [2e-3, 2e-3, 2e-3], "run.dt": 1e-6,
                          "shaking.amplitude": 3e-5})
    sim = Simulation(cfg)
    sim.insert_particles()
    sim.settle()
    sim.start_shaking()
    sim.step(5000)  # half a period at 100 Hz
    s = sim.get_state()
    assert s["shaking_time"] == pytest.approx(5e-3)
    assert s["container_offset"] == pytest.approx(cfg.shaking.amplitude * np.sin(np.pi), abs=1e-12)
    lo, hi = sim.container_bounds()
    assert np.all(s["position"] > lo) and np.all(s["position"] < hi)
    assert s["position"][:, 2].max() < 2e-3
