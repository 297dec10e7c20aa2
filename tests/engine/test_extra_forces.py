"""Extra force terms compiled into the step (taichigran.engine.extra_forces)."""

import numpy as np
import pytest
import taichi as ti

from taichigran import Simulation
from taichigran.engine.extra_forces import ExtraForce
from taichigran.errors import InputError
from support.engine_cases import small_config

vec3 = ti.types.vector(3, ti.f64)


@ti.func
def push_down(i, x, v, omega, radius, mass, t, p):
    """A constant acceleration p.dg along -z."""
    return vec3(0.0, 0.0, -mass * p.dg), vec3(0.0)


@ti.func
def drag_and_spin(i, x, v, omega, radius, mass, t, p):
    """Linear drag, a torque and a time-dependent body force (every argument used)."""
    f = -p.gamma * mass * v + mass * p.a * ti.sin(1e3 * t) + 0.0 * x + 0.0 * radius + 0.0 * ti.cast(i, ti.f64)
    return f, -p.beta * mass * radius * radius * omega


def test_a_constant_extra_force_equals_stronger_gravity():
    """m dg along -z as an extra force against g + dg, on a bed with contacts and walls, on the
    shaking clock: the same trajectory to round-off. Gravity enters before the walls, the extra
    force after them, so the sums differ in their last bits; the tolerance (1e-12 relative to the
    box size after 3000 steps) is round-off, not physics (dg alone moves the spheres by
    ~dg t^2 / 2 = 2e-10 m, 2e-7 of the box)."""
    dg = 4.0
    cfg = small_config(**{"particles.count": 40, "box.size": [0.6e-3, 0.6e-3, 1.5e-3], "run.seed": 3})
    a = Simulation(cfg, extra_forces=[ExtraForce("down", push_down, {"dg": dg})])
    b = Simulation(cfg.replace({"gravity.g": cfg.gravity.g + dg}))
    for sim in (a, b):
        sim.insert_particles()
        sim.step(1500)
        sim.start_shaking()
        sim.step(1500)
    sa, sb = a.get_state(), b.get_state()
    for s in (a, b):
        s.close()
    c = Simulation(cfg)  # without the term: visibly different (the engine of b, reused)
    c.insert_particles()
    c.step(1500)
    c.start_shaking()
    c.step(1500)
    sc = c.get_state()
    c.close()
    np.testing.assert_allclose(sa["position"], sb["position"], rtol=0, atol=1e-12 * 1.5e-3)
    np.testing.assert_allclose(sa["velocity"], sb["velocity"], rtol=0, atol=1e-12)
    assert np.abs(sc["velocity"] - sb["velocity"]).max() > 1e3 * np.abs(sa["velocity"] - sb["velocity"]).max()


def test_the_fused_cpu_schedule_and_the_per_step_schedule_agree_bitwise():
    """The terms compiled into the CPU workers' kernel give bitwise the per-step (GPU) schedule's
    trajectory, on a frictional pile whose list is rebuilt, with torques and a time-dependent term."""
    terms = [ExtraForce("drag", drag_and_spin, {"gamma": 30.0, "a": 2.0, "beta": 5.0})]
    out = []
    cfg = small_config(**{"particles.count": 300, "box.size": [0.8e-3, 0.8e-3, 4e-3], "contact.xmu": 0.3,
                          "wall.xmu": 0.2, "run.seed": 4, "particles.polydispersity": 0.15})
    for workers in (2, 0):
        sim = Simulation(cfg, extra_forces=terms)
        sim.insert_particles()
        rng = np.random.default_rng(4)
        sim.set_state(velocity=rng.normal(0, 0.05, (sim.n, 3)), angular_velocity=rng.normal(0, 300, (sim.n, 3)))
        sim.start_shaking()
        if workers and not sim.workers:
            sim.close()
            pytest.skip("no CPU worker schedule on this backend")
        sim.workers = min(workers, sim.workers) if workers else 0
        sim.step(400)
        sim.step(300)
        s = sim.get_state()
        out.append(np.hstack([s["position"], s["velocity"], s["angular_velocity"]]))
        sim.close()
    np.testing.assert_array_equal(out[0], out[1])


def test_parameters_change_live_without_recompiling():
    """Setting the term's parameter to 0 makes the next steps those of the plain engine (after the
    first half kick, which uses the forces of the previous call's last step, with dg)."""
    cfg = small_config(**{"particles.count": 1, "run.dt": 1e-6, "box.size": [2e-3, 2e-3, 4e-3]})
    x0 = np.array([[1e-3, 1e-3, 3e-3]])
    sim = Simulation(cfg, extra_forces=[ExtraForce("down", push_down, {"dg": 5.0})])
    sim.set_state(position=x0)
    sim.step(100)
    v1 = sim.get_state()["velocity"][0, 2]
    sim.set_force_parameters("down", dg=0.0)
    assert sim.force_parameters("down") == {"dg": 0.0}
    sim.step(100)
    v2 = sim.get_state()["velocity"][0, 2]
    sim.close()
    assert v1 == pytest.approx(-(cfg.gravity.g + 5.0) * 100e-6, rel=1e-9)
    assert v2 - v1 == pytest.approx(-cfg.gravity.g * 100e-6 - 5.0 * 0.5e-6, rel=1e-9)
    with pytest.raises(InputError, match="no parameter 'dh'"):
        sim2 = Simulation(cfg, extra_forces=[ExtraForce("down", push_down, {"dg": 5.0})])
        try:
            sim2.set_force_parameters("down", dh=1.0)
        finally:
            sim2.close()


def test_bad_extra_forces_are_input_errors_naming_the_term():
    def plain(i, x, v, omega, radius, mass, t, p):
        return 0

    @ti.func
    def short(i, x, v):
        return vec3(0.0), vec3(0.0)

    @ti.func
    def scalar(i, x, v, omega, radius, mass, t, p):
        return 1.0

    @ti.func
    def uses_missing(i, x, v, omega, radius, mass, t, p):
        return -p.gamma * v, vec3(0.0)

    with pytest.raises(InputError, match="hooks.a: an extra force must be a @ti.func"):
        ExtraForce("hooks.a", plain)
    with pytest.raises(InputError, match="hooks.b: an extra force takes 8 arguments"):
        ExtraForce("hooks.b", short)
    with pytest.raises(InputError, match="hooks.c: parameter gamma must be a number"):
        ExtraForce("hooks.c", push_down, {"gamma": "fast"})
    cfg = small_config()
    for name, func, params in (("hooks.d", scalar, {}), ("hooks.e", uses_missing, {"beta": 1.0})):
        with pytest.raises(InputError, match=f"{name}: the extra force does not compile"):
            Simulation(cfg, extra_forces=[ExtraForce(name, func, params)])
