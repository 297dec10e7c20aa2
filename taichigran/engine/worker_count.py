"""How many CPU workers the next launch of the CPU schedule gets: all of them on a quiet machine,
fewer while other processes want the cores (:class:`WorkerCount`).

The workers of :mod:`~taichigran.engine.cpu_schedule` meet at spin barriers. When the operating
system deschedules one of them (another run, a compile, a browser wants the core), the others
spin until it comes back, and a step that takes 0.1 ms waits a time slice of a few ms: two
default runs on 2 cores made 13x less progress each, and one run beside a busy process was half
as fast as one worker would be. A barrier cannot give the core up from inside a Taichi kernel
(a call out to ``sched_yield`` compiles its address into the kernel, and Taichi's offline cache
then hands that address to the next process, where it points elsewhere), so the count of
workers is chosen between launches instead, from what the launches measure:

- a ``step(n)`` is split into launches of about LAUNCH_SECONDS of wall time on all workers,
  FEWER_LAUNCH_SECONDS on fewer, WINDOW_SECONDS for a probe (any split gives bitwise the same
  trajectory; one worker allowed: no split), and their times are pooled into windows of at least
  WINDOW_SECONDS: one rate (steps/s) per window, at the count it ran on;
- a window *suspect* of contention is one whose workers waited for a core a CONTENDED_SHARE of
  their time (the run-queue wait of this process' threads, Linux ``/proc/self/task/*/schedstat``),
  or one SLOWER than the recent windows at the same count, or, where the run-queue wait cannot be
  read, one taken while the load average exceeds the cores;
- after a suspect window, the next window *probes* half the workers; if they make BETTER times
  more steps/s the run continues on them, else it stays, takes the slower rate as its new normal
  and looks for suspects again after 1 window, then 2, 4, ... up to PROBE_BACKOFF_MAX while such
  probes lose (a window that straddles the start of a contention may ask too early);
- on fewer workers than allowed, a window at twice the workers is probed after PROBE_UP_AFTER
  seconds (doubling, up to PROBE_UP_MAX, while such probes lose), unless the machine's runnable
  tasks (Linux ``/proc/stat``) leave too few cores free for them: when the cores are free again
  the run goes back to full speed.

Every change is kept in ``changes`` (step, from, to, the rates, the reason) and said through
``log`` (a callable taking one line, e.g. a run's log.txt). The worker count never changes the
trajectory (the schedule is bitwise that of one worker), only the speed.
"""

from __future__ import annotations

import os
import statistics
import time
from collections import deque
from dataclasses import dataclass

LAUNCH_SECONDS = 0.25  # [s] the wall time a launch on all workers is sized for
FEWER_LAUNCH_SECONDS = 1.0  # [s] the same on fewer (each launch wakes the thread pool: on a busy machine that waits)
FIRST_LAUNCH_STEPS = 4  # steps of the first launch (it compiles), doubled until a launch is measured
WINDOW_SECONDS = 0.3  # [s] launch time pooled into one rate sample
RECENT_WINDOWS = 5  # windows per count whose median is "the recent past"
SLOWER = 0.7  # a window below this fraction of the recent median at its count is suspect
CONTENDED_SHARE = 0.1  # the workers waited for a core this fraction of the window's time
BETTER = 1.1  # a probed count is taken when it makes this many times the steps/s
PROBE_BACKOFF_MAX = 64  # windows before a probe down may be repeated, doubling from 1 while such probes lose
PROBE_UP_AFTER = 2.0  # [s] wall time on fewer workers before the first probe of more
PROBE_UP_MAX = 64.0  # [s] the longest wait between two probes of more workers


def run_queue_wait_ns() -> int | None:
    """Nanoseconds this process' threads have spent runnable but waiting for a CPU (the sum of
    the second column of Linux' /proc/self/task/*/schedstat); None where it cannot be read."""
    try:
        tasks = os.listdir("/proc/self/task")
    except OSError:
        return None
    total = 0
    for tid in tasks:
        try:
            with open(f"/proc/self/task/{tid}/schedstat", "rb") as fh:
                total += int(fh.read().split()[1])
        except (OSError, IndexError, ValueError):
            continue  # a thread that ended meanwhile
    return total


def runnable_tasks() -> int | None:
    """The tasks runnable on the machine now, this thread among them (Linux' /proc/stat
    procs_running); None where it cannot be read."""
    try:
        with open("/proc/stat", "rb") as fh:
            for line in fh:
                if line.startswith(b"procs_running "):
                    return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        return None
    return None


