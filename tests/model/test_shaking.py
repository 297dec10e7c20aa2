"""The shaking formulas: w' is the time derivative of w, Gamma the peak of |w''| over g."""

import math

import numpy as np
import pytest

from taichigran.model import shaking


def test_velocity_is_the_derivative_of_the_offset():
    a, f, phase = 2e-5, 100.0, 0.3
    h = 1e-9
    for t in np.linspace(0.0, 0.02, 9):
        numeric = (shaking.offset(a, f, phase, t + h) - shaking.offset(a, f, phase, t - h)) / (2 * h)
        assert shaking.velocity(a, f, phase, t) == pytest.approx(numeric, rel=1e-5, abs=1e-12)


def test_gamma_is_the_peak_acceleration_over_g():
    a, f, g = 3e-5, 100.0, 9.81
    t = np.linspace(0.0, 1.0 / f, 20001)
    h = 1e-7
    accel = [(shaking.velocity(a, f, 0.0, s + h) - shaking.velocity(a, f, 0.0, s - h)) / (2 * h) for s in t]
    assert shaking.gamma(a, f, g) == pytest.approx(max(abs(x) for x in accel) / g, rel=1e-4)
    assert shaking.gamma(a, f, g) == pytest.approx(1.2072, abs=1e-4)  # the paper's A = 3e-5 m, f = 100 Hz
    assert math.isfinite(shaking.gamma(a, f, 0.0))  # defined without gravity (g taken as 9.81)


@pytest.mark.parametrize("kind, parameters, exact", [
    ("sine", dict(amplitude=3e-5, frequency=100.0, phase=0.4), True),
    ("horizontal", dict(amplitude=2e-5, frequency=60.0, phase=0.0), True),
    ("taps", dict(amplitude=1e-4, tap_duration=2e-3, tap_period=1e-2), True),
    # f2 = 3 f with the phases that put both cosines at +1 at t = 0: the bound is reached
    ("two-frequency", dict(amplitude=3e-5, frequency=100.0, phase=0.0, amplitude2=1e-5, frequency2=300.0,
                           phase2=0.0), True),
    ("ramp", dict(amplitude=1e-5, frequency=100.0, phase=0.0, amplitude_end=4e-5, ramp_time=0.05), False),
])
def test_the_peak_speed_bounds_the_container_speed(kind, parameters, exact):
    """max |w'| over a sampled second of motion: at most peak_speed(), and equal to it where the
    bound is reached (every kind but the ramp, whose two terms do not peak together)."""
    law = shaking.law(kind, parameters)
    t = np.linspace(0.0, 0.1, 400_001)
    sampled = max(abs(law.velocity(s)) for s in t)
    assert sampled <= law.peak_speed() * (1 + 1e-12)
    if exact:
        assert sampled == pytest.approx(law.peak_speed(), rel=1e-6)
    else:
        assert sampled > 0.9 * law.peak_speed()
