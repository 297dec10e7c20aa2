"""The rotation bookkeeping of the integrator against the exact rotation (docs/model.md section 4:
integration)."""

import math

import numpy as np
import pytest

from taichigran import Simulation
from support.engine_cases import small_config
from support.quaternions import quat_mul


def axis_angle_quaternion(axis, angle):
    """Unit quaternion (w, x, y, z) of the rotation by `angle` [rad] about the unit vector `axis`."""
    return np.concatenate([[math.cos(0.5 * angle)], math.sin(0.5 * angle) * np.asarray(axis)])


@pytest.mark.parametrize("omega_norm", [3.0e3, 3.0e6])  # the Taylor branch, and the trigonometric one
def test_free_spin_follows_the_exact_rotation_and_stays_unit(omega_norm):
    # two free spheres (no gravity, far from each other and from the walls) spinning about fixed
    # axes: after n steps the orientation is the start rotated by |omega| n dt about omega, the
    # integrals are omega n dt and |omega| n dt, and |q| stays 1 to round-off
    dt = 1e-7
    n = 2000
    cfg = small_config(**{"gravity.g": 0.0, "run.dt": dt, "contact.xmu": 0.1})
    sim = Simulation(cfg)
    axes = np.array([[1.0, 2.0, 2.0], [0.0, -3.0, 4.0]])
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    q0 = np.array([axis_angle_quaternion([0.0, 0.0, 1.0], 0.3), axis_angle_quaternion([1.0, 0.0, 0.0], -1.1)])
    sim.set_state(position=np.array([[2.5e-4, 5e-4, 5e-4], [7.5e-4, 5e-4, 5e-4]]), velocity=np.zeros((2, 3)),
                  angular_velocity=omega_norm * axes, orientation=q0)
    for chunk in (1, 999, 1000):
        sim.step(chunk)
    s = sim.get_state()
    np.testing.assert_array_equal(s["angular_velocity"], omega_norm * axes)  # no torque on a free sphere
    for p in range(2):
        expected = quat_mul(axis_angle_quaternion(axes[p], omega_norm * n * dt), q0[p])
        assert np.abs(s["orientation"][p] - expected).max() < 1e-12
        assert abs(np.linalg.norm(s["orientation"][p]) - 1.0) < 4e-16
    np.testing.assert_allclose(s["omega_integral"], omega_norm * axes * n * dt, rtol=1e-12)
    np.testing.assert_allclose(s["omega_abs_integral"], omega_norm * n * dt, rtol=1e-12)
