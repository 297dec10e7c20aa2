"""The sandbox's single tap (taichigran.sandbox.tap): the taps kind's half-sine, once, at tap_start."""

import math

import numpy as np
import taichi as ti

from taichigran.engine.runtime import init_taichi


@ti.kernel
def _evaluate(motion: ti.template(), t: ti.types.ndarray(), w: ti.types.ndarray(), wv: ti.types.ndarray()):
    for k in range(t.shape[0]):
        w[k] = motion.offset(t[k])
        wv[k] = motion.velocity(t[k])


def evaluate(motion, t):
    """(w, w') of the motion's @ti.func at the times t."""
    w, wv = np.zeros_like(t), np.zeros_like(t)
    _evaluate(motion, t, w, wv)
    return w, wv


def test_one_half_sine_at_tap_start_and_rest_before_and_after():
    init_taichi("cpu", 0)
    from taichigran.sandbox.tap import NO_TAP, Tap

    tap = Tap(tap_duration=4e-3)
    tap.set(5e-5, 100.0, 0.0)
    t = np.linspace(0.0, 0.03, 3001)
    w, wv = evaluate(tap, t)
    assert not w.any() and not wv.any() and tap.tap_start == NO_TAP  # at rest until told to tap
    tap.set_parameters(tap_start=0.0101)
    w, wv = evaluate(tap, t)
    s = t - 0.0101
    during = (s >= 0) & (s < 4e-3)
    np.testing.assert_allclose(w[during], 5e-5 * np.sin(np.pi * s[during] / 4e-3), rtol=1e-12, atol=1e-20)
    np.testing.assert_allclose(wv[during], 5e-5 * np.pi / 4e-3 * np.cos(np.pi * s[during] / 4e-3), rtol=1e-12)
    assert not w[~during].any() and not wv[~during].any()
    assert [tap.offset_py(x) for x in t] == list(w) and [tap.velocity_py(x) for x in t] == list(wv)
    assert math.isclose(tap.peak_acceleration(), 5e-5 * (np.pi / 4e-3) ** 2) and tap.gamma(9.81) is None
    assert tap.parameters() == {"amplitude": 5e-5, "frequency": 100.0, "phase": 0.0, "tap_duration": 4e-3,
                                "tap_start": 0.0101}
