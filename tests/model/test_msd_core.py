"""The (r)MSD core against analytic motions: ballistic flight, a shaken container, constant spin."""

import numpy as np
import pytest

from taichigran.model.msd import (
    QUANTITIES,
    MSDResults,
    body_point_sq,
    log_spaced_lags,
    rotation_sin2,
    squared_displacements,
)

from support.quaternions import quat_mul, rotation_matrix


def _spin(omega, t, q0):
    """Orientations after spinning at the constant angular velocity omega (N,3) [1/s] for t [s]."""
    rate = np.linalg.norm(omega, axis=1)
    axis = omega / rate[:, None]
    half = 0.5 * rate * t
    return quat_mul(np.concatenate([np.cos(half)[:, None], np.sin(half)[:, None] * axis], axis=1), q0)


def _state(x, w, a, v, q):
    return {"position": x, "container_offset": w, "omega_abs_integral": a, "omega_integral": v, "orientation": q}


def test_the_decade_grid_is_the_shared_lattice_plus_the_run_length():
    lags = log_spaced_lags(1234, 10, "decades")
    lattice = np.unique(np.rint(10.0 ** (np.arange(31) / 10)).astype(int))
    np.testing.assert_array_equal(lags[:-1], lattice)  # 1, 2, ..., 1000: the same for any run length
    assert lags[-1] == 1234
    assert list(log_spaced_lags(5, 10, "decades")) == [1, 2, 3, 4, 5]
    assert log_spaced_lags(0, 10, "decades").size == 0


def test_the_span_grid_spreads_its_points_from_one_to_the_end():
    lags = log_spaced_lags(1234, 10, "span")
    assert lags[0] == 1 and lags[-1] == 1234 and np.all(np.diff(lags) > 0)
    ratios = lags[1:] / lags[:-1]
    assert np.all(ratios[lags[1:] > 100] < 10 ** (1 / 10) * 1.01)  # per_decade points per factor ten
    # on a whole number of decades the two grids agree
    np.testing.assert_array_equal(log_spaced_lags(1000, 10, "span"), log_spaced_lags(1000, 10, "decades"))
    with pytest.raises(ValueError, match="spacing"):
        log_spaced_lags(10, 10, "linear")


def test_ballistic_flight_in_a_shaken_container(rng):
    n, t, amp = 40, 2e-3, 3e-5
    x0, vel = rng.uniform(0, 1e-3, (n, 3)), rng.normal(0, 0.02, (n, 3))
    q = np.tile([1.0, 0, 0, 0], (n, 1))
    zero, zero3 = np.zeros(n), np.zeros((n, 3))
    w1 = amp * np.sin(2 * np.pi * 100 * t)
    x1 = x0 + vel * t
    x1[:, 2] += w1  # the particles also follow the container
    sq = squared_displacements(_state(x0, 0.0, zero, zero3, q), _state(x1, w1, zero, zero3, q), np.full(n, 7e-5), 0.0)
    v2t2 = np.sum(vel**2, axis=1) * t**2
    np.testing.assert_allclose(sq["translational_container"], v2t2, rtol=1e-9)
    lab = v2t2 + 2 * vel[:, 2] * t * w1 + w1**2
    np.testing.assert_allclose(sq["translational"], lab, rtol=1e-9)
    for k in ("rotational", "rotational_vector", "body_point"):
        np.testing.assert_array_equal(sq[k], 0.0)


def test_constant_spin(rng):
    n, t = 30, 1e-2
    radius = rng.uniform(6e-5, 8e-5, n)
    omega = rng.normal(0, 100.0, (n, 3))
    q0 = rng.normal(size=(n, 4))
    q0 /= np.linalg.norm(q0, axis=1, keepdims=True)
    rate = np.linalg.norm(omega, axis=1)
    x = rng.uniform(0, 1e-3, (n, 3))
    ref = _state(x, 0.0, np.zeros(n), np.zeros((n, 3)), q0)
    now = _state(x, 0.0, rate * t, omega * t, _spin(omega, t, q0))
    sq = squared_displacements(ref, now, radius, 0.0)
    np.testing.assert_allclose(sq["rotational"], (radius * rate * t) ** 2, rtol=1e-12)
    np.testing.assert_allclose(sq["rotational_vector"], (radius * rate * t) ** 2, rtol=1e-12)
    # a point at R = r on the sphere, averaged over directions: (4/3) r^2 (1 - cos(|omega| t))
    np.testing.assert_allclose(sq["body_point"], (4 / 3) * radius**2 * (1 - np.cos(rate * t)), rtol=1e-9)
    # = the mean over the body axes e_x, e_y, e_z of |R (Q(t) - Q(0)) e|^2
    d_rot = rotation_matrix(now["orientation"]) - rotation_matrix(q0)
    axes = np.mean([np.sum((radius[:, None] * (d_rot @ e)) ** 2, axis=1) for e in np.eye(3)], axis=0)
    np.testing.assert_allclose(sq["body_point"], axes, rtol=1e-9)
    np.testing.assert_allclose(body_point_sq(2e-5, q0, now["orientation"]), (4 / 3) * 4e-10 * (1 - np.cos(rate * t)),
                               rtol=1e-9)
    assert set(sq) == set(QUANTITIES)


def test_rotation_angle_of_quaternions(rng):
    q = rng.normal(size=(20, 4))
    np.testing.assert_allclose(rotation_sin2(q, -q), 0.0, atol=1e-30)  # q and -q: the same rotation
    half_turn = quat_mul(np.tile([0.0, 0, 0, 1], (20, 1)), q / np.linalg.norm(q, axis=1, keepdims=True))
    np.testing.assert_allclose(rotation_sin2(q, half_turn * 3.0), 1.0, rtol=1e-12)  # unnormalised input
    # tiny angles stay accurate (no 1 - cos cancellation)
    small = _spin(np.tile([0.0, 0.0, 1e-9], (20, 1)), 1.0, q / np.linalg.norm(q, axis=1, keepdims=True))
    np.testing.assert_allclose(rotation_sin2(q / np.linalg.norm(q, axis=1, keepdims=True), small), 0.25e-18, rtol=1e-6)


def test_results_read_quantities_as_attributes():
    means = {"translational": np.ones((2, 3)), "rotational": np.zeros((2, 3))}
    r = MSDResults(waiting_times=np.zeros(2), lags=np.arange(3.0), means=means)
    assert r.translational is means["translational"] and r.body_point is None
    assert r.get("rotational") is means["rotational"] and not r.has_rotation()
    with pytest.raises(KeyError, match="unknown MSD quantity"):
        r.get("msd")
    with pytest.raises(AttributeError):
        r.nonsense
    assert MSDResults(np.zeros(1), np.ones(1), {"body_point": np.ones((1, 1))}).has_rotation()


def test_body_point_closed_form_equals_the_axis_average(rng):
    q1 = rng.normal(size=(50, 4))
    q1 /= np.linalg.norm(q1, axis=1, keepdims=True)
    q2 = rng.normal(size=(50, 4))
    q2 /= np.linalg.norm(q2, axis=1, keepdims=True)
    dR = rotation_matrix(q2) - rotation_matrix(q1)
    axis_average = np.sum(dR**2, axis=(1, 2)) / 3.0  # mean over e_x, e_y, e_z of |dR e|^2
    np.testing.assert_allclose(body_point_sq(1.0, q1, q2), axis_average, rtol=1e-12, atol=1e-15)
