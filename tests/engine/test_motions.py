"""The container motions of ``[shaking] kind``: each built-in's ``@ti.func`` is its Python law
and its velocity the derivative of its offset; a user class equal to the sinusoid reproduces the
built-in run bitwise; horizontal shaking moves the x walls; a checkpoint carries the motion."""

import math
import textwrap

import numpy as np
import pytest
import taichi as ti

from taichigran import Simulation
from taichigran.engine.motions import BUILT_IN
from support.engine_cases import small_config
from support.small_box import small_box

KINDS = {
    "sine": dict(amplitude=3e-5, frequency=100.0, phase=0.3),
    "horizontal": dict(amplitude=2e-5, frequency=80.0, phase=-0.2),
    "two-frequency": dict(amplitude=2e-5, frequency=100.0, phase=0.1, amplitude2=1e-5, frequency2=230.0, phase2=0.7),
    "taps": dict(amplitude=5e-5, tap_duration=2e-3, tap_period=1e-2),
    "ramp": dict(amplitude=1e-5, frequency=100.0, phase=0.4, amplitude_end=3e-5, ramp_time=0.02),
}


@ti.kernel
def _evaluate(motion: ti.template(), t: ti.types.ndarray(), w: ti.types.ndarray(), wv: ti.types.ndarray()):
    for k in range(t.shape[0]):
        w[k] = motion.offset(t[k])
        wv[k] = motion.velocity(t[k])


def evaluate(motion, t):
    """(w, w') of the motion's @ti.func at the times t (numpy)."""
    t = np.ascontiguousarray(t, dtype=np.float64)
    w, wv = np.zeros_like(t), np.zeros_like(t)
    _evaluate(motion, t, w, wv)
    return w, wv


def _edges(kind, p):
    """The times [s] where w' jumps or has a kink (finite differences skip them)."""
    if kind == "taps":
        k = np.arange(8)
        return np.concatenate([k * p["tap_period"], k * p["tap_period"] + p["tap_duration"]])
    if kind == "ramp":
        return np.array([p["ramp_time"]])
    return np.zeros(0)


@pytest.mark.parametrize("kind", list(KINDS))
def test_the_ti_func_is_the_python_law_and_its_velocity_the_derivative(kind):
    p = KINDS[kind]
    motion = BUILT_IN[kind](**p)
    t = np.sort(np.random.default_rng(3).uniform(0.0, 0.05, 400))
    w, wv = evaluate(motion, t)
    w_py = np.array([motion.offset_py(s) for s in t])
    wv_py = np.array([motion.velocity_py(s) for s in t])
    peak_w, peak_v = np.abs(w_py).max(), np.abs(wv_py).max()
    assert peak_w > 0 and peak_v > 0
    np.testing.assert_allclose(w, w_py, rtol=0, atol=1e-14 * peak_w)
    np.testing.assert_allclose(wv, wv_py, rtol=0, atol=1e-13 * peak_v)
    h = 1e-9
    smooth = np.array([np.all(np.abs(_edges(kind, p) - s) > 10 * h) for s in t])
    numeric = np.array([(motion.offset_py(s + h) - motion.offset_py(s - h)) / (2 * h) for s in t[smooth]])
    np.testing.assert_allclose(wv_py[smooth], numeric, rtol=0, atol=1e-5 * peak_v)
    assert motion.axis == (0 if kind == "horizontal" else 2)


def test_taps_are_half_sines_and_zero_between_taps():
    p = KINDS["taps"]
    motion = BUILT_IN["taps"](**p)
    tau, period = p["tap_duration"], p["tap_period"]
    k = np.repeat(np.arange(5), 50)
    s = np.tile(np.linspace(0.0, period, 50, endpoint=False), 5)
    w, wv = evaluate(motion, k * period + s)
    between = s >= tau * (1 + 1e-9)
    assert np.all(w[between] == 0.0) and np.all(wv[between] == 0.0)
    during = (s > 0) & (s < tau * (1 - 1e-9))
    np.testing.assert_allclose(w[during], p["amplitude"] * np.sin(np.pi * s[during] / tau), rtol=1e-9)
    assert motion.gamma(9.81) is None  # w' jumps at the ends of a tap: no peak acceleration


