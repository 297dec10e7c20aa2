"""(r)MSD from frames against analytic motions."""

import numpy as np
import pytest

from taichigran.analysis import (
    MSD,
    BodyPointMSD,
    LocalExponent,
    PowerLawFit,
    Regimes,
    RotationalMSD,
    integrate_angular_velocity,
    log_spaced_lags,
)
from taichigran.errors import InputError

D = 140e-6


def test_brownian_walkers_msd_is_6_D_dt_and_alpha_1():
    rng = np.random.default_rng(1)
    n, t, dt, diff = 3000, 200, 1e-3, 1e-9  # D [m^2/s]
    steps = rng.normal(0.0, np.sqrt(2 * diff * dt), (t - 1, n, 3))
    pos = np.concatenate([np.zeros((1, n, 3)), np.cumsum(steps, axis=0)])
    times = dt * np.arange(t)
    m = MSD().compute(times, pos)  # every frame an origin
    lags, msd = np.asarray(m.lag_times), np.asarray(m.msd[0])
    np.testing.assert_allclose(msd, 6 * diff * lags, rtol=0.05)
    alpha = LocalExponent().compute(lags, msd).alpha
    assert np.nanmax(np.abs(alpha[:-3] - 1.0)) < 0.05
    fit = PowerLawFit(window=(0.01, None)).compute(lags, msd)
    assert abs(fit.alpha - 1.0) < 0.03
    assert 0 < fit.alpha_error < 0.03
    assert fit.prefactor == pytest.approx(6 * diff, rel=0.05)


def test_ballistic_msd_is_v2_dt2_and_alpha_2():
    rng = np.random.default_rng(2)
    n, t, dt, v0 = 200, 100, 1e-5, 0.03
    u = rng.normal(size=(n, 3))
    vel = v0 * u / np.linalg.norm(u, axis=1, keepdims=True)
    times = dt * np.arange(t)
    pos = rng.uniform(0, 1e-3, (n, 3))[None] + times[:, None, None] * vel[None]
    m = MSD(waiting_times=[0.0, 3 * dt]).compute(times, pos)
    lags = np.asarray(m.lag_times)
    expected = (v0 * lags) ** 2
    np.testing.assert_allclose(m.msd[0], expected, rtol=1e-9)
    ok = np.isfinite(m.msd[1])
    np.testing.assert_allclose(m.msd[1][ok], expected[ok], rtol=1e-9)
    assert not ok[-1]  # the later waiting time does not reach the longest lag
    np.testing.assert_allclose(LocalExponent().compute(lags, m.msd[0]).alpha, 2.0, atol=1e-9)
    fit = PowerLawFit(window=(None, None)).compute(lags, m.msd[0])
    assert fit.alpha == pytest.approx(2.0, abs=1e-9)
    reg = Regimes().compute(lags, m.msd[0])
    assert reg.ballistic_range == (lags[0], lags[-1])
    assert reg.caged_range is None and np.isnan(reg.plateau)


def test_caged_motion_plateau_at_cage_size():
    """Ornstein-Uhlenbeck particles in harmonic cages: MSD = 6 s^2 (1 - exp(-dt/tau))."""
    rng = np.random.default_rng(3)
    n, t, dt, tau, s = 2000, 400, 1e-4, 1e-3, 0.01 * D
    decay = np.exp(-dt / tau)
    x = np.empty((t, n, 3))
    x[0] = rng.normal(0, s, (n, 3))
    for k in range(1, t):
        x[k] = decay * x[k - 1] + s * np.sqrt(1 - decay**2) * rng.normal(size=(n, 3))
    times = dt * np.arange(t)
    m = MSD(waiting_times=[0.0], origin_window=0.02).compute(times, x)
    lags, msd = np.asarray(m.lag_times), np.asarray(m.msd[0])
    ok = np.isfinite(msd)
    np.testing.assert_allclose(msd[ok], 6 * s**2 * (1 - np.exp(-lags[ok] / tau)), rtol=0.05)
    reg = Regimes().compute(lags, msd)
    assert reg.plateau == pytest.approx(6 * s**2, rel=0.05)
    assert reg.plateau_lag > 5 * tau
    lo, hi = reg.caged_range
    assert lo > tau and hi == lags[ok][-1]


