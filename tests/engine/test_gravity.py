"""The gravity schedule g(t): a constant piecewise schedule is the constant g bitwise; switched
to zero, a resting bed lifts off the floor at the speed its compressed wall contacts give it; a
user @ti.func is compiled in."""

import math
import textwrap

import numpy as np
import pytest

from taichigran import Simulation
from taichigran.engine.gravity import FunctionGravity, load_function
from taichigran.errors import InputError
from support.engine_cases import small_config, sphere_mass
from support.small_box import small_box


def _start(sim, state):
    sim.start_shaking()
    sim.set_state(position=state["position"], velocity=state["velocity"],
                  angular_velocity=state["angular_velocity"], radius=state["radius"], mass=state["mass"])


def test_a_constant_piecewise_schedule_is_the_constant_g_bitwise_and_survives_a_checkpoint():
    cfg, state = small_box()
    piecewise = cfg.replace({"gravity.schedule": "piecewise", "gravity.times": [0.0], "gravity.values": [9.81]})
    runs = []
    for c in (cfg, piecewise):
        sim = Simulation(c)
        _start(sim, state)
        sim.step(150)
        runs.append(sim.get_state())
        if c is piecewise:
            ck = sim.get_checkpoint()
            assert "gravity/values" in ck
            sim.step(150)
            ref = sim.get_state()
            sim.gravity.set_parameters(times=[0.0], values=[[0.0, 0.0, 0.0]])  # overwritten by the checkpoint
            sim.set_checkpoint(ck)
            sim.step(150)
            np.testing.assert_array_equal(sim.get_state()["position"], ref["position"])
        sim.close()
    for key in ("position", "velocity", "angular_velocity"):
        np.testing.assert_array_equal(runs[0][key], runs[1][key])


def _rebound_speed(k, gamma, m, depth):
    """Exit speed [m/s] of a sphere released at rest from a wall contact compressed by ``depth``
    [m] (spring k [N/m], dashpot m gamma [1/s]; no gravity): the damped oscillator
    xi'' = -(k/m) xi - gamma xi', xi(0) = -depth, xi'(0) = 0, at its first zero."""
    w0 = math.sqrt(k / m)
    wd = math.sqrt(w0**2 - gamma**2 / 4)
    a, b = -depth, -gamma * depth / (2 * wd)
    # xi = exp(-gamma t / 2) (a cos wd t + b sin wd t) = 0 at tan(wd t) = -a / b
    t = (math.atan2(-a, b) % math.pi) / wd
    e = math.exp(-gamma * t / 2)
    return e * ((-gamma / 2) * (a * math.cos(wd * t) + b * math.sin(wd * t))
                + wd * (-a * math.sin(wd * t) + b * math.cos(wd * t)))


def test_gravity_switched_to_zero_lifts_a_resting_layer_at_its_contact_rebound_speed():
    """Four spheres rest on the floor, each sunk by its static compression m g / kn. When g drops
    to 0 at t_s the wall springs push them off: the centre of mass leaves at the exit speed of the
    damped wall contact released from that compression (analytic, to the O((omega dt)^2) error of
    velocity Verlet), and the layer then floats at that constant speed (no force left)."""
    g, dt = 9.81, 1e-8
    t_switch = 2000 * dt  # the shaking clock reads exactly this at step 2000
    cfg = small_config(**{"particles.count": 4, "run.dt": dt, "shaking.amplitude": 0.0,
                          "gravity.schedule": "piecewise", "gravity.times": [0.0, t_switch],
                          "gravity.values": [g, 0.0]})
    r = cfg.particles.diameter / 2
    m = sphere_mass(cfg, r)
    depth = m * g / cfg.wall.kn
    xy = [(2.5e-4, 2.5e-4), (7.5e-4, 2.5e-4), (2.5e-4, 7.5e-4), (7.5e-4, 7.5e-4)]
    sim = Simulation(cfg)
    sim.start_shaking()
    sim.set_state(position=np.array([[x, y, r - depth] for x, y in xy]))
    sim.step(1999)
    resting = sim.get_state()
    assert np.abs(resting["velocity"]).max() < 1e-12  # at rest under g: the spring holds the weight
    np.testing.assert_array_equal(sim.gravity_now(), [0.0, 0.0, -g])
    sim.step(1)  # its forces are those of t_s: no gravity
    np.testing.assert_array_equal(sim.gravity_now(), [0.0, 0.0, 0.0])
    sim.step(4000)  # 40 us: longer than the release (a quarter period, ~8 us)
    s = sim.get_state()
    expected = _rebound_speed(cfg.wall.kn, cfg.wall.gamma_n, m, depth)
    vz = s["velocity"][:, 2]
    assert vz.mean() == pytest.approx(expected, rel=1e-3)
    assert np.all(s["position"][:, 2] > r)  # off the floor
    sim.step(1000)
    np.testing.assert_array_equal(sim.get_state()["velocity"], s["velocity"])  # floating freely
    sim.close()


GRAVITY_MODULE = '''
import taichi as ti

vec3 = ti.types.vector(3, ti.f64)


@ti.func
def swinging(t):
    """g tilted by a slowly growing angle in the xz plane (|g| = 9.81)."""
    return 9.81 * vec3(ti.sin(10.0 * t), 0.0, -ti.cos(10.0 * t))


def plain(t):
    return (0.0, 0.0, -9.81)
'''


def test_a_user_gravity_function_is_compiled_and_a_plain_python_one_refused(tmp_path):
    (tmp_path / "mygravity.py").write_text(textwrap.dedent(GRAVITY_MODULE))
    schedule = FunctionGravity(load_function("mygravity.py:swinging", str(tmp_path)))
    np.testing.assert_allclose(schedule.value(0.05), 9.81 * np.array([math.sin(0.5), 0.0, -math.cos(0.5)]),
                               rtol=1e-14)
    with pytest.raises(InputError, match="not a @ti.func"):
        load_function("mygravity.py:plain", str(tmp_path))