SINE_MODULE = '''
import math

import taichi as ti

from taichigran.engine.container import ContainerMotion
from taichigran.model import shaking


@ti.data_oriented
class MySine(ContainerMotion):
    """The paper's sinusoid, written as a user would."""

    def __init__(self):
        self.p = ti.field(ti.f64, shape=3)

    def set(self, amplitude, frequency, phase):
        super().set(amplitude, frequency, phase)
        self.p[0] = amplitude
        self.p[1] = 2.0 * math.pi * frequency
        self.p[2] = phase

    @ti.func
    def offset(self, t):
        return self.p[0] * ti.sin(self.p[1] * t + self.p[2])

    @ti.func
    def velocity(self, t):
        return self.p[0] * self.p[1] * ti.cos(self.p[1] * t + self.p[2])

    def offset_py(self, t):
        return shaking.offset(self.amplitude, self.frequency, self.phase, t)

    def velocity_py(self, t):
        return shaking.velocity(self.amplitude, self.frequency, self.phase, t)


class NotAMotion:
    pass
'''


def _shaken(cfg, state, steps):
    """The state after ``steps`` steps of a Simulation of cfg shaken from the small_box state."""
    sim = Simulation(cfg)
    sim.start_shaking()
    sim.set_state(position=state["position"], velocity=state["velocity"],
                  angular_velocity=state["angular_velocity"], radius=state["radius"], mass=state["mass"])
    sim.step(steps)
    out = sim.get_state()
    sim.close()
    return out


def test_a_user_motion_equal_to_the_sinusoid_reproduces_the_built_in_run_bitwise(tmp_path):
    (tmp_path / "mysine.py").write_text(textwrap.dedent(SINE_MODULE))
    cfg, state = small_box(phase=0.5)
    user = cfg.replace({"shaking.kind": "mysine.py:MySine"})
    user.base_dir = str(tmp_path)
    ours = _shaken(user, state, 300)
    ref = _shaken(cfg, state, 300)
    for key in ("position", "velocity", "angular_velocity"):
        np.testing.assert_array_equal(ours[key], ref[key])
    assert ours["container_offset"] == ref["container_offset"] != 0.0


def test_horizontal_shaking_pushes_a_sphere_resting_against_the_x_lo_wall():
    """Without gravity a sphere at rest touching x-lo is pushed along +x when the wall moves
    toward it (w' > 0 at t = 0 for phase 0), and then moves with a speed of the order of the
    wall's: the x walls follow the horizontal offset."""
    a, f = 2e-5, 100.0
    cfg = small_config(**{"particles.count": 1, "run.dt": 1e-7, "gravity.g": 0.0, "shaking.kind": "horizontal",
                          "shaking.amplitude": a, "shaking.frequency": f})
    r = cfg.particles.diameter / 2
    sim = Simulation(cfg)
    sim.start_shaking()
    sim.set_state(position=np.array([[r, 5e-4, 5e-4]]))
    sim.step(2000)  # 0.2 ms: the wall moved by ~ A 2 pi f t = 2.5 um into the sphere
    s = sim.get_state()
    lo, hi = sim.container_bounds()
    assert lo[0] == pytest.approx(a * math.sin(2 * math.pi * f * 2e-4)) and lo[2] == 0.0
    assert hi[0] == pytest.approx(cfg.box.size[0] + lo[0])
    np.testing.assert_array_equal(s["container_offset_vector"][1:], 0.0)
    v_wall = a * 2 * math.pi * f
    assert s["velocity"][0, 0] > 0.5 * v_wall
    assert s["velocity"][0, 1] == 0.0 and s["velocity"][0, 2] == 0.0
    assert s["position"][0, 0] - lo[0] > r * (1 - 1e-2)  # pushed ahead of the wall, not through it
    sim.close()


def test_a_checkpoint_restores_the_motion_and_the_run_continues_bitwise():
    cfg, state = small_box()
    cfg = cfg.replace({"shaking.kind": "ramp", "shaking.amplitude_end": 1e-5, "shaking.ramp_time": 1e-3})
    sim = Simulation(cfg)
    sim.start_shaking()
    sim.set_state(position=state["position"], velocity=state["velocity"],
                  angular_velocity=state["angular_velocity"], radius=state["radius"], mass=state["mass"])
    sim.step(100)
    sim.set_shaking(amplitude_end=2e-5)  # a live change the checkpoint must carry
    ck = sim.get_checkpoint()
    sim.step(200)
    ref = sim.get_state()
    sim.close()
    other = Simulation(cfg)
    other.set_checkpoint(ck)
    assert other.motion.parameters()["amplitude_end"] == 2e-5
    other.step(200)
    out = other.get_state()
    other.close()
    for key in ("position", "velocity", "angular_velocity"):
        np.testing.assert_array_equal(out[key], ref[key])