def test_container_frame_removes_the_shaking():
    rng = np.random.default_rng(4)
    n, t = 50, 64
    times = 1e-3 * np.arange(t)
    w = 3e-5 * np.sin(2 * np.pi * 100 * times)
    still = rng.uniform(0, 1e-3, (n, 3))
    pos = np.repeat(still[None], t, axis=0)
    pos[..., 2] += w[:, None]
    m = MSD(waiting_times=[0.0]).compute(times, pos, container_offset=w)
    np.testing.assert_allclose(m.msd_container, 0.0, atol=1e-30)
    k = np.asarray(m.lag_times)
    np.testing.assert_allclose(m.msd[0], (3e-5 * np.sin(2 * np.pi * 100 * k)) ** 2, rtol=1e-9, atol=1e-24)


def test_constant_spin_rmsd_vector_form_and_body_point():
    rng = np.random.default_rng(5)
    n, t, dt = 300, 40, 1e-4
    radius = rng.uniform(0.4, 0.6, n) * D
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    speed = rng.uniform(10.0, 200.0, n)  # |omega| [1/s]
    omega = np.repeat((speed[:, None] * axis)[None], t, axis=0)
    times = dt * np.arange(t)
    r = RotationalMSD(waiting_times=[0.0, 5 * dt]).compute(times, radius, angular_velocity=omega)
    lags = np.asarray(r.lag_times)
    expected = np.mean((radius[:, None] * speed[:, None] * lags[None]) ** 2, axis=0)  # ((d/2)|omega| dt)^2
    np.testing.assert_allclose(r.rmsd[0], expected, rtol=1e-10)
    np.testing.assert_allclose(r.rmsd_vector[0], expected, rtol=1e-10)  # constant axis: same
    # the engine's accumulated integrals give the same
    a, v = integrate_angular_velocity(times, omega)
    r2 = RotationalMSD(waiting_times=[0.0]).compute(times, radius, omega_abs_integral=a, omega_integral=v)
    np.testing.assert_allclose(r2.rmsd[0], expected, rtol=1e-10)

    # orientations: q(t) = [cos(|w| t/2), sin(|w| t/2) axis] q0
    q0 = rng.normal(size=(n, 4))
    q0 /= np.linalg.norm(q0, axis=1, keepdims=True)
    half = 0.5 * speed[None] * times[:, None]
    rot = np.concatenate([np.cos(half)[..., None], np.sin(half)[..., None] * axis[None]], axis=2)
    q = _qmul(rot, np.broadcast_to(q0, rot.shape))
    b = BodyPointMSD(waiting_times=[0.0]).compute(times, q, radius)
    theta = speed[:, None] * lags[None]
    np.testing.assert_allclose(b.msd[0], np.mean(4 / 3 * radius[:, None] ** 2 * (1 - np.cos(theta)), axis=0), rtol=1e-9)
    # small angles: (2/3) R^2 theta^2, i.e. 2/3 of the paper's rMSD
    assert b.msd[0][0] == pytest.approx(2 / 3 * expected[0], rel=1e-3)


def test_body_point_on_the_equator_of_a_z_spin():
    n, t, dt, w, big_r = 4, 30, 1e-3, 50.0, 70e-6
    times = dt * np.arange(t)
    half = 0.5 * w * times
    q = np.zeros((t, n, 4))
    q[..., 0] = np.cos(half)[:, None]
    q[..., 3] = np.sin(half)[:, None]
    b = BodyPointMSD(point_radius=big_r, body_vector=[1, 0, 0], waiting_times=[0.0]).compute(times, q)
    lags = np.asarray(b.lag_times)
    np.testing.assert_allclose(b.msd[0], 2 * big_r**2 * (1 - np.cos(w * lags)), rtol=1e-10)
    # a point on the spin axis does not move
    b = BodyPointMSD(point_radius=big_r, body_vector=[0, 0, 1], waiting_times=[0.0]).compute(times, q)
    np.testing.assert_allclose(b.msd[0], 0.0, atol=1e-25)


def test_log_spaced_lags_and_bad_input():
    lags = log_spaced_lags(1000, 10)
    assert lags[0] == 1 and lags[-1] == 1000 and np.all(np.diff(lags) > 0)
    assert len(lags) <= 31
    with pytest.raises(InputError, match="evenly spaced"):
        MSD().compute([0.0, 1.0, 3.0], np.zeros((3, 2, 3)))
    with pytest.raises(InputError, match="after the last frame"):
        MSD(waiting_times=[5.0]).compute([0.0, 1.0, 2.0], np.zeros((3, 2, 3)))
    with pytest.raises(AttributeError, match="compute"):
        MSD().msd


def _qmul(a, b):
    w1, v1 = a[..., :1], a[..., 1:]
    w2, v2 = b[..., :1], b[..., 1:]
    return np.concatenate([w1 * w2 - np.sum(v1 * v2, axis=-1, keepdims=True),
                           w1 * v2 + w2 * v1 + np.cross(v1, v2)], axis=-1)
