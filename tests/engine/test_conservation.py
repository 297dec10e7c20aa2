"""Conservation laws of the undamped, frictionless system."""

import numpy as np

from taichigran import Simulation
from support.engine_cases import small_config


def elastic_energy(s, cfg, lo, hi):
    """Potential energy [J] of the Hookean springs: 1/2 kn delta^2 (pairs and walls)."""
    x, r = s["position"], s["radius"]
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=-1)
    overlap = (r[:, None] + r[None, :]) - d
    np.fill_diagonal(overlap, 0)
    e = 0.25 * cfg.contact.kn * np.sum(np.clip(overlap, 0, None) ** 2)  # each pair counted twice
    for axis in range(3):
        e += 0.5 * cfg.wall.kn * np.sum(np.clip(r - (x[:, axis] - lo[axis]), 0, None) ** 2)
        e += 0.5 * cfg.wall.kn * np.sum(np.clip(r - (hi[axis] - x[:, axis]), 0, None) ** 2)
    return e


def total_energy(sim):
    s = sim.get_state()
    lo, hi = sim.container_bounds()
    return sum(sim.kinetic_energy()) + elastic_energy(s, sim.cfg, lo, hi)


def dense_gas(n, dt, seed=3):
    cfg = small_config(**{
        "particles.count": n, "box.size": [0.75e-3, 0.75e-3, 0.75e-3], "run.dt": dt, "run.seed": seed,
        "gravity.g": 0.0, "contact.gamma_n": 0.0, "contact.gamma_t": 0.0, "wall.gamma_n": 0.0,
        "wall.gamma_t": 0.0, "particles.polydispersity": 0.1,
    })
    sim = Simulation(cfg)
    sim.insert_particles()
    rng = np.random.default_rng(seed)
    sim.set_state(velocity=rng.normal(0, 0.05, (n, 3)))
    return sim


def order_of(dts, errors):
    """Least-squares slope of log(error) against log(dt)."""
    return np.polyfit(np.log(dts), np.log(errors), 1)[0]


def test_collision_energy_error_is_second_order_in_dt():
    """Undamped head-on collisions: |E_after / E_before - 1|, averaged over where the contact
    starts within a time step (the error of one collision depends on that phase), ~ dt^2."""
    dts = [4e-7, 2e-7, 1e-7]
    errors = []
    for dt in dts:
        cfg = small_config(**{"gravity.g": 0.0, "run.dt": dt, "contact.gamma_n": 0.0})
        per_phase = []
        sim = Simulation(cfg)
        for phase in np.arange(16) / 16:
            r, c, v0 = cfg.particles.diameter / 2, 5e-4, 0.05
            gap = phase * dt * v0  # the spheres touch after phase * dt
            sim.set_state(position=np.array([[c - r - gap, c, c], [c + r + gap, c, c]]),
                          velocity=np.array([[v0, 0, 0], [-v0, 0, 0]]))
            e0 = sum(sim.kinetic_energy())
            sim.step(int(round(6e-5 / dt)))  # > 3 contact times: the collision is over
            per_phase.append(abs(sum(sim.kinetic_energy()) / e0 - 1))
        errors.append(np.mean(per_phase))
    assert errors[-1] < 5e-5
    assert 1.6 < order_of(dts, errors) < 2.4


def test_energy_conserved_to_second_order_in_a_dense_box_of_colliding_spheres():
    """Many simultaneous contacts (pairs and walls), no damping, friction or gravity: the RMS
    energy error over the run falls as dt^2 once dt resolves a contact well (t_c / dt >~ 200;
    at coarser dt each contact's onset, at a random phase of the step, adds a lower-order part:
    2e-7 -> 5e-8 s measures order ~1.5)."""
    dts = [1e-7, 5e-8, 2.5e-8]
    errors = []
    for dt in dts:
        sim = dense_gas(100, dt)
        e0 = total_energy(sim)
        rel = []
        for _ in range(100):
            sim.step(int(round(2e-7 / dt)))
            rel.append((total_energy(sim) - e0) / e0)
        errors.append(np.sqrt(np.mean(np.square(rel))))
    assert sim.nlist.rebuilds >= 1
    assert errors[-1] < 1e-7
    assert 1.6 < order_of(dts, errors) < 2.4


def test_pair_forces_conserve_momentum_to_roundoff():
    """Away from the walls and without gravity, only pair forces act: P is constant."""
    n = 40
    cfg = small_config(**{"particles.count": n, "box.size": [2e-3, 2e-3, 2e-3], "gravity.g": 0.0,
                          "contact.xmu": 0.3, "run.dt": 1e-7, "particles.polydispersity": 0.2})
    sim = Simulation(cfg)
    rng = np.random.default_rng(7)
    r = sim.get_state()["radius"]
    # a compact blob in the middle (a jittered lattice with small overlaps), moving and spinning
    grid = np.stack(np.meshgrid(*[np.arange(4)] * 3, indexing="ij"), -1).reshape(-1, 3)[:n]
    x = 1e-3 + (grid - 1.5) * 0.95 * 2 * r.max() + rng.uniform(-2e-6, 2e-6, (n, 3))
    v = rng.normal(0, 0.01, (n, 3))
    w = rng.normal(0, 100.0, (n, 3))
    sim.set_state(position=x, velocity=v, angular_velocity=w)
    m = sim.get_state()["mass"]
    p0 = (m[:, None] * v).sum(axis=0)
    scale = np.abs(m[:, None] * v).sum()
    sim.step(1)
    assert np.abs(sim.get_state()["force"]).max() > 0  # the blob starts in contact
    for _ in range(5):
        sim.step(200)
        s = sim.get_state()
        p = (s["mass"][:, None] * s["velocity"]).sum(axis=0)
        assert np.abs(p - p0).max() < 1e-13 * scale
        assert np.abs(s["force"].sum(axis=0)).max() <= 1e-12 * np.abs(s["force"]).sum()
    assert sim.wall_forces().any() == False  # noqa: E712  (no wall touched)
