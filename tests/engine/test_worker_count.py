"""The choice of the CPU worker count between launches (engine/worker_count.py), fed with
measurements of a machine made up here: steps/s per worker count, the share of time the workers
wait for a core, the load average, and a clock. (That a change of the count keeps the trajectory
bitwise is tested in test_determinism.py.)"""

import pytest

from taichigran.engine import worker_count as wc
from taichigran.engine.worker_count import WorkerCount, describe


class Machine:
    """A made-up machine: ``rate(workers, t)`` steps/s and ``waiting(workers, t)`` (the share of its
    time each worker waits for a core) at wall time t [s]; ``schedstat``: whether the run-queue
    wait can be read; ``load``: the load average; ``others(t)``: the other processes' runnable
    tasks (None: they cannot be read)."""

    def __init__(self, rate, waiting=lambda w, t: 0.0, schedstat=True, load=1.0, others=lambda t: 0):
        self.rate, self.waiting, self.schedstat, self.load_average = rate, waiting, schedstat, load
        self.others = others
        self.t = 0.0
        self.wait = 0.0  # [ns]

    def policy(self) -> WorkerCount:
        def runnable():
            others = self.others(self.t)
            return None if others is None else others + 1

        return WorkerCount(clock=lambda: self.t, wait_ns=lambda: int(self.wait) if self.schedstat else None,
                           load=lambda: self.load_average, cores=2, runnable=runnable)

    def run(self, policy: WorkerCount, seconds: float, most: int = 2) -> list:
        """Launches for ``seconds`` of wall time; the worker count of each."""
        counts = []
        end = self.t + seconds
        step = 0
        while self.t < end:
            w = policy.workers(most)
            k = policy.launch_steps(10**9, w)
            dt = k / self.rate(w, self.t)
            self.t += dt
            self.wait += self.waiting(w, self.t) * dt * w * 1e9
            step += k
            policy.launched(w, k, dt, step)
            counts.append(w)
        return counts


def test_a_quiet_machine_stays_on_all_workers_in_launches_of_a_quarter_second():
    m = Machine(rate=lambda w, t: 1600.0 * w * (1.0 + 0.05 * ((int(t * 7) % 3) - 1)))  # 5 % noise
    p = m.policy()
    counts = m.run(p, 60.0)
    assert set(counts) == {2} and p.changes == []
    # the launches grow from FIRST_LAUNCH_STEPS to about LAUNCH_SECONDS of steps
    assert p.launch_steps(10**9, 2) == pytest.approx(3200 * wc.LAUNCH_SECONDS, rel=0.1)
    assert p.launch_steps(100, 2) == 100


@pytest.mark.parametrize("tasks_readable", [True, False])
def test_contention_drops_to_one_worker_and_full_speed_returns_when_the_cores_are_free(tasks_readable):
    # from t = 10 s to 40 s another run wants the cores: two workers collapse (13x), one does not;
    # the other run's worker is runnable all along (where the runnable tasks can be read)
    busy = lambda t: 10.0 <= t < 40.0  # noqa: E731
    rate = lambda w, t: (800.0 if w == 2 else 5400.0) if busy(t) else (10900.0 if w == 2 else 6600.0)  # noqa: E731
    waiting = lambda w, t: 0.5 if busy(t) and w == 2 else 0.0  # noqa: E731
    m = Machine(rate, waiting, others=(lambda t: 1 if busy(t) else 0) if tasks_readable else (lambda t: None))
    p = m.policy()
    lines = []
    p.log = lines.append
    m.run(p, 10.0)
    assert p.changes == [] and p.current == 2
    m.run(p, 6.0)  # the launch that began before holds on for 3.4 s (sized at 10,900 steps/s, run at 800)
    assert [(c.before, c.after) for c in p.changes] == [(2, 1)]
    down = p.changes[0]
    # the window at two workers that asked for the probe began before the contention did
    assert 800.0 <= down.rate_before < 2000.0 and down.rate_after == pytest.approx(5400.0)
    assert "waited for a core" in down.reason
    assert lines == [describe(down)] and lines[0].startswith("CPU workers 2 -> 1 at step ")
    assert f"{down.rate_before:,.0f} steps/s" in lines[0] and "1 5,400 (" in lines[0]
    assert "other processes want the cores" in lines[0]
    # on one worker the launches are longer (each wakes the thread pool, slow on a busy machine)
    assert p.launch_steps(10**9, 1) == pytest.approx(5400 * wc.FEWER_LAUNCH_SECONDS, rel=0.01)
    # still busy: no free core for a second worker, so no probe of two where the runnable tasks
    # say so, else probes of two, ever rarer (2, 4, 8, 16 s apart)
    counts = m.run(p, 24.0)
    assert len(p.changes) == 1 and p.workers(2) == 1
    probes = sum(1 for a, b in zip(counts, counts[1:]) if (a, b) == (1, 2))
    assert probes == 0 if tasks_readable else 2 <= probes <= 4
    m.run(p, 20.0)  # free again: back to two workers within the latest wait between probes
    assert [(c.before, c.after) for c in p.changes] == [(2, 1), (1, 2)]
    assert p.changes[1].reason == "the cores are free again" and p.workers(2) == 2
    assert lines[1].startswith("CPU workers 1 -> 2") and "10,900" in lines[1]


