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
