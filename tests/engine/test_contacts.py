"""Contact law against the analytic damped oscillator (docs/model.md section 2: contact law)."""

import math

import numpy as np
import pytest

from taichigran import Simulation
from support.engine_cases import small_config, sphere_mass


def damped_oscillator(k, gamma, m_eff):
    """Contact time and restitution of m x'' = -k x - m gamma x' started at x = 0."""
    omega0 = math.sqrt(k / m_eff)
    omega_d = math.sqrt(omega0**2 - 0.25 * gamma**2)
    t_c = math.pi / omega_d
    return t_c, math.exp(-0.5 * gamma * t_c)


def run_collision(sim, approach, overlap_fn, max_steps):
    """Step one at a time; return (contact time, final approach speed)."""
    touching = 0
    started = False
    for _ in range(max_steps):
        sim.step(1)
        s = sim.get_state()
        if overlap_fn(s) > 0:
            started = True
            touching += 1
        elif started:
            break
    return touching * sim.dt, approach(sim.get_state())


@pytest.mark.parametrize("v0", [0.05, 0.2])
def test_head_on_pair_restitution_and_contact_time(v0):
    cfg = small_config(**{"gravity.g": 0.0, "run.dt": 1e-8})
    sim = Simulation(cfg)
    r = cfg.particles.diameter / 2
    c = 5e-4
    gap = 1e-7
    x = np.array([[c - r - gap, c, c], [c + r + gap, c, c]])
    v = np.array([[v0 / 2, 0, 0], [-v0 / 2, 0, 0]])
    sim.set_state(position=x, velocity=v, angular_velocity=np.zeros((2, 3)))
    m_eff = sphere_mass(cfg, r) / 2
    t_c, e = damped_oscillator(cfg.contact.kn, cfg.contact.gamma_n, m_eff)

    def overlap(s):
        return 2 * r - np.linalg.norm(s["position"][0] - s["position"][1])

    def separation_speed(s):
        return s["velocity"][1, 0] - s["velocity"][0, 0]

    t_meas, v_after = run_collision(sim, separation_speed, overlap, 10000)
    assert t_meas == pytest.approx(t_c, rel=2e-3)
    assert v_after / v0 == pytest.approx(e, rel=1e-3)
    # head-on and frictionless: no spin, no sideways motion
    s = sim.get_state()
    assert np.all(s["angular_velocity"] == 0)
    assert np.abs(s["velocity"][:, 1:]).max() == 0


def test_sphere_on_wall_restitution_and_contact_time():
    cfg = small_config(**{"particles.count": 1, "gravity.g": 0.0, "run.dt": 1e-8})
    sim = Simulation(cfg)
    r = cfg.particles.diameter / 2
    v0 = 0.1
    sim.set_state(position=np.array([[5e-4, 5e-4, r + 1e-7]]), velocity=np.array([[0, 0, -v0]]),
                  angular_velocity=np.zeros((1, 3)))
    t_c, e = damped_oscillator(cfg.wall.kn, cfg.wall.gamma_n, sphere_mass(cfg, r))
    t_meas, v_after = run_collision(sim, lambda s: s["velocity"][0, 2], lambda s: r - s["position"][0, 2], 10000)
    assert t_meas == pytest.approx(t_c, rel=2e-3)
    assert v_after / v0 == pytest.approx(e, rel=1e-3)


