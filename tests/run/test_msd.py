"""The on-the-fly (r)MSD accumulator: its lag schedule, analytic motions, direct evaluation on
synthetic trajectories, and checkpoint continuation."""

import numpy as np
import pytest

from taichigran.model.msd import log_spaced_lags, squared_displacements
from taichigran.run.msd import MSDAccumulator, lag_steps_of_run

from support.quaternions import quat_mul, rotation_matrix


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


def test_lags_span_the_whole_run_and_include_the_per_particle_lags():
    lags = lag_steps_of_run(1234, 10, [7, 5000])
    np.testing.assert_array_equal(lags, np.union1d(log_spaced_lags(1234, 10, "decades"), [7]))
    assert lags[-1] == 1234 and 5000 not in lags
    acc = MSDAccumulator(dt=1e-6, n_steps=1234, waiting_steps=[200, 0], lags_per_decade=10,
                         per_particle_lag_steps=[7, 5000], radius=np.ones(3))
    np.testing.assert_array_equal(acc.lag_steps, lags)
    np.testing.assert_array_equal(acc.waiting_steps, [0, 200])
    # every event is a waiting time or a waiting time plus a lag within the run
    ev = set(int(s) for s in acc.event_steps)
    assert ev == {0, 200} | {int(s + l) for s in (0, 200) for l in lags if s + l <= 1234}


def test_ballistic_particles_give_v2_lag2(rng):
    n, steps, dt = 25, 500, 1e-6
    vel = rng.normal(0, 0.05, (n, 3))
    x0 = rng.uniform(0, 1e-3, (n, 3))
    q = np.tile([1.0, 0, 0, 0], (n, 1))

    def state(k):
        return {"position": x0 + vel * k * dt, "container_offset": 0.0, "omega_abs_integral": np.zeros(n),
                "omega_integral": np.zeros((n, 3)), "orientation": q}

    acc = MSDAccumulator(dt=dt, n_steps=steps, waiting_steps=[0, 100], lags_per_decade=6,
                         per_particle_lag_steps=[50], radius=np.full(n, 7e-5))
    for s in acc.event_steps:
        acc.update(int(s), state(int(s)))
    res = acc.results
    assert res.source == "on-the-fly"
    v2 = np.mean(np.sum(vel**2, axis=1))
    for w, sw in enumerate(res.waiting_times / dt):
        reached = np.rint(sw + res.lag_steps) <= steps
        np.testing.assert_allclose(res.translational[w, reached], v2 * res.lags[reached] ** 2, rtol=1e-9)
        np.testing.assert_allclose(res.translational_container[w, reached], v2 * res.lags[reached] ** 2, rtol=1e-9)
        assert np.all(np.isnan(res.translational[w, ~reached]))
        np.testing.assert_allclose(res.per_particle["translational"][w, 0], np.sum(vel**2, axis=1) * (50 * dt) ** 2,
                                   rtol=1e-9)
    np.testing.assert_array_equal(res.rotational[np.isfinite(res.rotational)], 0.0)


def test_random_walkers_give_6_D_lag(rng):
    n, steps, dt, diff = 4000, 200, 1e-6, 1e-9
    walk = np.cumsum(rng.normal(0, np.sqrt(2 * diff * dt), (steps + 1, n, 3)), axis=0)
    q = np.tile([1.0, 0, 0, 0], (n, 1))
    acc = MSDAccumulator(dt=dt, n_steps=steps, waiting_steps=[0], lags_per_decade=5, per_particle_lag_steps=[],
                         radius=np.full(n, 7e-5))
    for s in acc.event_steps:
        s = int(s)
        acc.update(s, {"position": walk[s], "container_offset": 0.0, "omega_abs_integral": np.zeros(n),
                       "omega_integral": np.zeros((n, 3)), "orientation": q})
    np.testing.assert_allclose(acc.means["translational"][0], 6 * diff * acc.lags, rtol=0.08)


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
    sq = squared_displacements(MSDAccumulator.reference(states[100]), states[107], radius, 2e-5)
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