def load_average() -> float | None:
    """The 1-minute load average (None where the system has none)."""
    try:
        return os.getloadavg()[0]
    except (AttributeError, OSError):
        return None


def usable_cores() -> int:
    """The cores this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class WorkerChange:
    """One change of the worker count: at engine ``step``, from ``before`` to ``after`` workers,
    which made ``rate_before`` and ``rate_after`` steps/s, for ``reason`` (a phrase)."""

    step: int
    before: int
    after: int
    rate_before: float
    rate_after: float
    reason: str


@dataclass
class _Probe:
    """A window on ``target`` workers that decides whether to leave ``base`` (which made
    ``base_rate`` steps/s) for them; ``reason``: why (a phrase; "up" for more workers)."""

    base: int
    target: int
    base_rate: float
    reason: str


class WorkerCount:
    """The workers of each launch (see the module docstring).

    ``adapting``: False keeps every launch on the most workers allowed, in one launch per call
    (a white-box test of the schedule, a comparison); ``changes``: the :class:`WorkerChange`
    list; ``log``: called with a one-line message at each change (None: only ``changes``).
    ``clock`` (wall time [s]), ``wait_ns`` (run-queue wait [ns] or None) and ``load`` (load
    average or None) are the measurements, replaceable for tests; ``cores``: the cores of the
    load-average test (default: those this process may use).
    """

    def __init__(self, clock=time.perf_counter, wait_ns=run_queue_wait_ns, load=load_average, cores=None,
                 runnable=runnable_tasks):
        self.clock, self.wait_ns, self.load = clock, wait_ns, load
        self.cores = cores if cores is not None else usable_cores()
        # the machine-wide count of runnable tasks says how many cores are free only where all are ours
        self.runnable = runnable if cores is not None or self.cores == (os.cpu_count() or 0) else (lambda: None)
        self.adapting = True
        self.log = None
        self.changes: list[WorkerChange] = []
        self.most = 0  # the most workers allowed (Simulation.workers)
        self.current = 0  # the workers in use (0: not chosen yet, the most)
        self._recent: dict[int, deque] = {}  # workers -> the rates of their latest windows
        self._probe: _Probe | None = None
        self._down_backoff = 0  # windows before a probe down may be tried again
        self._down_wait = 1  # the backoff after the next lost probe down
        self._up_wait = PROBE_UP_AFTER
        self._fewer_since = 0.0
        self._first_steps = FIRST_LAUNCH_STEPS
        self._last_launch: dict[int, float] = {}  # workers -> steps/s of their latest launch
        self._window = None  # [workers, steps, seconds, run-queue wait at its start]
        self._wait_mark = None  # the run-queue wait [ns] at the end of the latest launch

    # ---- the next launch ----------------------------------------------------------------------
    def workers(self, most: int) -> int:
        """The workers of the next launch, at most ``most`` (Simulation.workers)."""
        self.most = most = max(1, int(most))
        if not self.adapting:
            return most
        self.current = min(self.current or most, most)
        if self._probe is not None:
            return min(self._probe.target, most)
        return self.current

    def launch_steps(self, remaining: int, workers: int) -> int:
        """Steps of the next launch on ``workers`` (of ``remaining``): about LAUNCH_SECONDS on all
        workers, FEWER_LAUNCH_SECONDS on fewer, WINDOW_SECONDS in a probe, at the rate of the latest
        launch on that count (FIRST_LAUNCH_STEPS, doubling, until a launch is measured); all of
        them where one worker is all there is."""
        if not self.adapting or self.most <= 1:
            return remaining
        # its latest launch (a collapse shortens the next one at once), else (a probe) the current count's
        rate = self._last_launch.get(workers) or self._last_launch.get(self.current)
        if rate is None:
            steps, self._first_steps = self._first_steps, 2 * self._first_steps
        else:
            seconds = (WINDOW_SECONDS if self._probe is not None else
                       LAUNCH_SECONDS if workers >= self.most else FEWER_LAUNCH_SECONDS)
            steps = max(1, int(rate * seconds))
        return max(1, min(remaining, steps))

    def launched(self, workers: int, steps: int, seconds: float, step: int, measured: bool = True) -> None:
        """A launch of ``steps`` steps on ``workers`` took ``seconds`` [s] of wall time; ``step``:
        the engine step after it; ``measured``: False for a launch whose time is not the steps'
        (it compiled the kernel)."""
        if not self.adapting:
            return
        w = self._window
        before, self._wait_mark = self._wait_mark, self.wait_ns()  # the run-queue wait when it began, and now
        if not measured:
            self._window = None
            return
        self._last_launch[workers] = steps / max(seconds, 1e-9)
        if w is None or w[0] != workers:
            w = self._window = [workers, 0, 0.0, before]
        w[1] += steps
        w[2] += seconds
        if w[2] >= WINDOW_SECONDS:
            self._window = None
            wait = self._wait_mark
            share = None if wait is None or w[3] is None else (wait - w[3]) * 1e-9 / (w[2] * workers)
            self._decide(workers, w[1] / w[2], share, step)

    # ---- the choice ---------------------------------------------------------------------------
    def _rate(self, workers: int) -> float | None:
        recent = self._recent.get(workers)
        return statistics.median(recent) if recent else None

    def _remember(self, workers: int, rate: float, fresh: bool = False) -> None:
        if fresh or workers not in self._recent:
            self._recent[workers] = deque(maxlen=RECENT_WINDOWS)
        self._recent[workers].append(rate)

    def _decide(self, workers: int, rate: float, share: float | None, step: int) -> None:
        probe, self._probe = self._probe, None
        if probe is not None and workers == probe.target:
            self._probed(probe, rate, step)
            return
        reference = self._rate(workers)
        self._remember(workers, rate)
        if workers != self.current:
            return
        if self._down_backoff:
            self._down_backoff -= 1
        elif workers > 1:
            reason = self._suspect(rate, reference, share)
            if reason is not None:
                self._probe = _Probe(workers, max(1, workers // 2), rate, reason)
                return
        if workers < self.most and self.clock() - self._fewer_since >= self._up_wait:
            target = min(self.most, 2 * workers)
            running = self.runnable()  # between launches: this thread and the other processes' tasks
            if running is not None and self.cores - (running - 1) < target:
                self._fewer_since = self.clock()  # no free cores for them: look again after the same wait
                return
            self._probe = _Probe(workers, target, self._rate(workers), "up")

    def _suspect(self, rate: float, reference: float | None, share: float | None) -> str | None:
        """Why a window at the current count suggests that the workers do not get the cores
        (None: it does not)."""
        if share is not None and share >= CONTENDED_SHARE:
            return f"its workers waited for a core {100 * min(share, 1.0):.0f} % of the time"
        if reference is not None and rate < SLOWER * reference:
            return f"the steps got {reference / rate:.1f}x slower"
        if share is None:
            load = self.load()
            if load is not None and load > self.cores + 0.5:
                return f"the load average is {load:.1f} on {self.cores} cores"
        return None

    def _probed(self, probe: _Probe, rate: float, step: int) -> None:
        """The end of a probe window, which made ``rate`` steps/s on probe.target workers."""
        if rate > BETTER * probe.base_rate:
            self._change(step, probe, rate)
            self._down_wait = 1
            self._remember(probe.target, rate, fresh=True)
            self._remember(probe.base, probe.base_rate, fresh=True)  # what it makes now (sizes its probes)
            self._up_wait = PROBE_UP_AFTER
            self._fewer_since = self.clock()
            return
        self._remember(probe.target, rate)
        if probe.reason == "up":
            self._up_wait = min(2 * self._up_wait, PROBE_UP_MAX)
            self._fewer_since = self.clock()
        else:
            self._down_backoff, self._down_wait = self._down_wait, min(2 * self._down_wait, PROBE_BACKOFF_MAX)
            self._remember(probe.base, probe.base_rate, fresh=True)  # its new normal

    def _change(self, step: int, probe: _Probe, rate: float) -> None:
        reason = "the cores are free again" if probe.reason == "up" else probe.reason
        change = WorkerChange(step, probe.base, probe.target, probe.base_rate, rate, reason)
        self.current = probe.target
        self.changes.append(change)
        if self.log is not None:
            self.log(describe(change))


def describe(change: WorkerChange) -> str:
    """The log line of a change of the worker count."""
    c = change
    why = c.reason if c.after > c.before else f"{c.reason}: other processes want the cores"
    return (f"CPU workers {c.before} -> {c.after} at step {c.step}: {c.before} made {c.rate_before:,.0f} steps/s, "
            f"{c.after} {c.rate_after:,.0f} ({why})")
