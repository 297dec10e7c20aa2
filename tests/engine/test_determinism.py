"""Bitwise reproducibility and the contact history across neighbour-list rebuilds."""

import itertools

import numpy as np
import pytest

from taichigran.engine.worker_count import WorkerCount

from support.engine_cases import frictional_pile, trajectory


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


class ScriptedWorkers(WorkerCount):
    """Launches of the (steps, workers) of ``script``, in turn and again: forced switches of the
    worker count in the middle of a step(n) call, wherever the script puts them."""

    def __init__(self, script):
        super().__init__()
        self._script = itertools.cycle(script)
        self._next = next(self._script)
        self.launches = []

    def workers(self, most):
        return min(most, self._next[1])

    def launch_steps(self, remaining, workers):
        return min(remaining, self._next[0])

    def launched(self, workers, steps, seconds, step, measured=True):
        self.launches.append((steps, workers))
        self._next = next(self._script)


def test_switches_of_the_worker_count_mid_run_keep_the_trajectory_bitwise():
    """The adaptive worker count (engine/worker_count.py) changes the workers and the length of
    the launches between any two steps: at odd and even steps, right after a rebuild or a
    load-balance adjustment, for one step or many. Every such run is bitwise the unswitched one."""
    ref_sim = frictional_pile()
    ref_sim.workers = 2
    ref_sim.worker_count.adapting = False  # 6,000 steps in one launch on two workers
    ref = trajectory(ref_sim, [6000])[-1]
    assert ref_sim.nlist.rebuilds > 5
    for script in ([(7, 2), (1, 1), (300, 2), (16, 1), (1000, 2), (33, 1)],
                   [(1, 1), (1, 2), (2, 1), (997, 2)],
                   [(17, 2), (15, 2), (600, 1)]):
        sim = frictional_pile()
        sim.workers = 2
        sim.worker_count = ScriptedWorkers(script)
        assert np.array_equal(trajectory(sim, [6000])[-1], ref), script
        assert sim.workers == 2 and {w for _, w in sim.worker_count.launches} == {1, 2}
        assert len(sim.worker_count.launches) > len(script)


def test_history_survives_forced_rebuilds():
    ref = frictional_pile()
    ref.step(2000)
    shear = ref.nlist.rows(ref.nlist.shear_history)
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
    amnesic.nlist.shear_history.fill(0.0)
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
    assert np.abs(ref.nlist.rows(ref.nlist.shear_history)).max() > 0  # histories to carry over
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
    vector (zero for an open contact), which the partner subtracts; rows are sorted by partner index.
    The last step runs the per-step kernels (a force hook selects them), which push every contact
    into the slots; the CPU workers sum most pushes on arrival instead, and leave the sums clear."""
    sim = frictional_pile()
    sim.settle()
    sim.step(1999)
    assert not sim.nlist.arrived_force.to_numpy().any() and not sim.nlist.arrived_torque.to_numpy().any()
    sim.force_hooks.append(lambda s: None)
    sim.step(1)
    nl = sim.nlist.to_numpy()
    mirror = sim.nlist.rows(sim.nlist.mirror)
    history = sim.nlist.rows(sim.nlist.shear_history)  # the owner's slots
    pushed_force = sim.nlist.rows(sim.nlist.pushed_force)  # the partner's slots
    pushed_torque = sim.nlist.rows(sim.nlist.pushed_torque)
    assert np.array_equal(nl["shear"], history)  # a checkpoint stores the slots' vec3 as "shear"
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
                    assert not history[i, k].any()
            elif not touching:  # pushed by j: nothing
                assert not pushed_force[i, k].any() and not pushed_torque[i, k].any()
            else:  # pushed by j: the force on j, -(the force on i), whose normal part is -f_n n
                dist = np.sqrt(d @ d)
                n = d / dist
                meff = m[i] * m[j] / (m[i] + m[j])
                vn = (v_half[i] - v_half[j]) @ n
                f_n = cfg.contact.kn * (r[i] + r[j] - dist) - meff * cfg.contact.gamma_n * vn
                assert -pushed_force[i, k] @ n == pytest.approx(f_n, rel=1e-9, abs=1e-12 * abs(f_n) + 1e-18)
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


def test_steps_beyond_a_launch_are_split_into_launches_bitwise(monkeypatch):
    """A kernel launch takes its step count as an int32: longer steps go in launches of at most
    MAX_LAUNCH_STEPS, with the same trajectory (here launches of 7 steps)."""
    from taichigran.engine import simulation

    a = trajectory(frictional_pile(), [3000, 3000])
    monkeypatch.setattr(simulation, "MAX_LAUNCH_STEPS", 7)
    sim, launches = frictional_pile(), []
    advance = sim._advance
    monkeypatch.setattr(sim, "_advance", lambda n: (launches.append(n), advance(n)))
    b = trajectory(sim, [6000])
    assert sum(launches) == 6000 and max(launches) == 7
    assert np.array_equal(a[-1], b[-1])
