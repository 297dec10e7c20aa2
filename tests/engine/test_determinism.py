"""Bitwise reproducibility and the contact history across neighbour-list rebuilds."""

import numpy as np
import pytest
import taichi as ti

from taichigran import Simulation
from taichigran.engine.simulation import WAIT_STRIDE
from support.engine_cases import small_config


def frictional_pile(n=120, seed=5, **over):
    cfg = small_config(**{"particles.count": n, "box.size": [0.8e-3, 0.8e-3, 1.5e-3], "run.dt": 1e-7,
                          "contact.xmu": 0.3, "wall.xmu": 0.2, "run.seed": seed,
                          "particles.polydispersity": 0.15, **over})
    sim = Simulation(cfg)
    sim.insert_particles()
    rng = np.random.default_rng(seed)
    sim.set_state(velocity=rng.normal(0, 0.05, (n, 3)), angular_velocity=rng.normal(0, 300, (n, 3)))
    return sim


def trajectory(sim, chunks):
    out = []
    for c in chunks:
        sim.step(c)
        s = sim.get_state()
        out.append(np.concatenate([s["position"], s["velocity"], s["angular_velocity"]], axis=1))
    return out


def test_same_seed_same_trajectory_whatever_the_step_split_and_schedule():
    a = trajectory(frictional_pile(), [3000, 3000])
    b = trajectory(frictional_pile(), [1000, 2000, 1, 2999])
    assert np.array_equal(a[-1], b[-1])
    # the one-launch schedule, on any number of workers, and the per-step kernels (the GPU's)
    # do the same arithmetic
    for workers in (0, 1, 2):
        sim = frictional_pile()
        sim.workers = workers
        c = trajectory(sim, [2500, 3500])
        assert sim.workers == workers
        assert np.array_equal(a[-1], c[-1]), workers
        assert sim.nlist.rebuilds > 1


def test_more_workers_than_threads_fall_back_to_one():
    threads = ti.lang.impl.current_cfg().cpu_max_num_threads
    ref = trajectory(frictional_pile(), [2000])
    sim = frictional_pile()
    sim.workers = threads + 1  # they cannot all run at once: no work is done, then one worker does it
    with pytest.warns(RuntimeWarning, match="could not run at once"):
        c = trajectory(sim, [2000])
    assert sim.workers == 1
    assert np.array_equal(ref[-1], c[-1])


def test_history_survives_forced_rebuilds():
    ref = frictional_pile()
    ref.step(2000)
    shear = ref.nlist.shear.to_numpy()
    assert np.abs(shear).max() > 0  # there are sheared contacts to keep
    ref.step(2000)

    forced = frictional_pile()
    forced.step(2000)
    for _ in range(20):
        forced.nlist.request_rebuild()
        forced.step(100)
    assert forced.nlist.rebuilds > ref.nlist.rebuilds
    assert np.array_equal(ref.get_state()["position"], forced.get_state()["position"])
    assert np.array_equal(ref.get_state()["angular_velocity"], forced.get_state()["angular_velocity"])

    # and the history matters: forgetting it mid-run changes the trajectory
    amnesic = frictional_pile()
    amnesic.step(2000)
    amnesic.nlist.shear.fill(0.0)
    amnesic.step(2000)
    assert not np.array_equal(ref.get_state()["position"], amnesic.get_state()["position"])


def test_trajectory_does_not_depend_on_the_skin_and_checkpoints_move_between_skins():
    """The skin only decides which non-touching pairs are listed: the trajectory is bitwise the
    same for every skin, and a checkpoint written with one skin (another list capacity) continues
    bitwise under another, its contact histories kept."""
    d = frictional_pile().cfg.particles.diameter
    skins = (0.1 * d, 0.03 * d)
    ref = frictional_pile(**{"neighbor.skin": skins[0]})
    ref.step(2000)
    assert np.abs(ref.nlist.shear.to_numpy()).max() > 0  # histories to carry over
    ref.step(2000)
    other = frictional_pile(**{"neighbor.skin": skins[1]})
    assert other.nlist.capacity < ref.nlist.capacity
    other.step(4000)
    assert other.nlist.rebuilds > ref.nlist.rebuilds
    assert np.array_equal(ref.get_state()["position"], other.get_state()["position"])
    for a, b in (skins, skins[::-1]):
        first = frictional_pile(**{"neighbor.skin": a})
        first.step(2000)
        moved = frictional_pile(**{"neighbor.skin": b})
        moved.set_checkpoint(first.get_checkpoint())
        moved.step(2000)
        for name in ("position", "angular_velocity"):
            assert np.array_equal(ref.get_state()[name], moved.get_state()[name]), (a, b, name)


