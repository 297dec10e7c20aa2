"""The on-the-fly (r)MSD accumulator against direct evaluation on synthetic trajectories."""

import numpy as np
import pytest

from taichigran.run.msd import MSDAccumulator, displacements, log_spaced_steps, quaternion_rotation_sq

from support.quaternions import quat_mul, rotation_matrix  # noqa: F401


def synthetic_run(rng, n=20, steps=300, dt=1e-6):
    """Random walkers with a shaken container and particles spinning at constant omega."""
    radius = rng.uniform(6e-5, 8e-5, n)
    omega = rng.normal(0, 50.0, (n, 3))
    pos = np.cumsum(rng.normal(0, 1e-7, (steps + 1, n, 3)), axis=0) + 1e-3
    t = np.arange(steps + 1) * dt
    w = 3e-5 * np.sin(2 * np.pi * 100 * t)
    pos[:, :, 2] += w[:, None]  # particles follow the container plus their own walk
    states = []
    q0 = rng.normal(size=(n, 4))
    q0 /= np.linalg.norm(q0, axis=1, keepdims=True)
    for k in range(steps + 1):
        angle = np.linalg.norm(omega, axis=1) * t[k]
        axis = omega / np.linalg.norm(omega, axis=1, keepdims=True)
        dq = np.concatenate([np.cos(angle / 2)[:, None], np.sin(angle / 2)[:, None] * axis], axis=1)
        states.append({
            "position": pos[k], "container_offset": w[k], "omega_integral": omega * t[k],
            "omega_abs_integral": np.linalg.norm(omega, axis=1) * t[k], "orientation": quat_mul(dq, q0),
        })
    return radius, omega, states, dt


def test_log_spaced_steps():
    s = log_spaced_steps(1000, 10)
    assert s[0] == 1 and s[-1] == 1000 and np.all(np.diff(s) > 0)
    assert len(s) <= 31
    assert list(log_spaced_steps(5, 10)) == [1, 2, 3, 4, 5]
    assert log_spaced_steps(0, 10).size == 0


def test_body_point_closed_form_equals_the_axis_average(rng):
    q1 = rng.normal(size=(50, 4))
    q1 /= np.linalg.norm(q1, axis=1, keepdims=True)
    q2 = rng.normal(size=(50, 4))
    q2 /= np.linalg.norm(q2, axis=1, keepdims=True)
    dR = rotation_matrix(q2) - rotation_matrix(q1)
    axis_average = np.sum(dR**2, axis=(1, 2)) / 3.0  # mean over e_x, e_y, e_z of |dR e|^2
    np.testing.assert_allclose((8.0 / 3.0) * quaternion_rotation_sq(q1, q2), axis_average, rtol=1e-12, atol=1e-15)
    # q and -q are the same rotation
    np.testing.assert_allclose(quaternion_rotation_sq(q1, -q1), 0.0, atol=1e-30)


def test_accumulator_matches_direct_evaluation(rng):
    radius, omega, states, dt = synthetic_run(rng)
    steps = len(states) - 1
    acc = MSDAccumulator(dt=dt, n_steps=steps, waiting_steps=[0, 100], lags_per_decade=5,
                         per_particle_lag_steps=[7, 1000], radius=radius, body_point_radius=2e-5,
                         packing_fraction=lambda x, r: 0.5)
    assert 7 in acc.lag_steps and 1000 not in acc.lag_steps
    events = acc.event_steps
    assert events[0] == 0 and events[-1] == steps
    for s in events:
        acc.update(int(s), states[int(s)])
    for w, sw in enumerate(acc.waiting_steps):
        for li, lag in enumerate(acc.lag_steps):
            a, b = states[sw], states[sw + lag] if sw + lag <= steps else None
            if b is None:
                assert np.isnan(acc.means["translational"][w, li])
                continue
            dx = b["position"] - a["position"]
            assert acc.means["translational"][w, li] == pytest.approx(np.mean(np.sum(dx**2, 1)), rel=1e-12)
            dxc = dx.copy()
            dxc[:, 2] -= b["container_offset"] - a["container_offset"]
            assert acc.means["translational_container"][w, li] == pytest.approx(np.mean(np.sum(dxc**2, 1)), rel=1e-12)
            # constant spin: rMSD = (r |omega| lag dt)^2 and the vector form equals it
            expect = np.mean((radius * np.linalg.norm(omega, axis=1) * lag * dt) ** 2)
            assert acc.means["rotational"][w, li] == pytest.approx(expect, rel=1e-9)
            assert acc.means["rotational_vector"][w, li] == pytest.approx(expect, rel=1e-9)
            dR = rotation_matrix(b["orientation"]) - rotation_matrix(a["orientation"])
            bp = np.mean([np.sum((2e-5 * dR @ e) ** 2, axis=1) for e in np.eye(3)], axis=0)
            assert acc.means["body_point"][w, li] == pytest.approx(np.mean(bp), rel=1e-9)
    # per-particle values at lag 7; lag 1000 is beyond the run
    sq = displacements(MSDAccumulator.reference(states[100]), states[107], radius, 2e-5)
    np.testing.assert_array_equal(acc.per_particle["translational"][1, 0], sq["translational"])
    assert np.all(np.isnan(acc.per_particle["translational"][:, 1]))
    np.testing.assert_array_equal(acc.packing_fraction, [0.5, 0.5])


def test_state_dict_continues_identically(rng):
    radius, omega, states, dt = synthetic_run(rng, steps=200)
    kw = dict(dt=dt, n_steps=200, waiting_steps=[0, 50], lags_per_decade=8, per_particle_lag_steps=[20],
              radius=radius)
    a = MSDAccumulator(**kw)
    b = MSDAccumulator(**kw)
    ev = [int(s) for s in a.event_steps]
    for s in ev:
        a.update(s, states[s])
    half = [s for s in ev if s <= 60]
    for s in half:
        b.update(s, states[s])
    c = MSDAccumulator(**kw)
    c.load_state_dict({k: np.copy(v) for k, v in b.state_dict().items()})
    for s in ev:
        if s > 60:
            c.update(s, states[s])
    for q in a.means:
        np.testing.assert_array_equal(a.means[q], c.means[q])
        np.testing.assert_array_equal(a.per_particle[q], c.per_particle[q])
