"""The CPU schedule's workers (white box): the fallback when they cannot run at once, the split
of the slices by work, the load balance, stealing and the deferred particles; each case checks
that the trajectory stays the one-worker one, bitwise."""

import numpy as np
import pytest
import taichi as ti

from support.engine_cases import frictional_pile, trajectory


def test_more_workers_than_threads_fall_back_to_one():
    ref = trajectory(frictional_pile(), [2000])  # (Taichi is initialized from here on)
    threads = ti.lang.impl.current_cfg().cpu_max_num_threads
    sim = frictional_pile()
    sim.workers = threads + 1  # they cannot all run at once: no work is done, then one worker does it
    with pytest.warns(RuntimeWarning, match="could not run at once"):
        c = trajectory(sim, [2000])
    assert sim.workers == 1
    assert np.array_equal(ref[-1], c[-1])



@pytest.fixture(scope="module")
def settled_pile():
    """A settled frictionless pile of 600 spheres (denser at the bottom), run on 2 workers; dt =
    1e-6 s (the pile's frictionless stability limit is ~1e-5 s; the test needs a settled pile, not
    its history)."""
    sim = frictional_pile(n=600, **{"box.size": [1.2e-3, 1.2e-3, 3e-3], "contact.xmu": 0.0, "wall.xmu": 0.0,
                                    "run.dt": 1e-6})
    sim.set_state(velocity=np.zeros((sim.n, 3)), angular_velocity=np.zeros((sim.n, 3)))
    sim.workers = 2
    sim.worker_count.adapting = False  # two workers in one launch per call, whatever the machine's load
    sim.settle()
    return sim


def split_by_work(work) -> int:
    """The bound of two slices of about equal work: the first particle i with 2 sum(work[:i]) >= total."""
    before = np.concatenate([[0], np.cumsum(work)[:-1]])
    return int(np.argmax(2 * before >= work.sum()))


def split_anew(sim) -> np.ndarray:
    """The two workers' bounds after a new worker count and a rebuild: split by work, no correction."""
    sim.workers = 1
    sim.step(1)
    sim.workers = 2
    sim.nlist.request_rebuild()
    sim.step(1)
    bounds = sim._engine.worker_schedule.bounds.to_numpy()[:3]
    assert bounds[0] == 0 and bounds[2] == sim.n
    return bounds


def test_workers_start_from_a_split_by_work(settled_pile):
    # a new worker count splits evenly, then by the work estimate at the next rebuild: without
    # pair friction 4 + listed partners (the pair loop runs over all of them without a branch)
    sim = settled_pile
    bounds = split_anew(sim)
    assert bounds[1] == split_by_work(4 + sim.nlist.to_numpy()["count"]) != sim.n // 2


def test_with_pair_friction_the_split_also_weighs_the_touching_partners(settled_pile):
    # with friction the law runs for the touching pairs only: they count once more
    sim = settled_pile
    start = sim.get_checkpoint()
    sim.set_friction(0.1, 0.0)  # pair friction only (the walls' tangential spring needs a shorter dt)
    bounds = split_anew(sim)
    count = sim.nlist.to_numpy()["count"]
    touching = sim.nlist.touching.to_numpy()
    assert bounds[1] == split_by_work(4 + count + touching) != split_by_work(4 + count)
    sim.set_friction(0.0, 0.0)
    sim.set_checkpoint(start)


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
    schedule = sim._engine.worker_schedule
    offset = sim.n // 8 - int(schedule.bounds[1])
    schedule.bound_offset[1] = offset
    sim.set_checkpoint(start)  # the same start; its rebuild applies the correction
    sim.step(1)
    assert abs(int(schedule.bounds[1]) - sim.n // 8) <= 8
    sim.set_checkpoint(start)
    sim.step(1024)
    moved = int(schedule.bound_offset[1]) - offset
    assert 1024 // 16 * 3 // 4 <= moved <= 1024 // 16, moved
    # chunks taken from each slice by the other worker: mostly from the large one (the small one
    # can lose a few when its thread is held up)
    robbed = schedule.balance.robbed_since_split.to_numpy()
    assert robbed[1] > 1024 and robbed[1] > 20 * robbed[0], robbed[:2]
    deferred = schedule.deferred.to_numpy()
    nl = sim.nlist.to_numpy()
    for i in range(sim.n):
        begin = 0 if i < schedule.bounds[1] else int(schedule.bounds[1])
        assert deferred[i] == (nl["count"][i] > 0 and nl["partner"][i, 0] < begin)
    listed = schedule.deferred_list.to_numpy()
    assert sorted(listed[: listed[sim.n]]) == list(np.flatnonzero(deferred))
    for name in ("position", "velocity", "angular_velocity"):
        assert np.array_equal(ref[name], sim.get_state()[name]), name