def test_pair_slots_owner_history_and_pushes():
    """Each pair is evaluated once, by its owner (the lower index): the owner's slot holds the
    history (cleared when the contact opens), the partner's slot the owner's force and the torque
    vector (zero for an open contact), which the partner subtracts; rows are sorted by partner index."""
    sim = frictional_pile()
    sim.settle()
    sim.step(2000)
    nl = sim.nlist.to_numpy()
    mirror = sim.nlist.mirror.to_numpy()
    pushed_torque = sim.nlist.pushed_torque.to_numpy()
    s = sim.get_state()
    x, r, m = s["position"], s["radius"], s["mass"]
    cfg = sim.cfg
    # velocities at the last force evaluation: before the final half kick
    v_half = s["velocity"] - 0.5 * cfg.run.dt * s["force"] / m[:, None]
    first_owned = sim.nlist.first_owned.to_numpy()
    pushes = 0
    for i in range(sim.n):
        row = nl["partner"][i, : nl["count"][i]]
        assert np.all(np.diff(row) > 0)  # sorted by partner index: the owned ones last
        assert first_owned[i] == np.searchsorted(row, i)
        for k in range(nl["count"][i]):
            j = nl["partner"][i, k]
            assert nl["partner"][j, mirror[i, k]] == i
            d = x[i] - x[j]
            touching = d @ d < (r[i] + r[j]) ** 2
            if j > i:  # owned slot: the history
                if not touching:
                    assert not nl["shear"][i, k].any()
            elif not touching:  # pushed by j: nothing
                assert not nl["shear"][i, k].any() and not pushed_torque[i, k].any()
            else:  # pushed by j: the force on j, -(the force on i), whose normal part is -f_n n
                dist = np.sqrt(d @ d)
                n = d / dist
                meff = m[i] * m[j] / (m[i] + m[j])
                vn = (v_half[i] - v_half[j]) @ n
                f_n = cfg.contact.kn * (r[i] + r[j] - dist) - meff * cfg.contact.gamma_n * vn
                assert -nl["shear"][i, k] @ n == pytest.approx(f_n, rel=1e-9, abs=1e-12 * abs(f_n) + 1e-18)
                tor = pushed_torque[i, k]  # (del x F_t) / r: perpendicular to the normal
                assert abs(tor @ n) <= 1e-9 * np.linalg.norm(tor) + 1e-30
                pushes += 1
    assert pushes > sim.n  # a settled pile: ~2 contacts per particle pushed
    # the wall history masks: a bit is set exactly where the wall history is nonzero
    wall_sheared = sim.state.wall_sheared.to_numpy()
    wall_shear = sim.state.wall_shear.to_numpy()
    for i in range(sim.n):
        for k in range(6):
            assert bool((wall_sheared[i] >> k) & 1) == bool(wall_shear[i, k].any())
    assert np.any(wall_sheared != 0)


@pytest.fixture(scope="module")
def settled_pile():
    """A settled frictionless pile of 600 spheres (denser at the bottom), run on 2 workers."""
    sim = frictional_pile(n=600, **{"box.size": [1.2e-3, 1.2e-3, 3e-3], "contact.xmu": 0.0, "wall.xmu": 0.0})
    sim.set_state(velocity=np.zeros((sim.n, 3)), angular_velocity=np.zeros((sim.n, 3)))
    sim.workers = 2
    sim.settle()
    return sim


def test_workers_start_from_a_split_by_work(settled_pile):
    # a new worker count splits evenly, then by the work estimate at the next rebuild: the
    # bottom of a settled pile has more contacts, so the lower slice must hold fewer particles
    sim = settled_pile
    sim.workers = 1
    sim.step(1)
    sim.workers = 2
    sim.nlist.request_rebuild()
    sim.step(1)
    bounds = sim._engine.bounds.to_numpy()[:3]
    assert bounds[0] == 0 and bounds[2] == sim.n and 0 < bounds[1] < sim.n
    nl = sim.nlist.to_numpy()
    touching = sim.nlist.touching.to_numpy()
    work = 4 + nl["count"] + 4 * touching
    lower, upper = work[: bounds[1]].sum(), work[bounds[1]:].sum()
    assert abs(lower - upper) <= 2 * work.max()
    z = sim.get_state()["position"][:, 2]
    assert z[: sim.n // 2].mean() < z[sim.n // 2:].mean()  # insertion numbers them bottom to top
    assert touching[: sim.n // 2].sum() > touching[sim.n // 2:].sum()
    assert bounds[1] < sim.n // 2


def test_load_balance_moves_the_bound_toward_the_slower_worker(settled_pile):
    # a load-balance correction that leaves worker 0 an eighth of the particles: it steals the
    # first sweep of worker 1's top chunks at every step, and the correction grows by one step
    # (n / 512 particles, at least 1) every 16 steps; the bound is the split by work plus the
    # correction at every rebuild; the deferred particles follow it, and the trajectory is the
    # one-worker one, bitwise
    sim = settled_pile
    start = sim.get_checkpoint()
    sim.workers = 1
    sim.step(1024)
    ref = sim.get_state()
    sim.set_checkpoint(start)
    sim.workers = 2
    sim.step(1)  # a new worker count: split again by work (no correction yet)
    engine = sim._engine
    offset = sim.n // 8 - int(engine.bounds[1])
    engine.bound_offset[1] = offset
    sim.set_checkpoint(start)  # the same start; its rebuild applies the correction
    sim.step(1)
    assert abs(int(engine.bounds[1]) - sim.n // 8) <= 8
    sim.set_checkpoint(start)
    sim.step(1024)
    moved = int(engine.bound_offset[1]) - offset
    assert 1024 // 16 * 3 // 4 <= moved <= 1024 // 16, moved
    # chunks taken from each slice by the other worker: mostly from the large one (the small one
    # can lose a few when its thread is held up)
    robbed = engine.waits.to_numpy()[2::WAIT_STRIDE]
    assert robbed[1] > 1024 and robbed[1] > 20 * robbed[0], robbed[:2]
    deferred = engine.deferred.to_numpy()
    nl = sim.nlist.to_numpy()
    for i in range(sim.n):
        begin = 0 if i < engine.bounds[1] else int(engine.bounds[1])
        assert deferred[i] == (nl["count"][i] > 0 and nl["partner"][i, 0] < begin)
    listed = engine.deferred_list.to_numpy()
    assert sorted(listed[: listed[sim.n]]) == list(np.flatnonzero(deferred))
    for name in ("position", "velocity", "angular_velocity"):
        assert np.array_equal(ref[name], sim.get_state()[name]), name
