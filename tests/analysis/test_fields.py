"""Coarse-grained xz fields: a uniform flow and a solid-body rotation."""

import numpy as np
import pytest

from taichigran.analysis import VelocityField
from taichigran.model.box import Box

L = 2e-3


def _positions(rng, t=5, n=4000):
    return rng.uniform(0, L, (t, n, 3))


def test_uniform_flow_with_the_container_motion_subtracted():
    rng = np.random.default_rng(1)
    pos = _positions(rng)
    t, n = pos.shape[:2]
    u = np.array([1e-3, 2e-4, -5e-4])
    wdot = 0.02 * np.sin(np.arange(t))  # container velocity w'(t) [m/s]
    vel = np.broadcast_to(u, pos.shape).copy()
    vel[..., 2] += wdot[:, None]
    f = VelocityField(bins=(8, 6)).compute(pos, vel, container_velocity=wdot, box=Box([0, 0, 0], [L, L, L]))
    assert f.velocity_xz.shape == (6, 8, 2)
    occupied = np.asarray(f.counts) > 0
    assert occupied.all()
    np.testing.assert_allclose(f.velocity_xz[..., 0], u[0], rtol=1e-12)
    np.testing.assert_allclose(f.velocity_xz[..., 1], u[2], rtol=1e-12)
    np.testing.assert_allclose(f.velocity_y, u[1], rtol=1e-12)
    assert f.counts.sum() == t * n
    assert f.angular_velocity_xz is None


def test_solid_body_rotation_translational_and_angular_fields():
    rng = np.random.default_rng(2)
    pos = _positions(rng)
    c = np.array([L / 2, L / 2, L / 2])
    omega_y = np.array([0.0, 3.0, 0.0])  # rotation about y: in the xz plane
    vel = np.cross(omega_y, pos - c)
    spin = np.array([1.5, -2.0, 0.7])  # every particle spinning alike
    omega = np.broadcast_to(spin, pos.shape)
    f = VelocityField(bins=10).compute(pos, vel, omega, box=Box([0, 0, 0], [L, L, L]))
    mean = np.asarray(f.mean_position)  # (nz, nx, 2): mean (x, z) in each bin
    expected_vx = omega_y[1] * (mean[..., 1] - c[2])
    expected_vz = -omega_y[1] * (mean[..., 0] - c[0])
    np.testing.assert_allclose(f.velocity_xz[..., 0], expected_vx, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(f.velocity_xz[..., 1], expected_vz, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(f.angular_velocity_xz[..., 0], spin[0], rtol=1e-12)
    np.testing.assert_allclose(f.angular_velocity_xz[..., 1], spin[2], rtol=1e-12)
    np.testing.assert_allclose(f.angular_velocity_y, spin[1], rtol=1e-12)
    # the curl of the coarse field recovers the rotation rate: d v_x/dz - d v_z/dx = 2 Omega_y
    zc = 0.5 * (f.z_edges[1:] + f.z_edges[:-1])
    xc = 0.5 * (f.x_edges[1:] + f.x_edges[:-1])
    curl = np.gradient(f.velocity_xz[..., 0], zc, axis=0) - np.gradient(f.velocity_xz[..., 1], xc, axis=1)
    assert np.median(curl) == pytest.approx(2 * omega_y[1], rel=0.05)


def test_empty_bins_are_nan():
    pos = np.array([[[0.1e-3, 0.1e-3, 0.1e-3]]])
    f = VelocityField(bins=(4, 4)).compute(pos, np.ones((1, 1, 3)), box=Box([0, 0, 0], [L, L, L]))
    assert np.isfinite(f.velocity_xz[0, 0]).all()
    assert np.isnan(f.velocity_xz[1:, :]).all()