def test_sliding_sphere_reaches_rolling_at_five_sevenths():
    """A sphere launched sliding on a frictional floor ends rolling with v = 5/7 v0."""
    cfg = small_config(**{"particles.count": 1, "wall.xmu": 0.5, "run.dt": 1e-7, "box.size": [4e-3, 1e-3, 1e-3]})
    sim = Simulation(cfg)
    r = cfg.particles.diameter / 2
    m = sphere_mass(cfg, r)
    z_eq = r - m * cfg.gravity.g / cfg.wall.kn  # resting overlap
    v0 = 0.02
    sim.set_state(position=np.array([[5e-4, 5e-4, z_eq]]), velocity=np.array([[v0, 0, 0]]),
                  angular_velocity=np.zeros((1, 3)))
    t_slide = 2 * v0 / (7 * cfg.wall.xmu * cfg.gravity.g)
    sim.step(int(1.5 * t_slide / cfg.run.dt))
    s = sim.get_state()
    v, w = s["velocity"][0], s["angular_velocity"][0]
    # sliding along +x on the floor spins the sphere about +y; rolling: v_x = omega_y r
    assert v[0] == pytest.approx(5 / 7 * v0, rel=5e-3)
    assert w[1] * r == pytest.approx(v[0], rel=5e-3)
    assert abs(v[1]) < 1e-12 and abs(w[0]) < 1e-9 and abs(w[2]) < 1e-9
    # while it slid, the friction force was the Coulomb limit xmu m g: v(t) = v0 - xmu g t
    sim2 = Simulation(cfg)
    sim2.set_state(position=np.array([[5e-4, 5e-4, z_eq]]), velocity=np.array([[v0, 0, 0]]),
                   angular_velocity=np.zeros((1, 3)))
    t_half = 0.5 * t_slide
    sim2.step(int(t_half / cfg.run.dt))
    assert sim2.get_state()["velocity"][0, 0] == pytest.approx(v0 - cfg.wall.xmu * cfg.gravity.g * t_half, rel=2e-3)


def test_frictionless_contact_applies_no_torque():
    """xmu = 0: F_t = 0, so an oblique collision of spinning spheres leaves their spins unchanged."""
    cfg = small_config(**{"gravity.g": 0.0, "run.dt": 1e-8})
    sim = Simulation(cfg)
    r = cfg.particles.diameter / 2
    x = np.array([[4e-4, 5e-4, 5e-4], [4e-4 + 1.6 * r, 5e-4 + 1.1 * r, 5e-4]])
    v = np.array([[0.1, 0, 0], [-0.1, 0, 0]])
    w = np.array([[100.0, -50.0, 30.0], [0.0, 20.0, -10.0]])
    sim.set_state(position=x, velocity=v, angular_velocity=w)
    sim.step(4000)
    s = sim.get_state()
    assert np.array_equal(s["angular_velocity"], w)
    assert np.abs(s["velocity"][:, 1]).max() > 1e-3  # they did collide (obliquely)


def test_the_sliding_hint_chooses_the_code_path_never_the_result():
    """The Coulomb rescaling has two forms, a branch (contacts that stuck last time) and
    selections (those that slid, by the per-slot hint nlist.slid): forcing every contact through
    either form gives the trajectory of the hinted run, bitwise, in a lattice of spinning spheres
    0.5 % overlapped, where the sliding contacts go from a fifth to two thirds of them."""
    from support.engine_cases import frictional_pile, trajectory

    runs, sliding = {}, []
    for forced in (None, 0, 1):
        sim = frictional_pile(n=125, seed=11, **{"particles.polydispersity": 0.0})
        d = 2.0 * sim.get_state()["radius"][0]
        g = np.arange(5) * 0.995 * d + 0.6 * d
        rng = np.random.default_rng(1)
        sim.set_state(position=np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3),
                      velocity=rng.normal(0, 0.05, (125, 3)), angular_velocity=rng.normal(0, 3e3, (125, 3)))
        out = []
        for _ in range(50):
            if forced is not None:
                sim.nlist.slid.fill(forced)
            out += trajectory(sim, [1])
            if forced is None:
                sliding.append(int(sim.nlist.slid.to_numpy().sum()))
        runs[forced] = np.array(out)
    contacts = 300  # the lattice's nearest neighbours, all touching
    assert 0.1 * contacts < sliding[0] and sliding[-1] < 0.9 * contacts and sliding[-1] > 0.5 * contacts
    assert np.array_equal(runs[0], runs[None])
    assert np.array_equal(runs[1], runs[None])