def test_a_slowdown_of_the_physics_alone_keeps_all_workers():
    # from t = 5 s both counts are 2x slower (say, more contacts): the drop asks for one probe of
    # one worker, which loses; the slower rate becomes the reference, and no change is made
    rate = lambda w, t: (1600.0 * w) * (0.5 if t >= 5.0 else 1.0)  # noqa: E731
    m = Machine(rate, schedstat=False)
    p = m.policy()
    counts = m.run(p, 30.0)
    assert p.changes == [] and p.workers(2) == 2
    probes = sum(1 for a, b in zip(counts, counts[1:]) if (a, b) == (2, 1))
    assert probes == 1


def test_without_the_run_queue_a_rate_drop_or_a_high_load_average_starts_a_probe():
    # no schedstat (not Linux): a run that starts beside a busy process sees no drop, but the
    # load average exceeds the cores; one worker is then faster
    rate = lambda w, t: 3300.0 if w == 2 else 6600.0  # noqa: E731
    m = Machine(rate, schedstat=False, load=3.2)
    p = m.policy()
    m.run(p, 5.0)
    assert [(c.before, c.after) for c in p.changes] == [(2, 1)]
    assert "load average is 3.2 on 2 cores" in p.changes[0].reason
    # on a quiet machine the load average is the run's own: no probe
    m = Machine(lambda w, t: 1600.0 * w, schedstat=False, load=2.1)
    p = m.policy()
    assert set(m.run(p, 20.0)) == {2}
    # the drop of a run already going, without any load average
    m = Machine(lambda w, t: (10900.0 if t < 5 else 800.0) if w == 2 else 5400.0, schedstat=False, load=None)
    p = m.policy()
    m.run(p, 10.0)
    assert [(c.before, c.after) for c in p.changes] == [(2, 1)] and "slower" in p.changes[0].reason


def test_not_adapting_runs_every_step_in_one_launch_on_the_most_workers():
    p = WorkerCount()
    p.adapting = False
    assert p.workers(4) == 4 and p.launch_steps(12345, 4) == 12345
    p.launched(4, 12345, 100.0, 12345)  # nothing is measured
    assert p.workers(4) == 4 and p.changes == []


def test_one_worker_allowed_is_one_worker_in_one_launch_per_call():
    p = Machine(lambda w, t: 1000.0).policy()
    assert p.workers(1) == 1 and p.launch_steps(12345, 1) == 12345
    p.adapting = False
    assert p.workers(0) == 1


def test_the_run_queue_wait_of_this_process_reads_or_is_none():
    wait = wc.run_queue_wait_ns()
    assert wait is None or wait >= 0
    assert wc.usable_cores() >= 1
