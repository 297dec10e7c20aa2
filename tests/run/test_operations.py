"""taichigran.run.operations on stand-ins for the simulation and the writer (no engine): what
each operation writes, that a replayed step is not written twice, the hooks' errors, and the
triggers of hooks."""

import math

import numpy as np
import pytest

from taichigran.run.operations import (
    EventContext, HookError, RecordObservable, RunCallback, WriteFrames, hook_trigger,
)
from taichigran.run.triggers import At, Never, Periodic


class FakeSim:
    """The part of a Simulation the operations read: get_state (counted) and the container."""

    def __init__(self):
        self.fetches = 0

    def get_state(self):
        self.fetches += 1
        n = 3
        return {"position": np.arange(3 * n, dtype=float).reshape(n, 3), "velocity": np.zeros((n, 3)),
                "angular_velocity": np.ones((n, 3)), "orientation": np.tile([1.0, 0, 0, 0], (n, 1)),
                "radius": np.full(n, 0.5)}

    def container_bounds(self):
        return np.array([0.0, 0.0, 0.25]), np.array([2.0, 3.0, 4.25])


class FakeWriter:
    def __init__(self):
        self.frames, self.user = [], []
        self.last_frame_step = None
        self._last_user = {}

    def write_frame(self, step, time, **arrays):
        self.frames.append((step, time, arrays))
        self.last_frame_step = step

    def last_user_observable_step(self, name):
        return self._last_user.get(name)

    def user_observable_shape(self, name):
        return ()  # the scalar observables of these tests

    def write_user_observable(self, name, step, time, value):
        self.user.append((name, step, time, value))
        self._last_user[name] = step


def test_the_context_fetches_the_state_once_and_can_stop_the_run():
    sim = FakeSim()
    ctx = EventContext(sim, step=5, time=5e-6)
    assert ctx.state is ctx.state and sim.fetches == 1
    lines = []
    ctx = EventContext(sim, 6, 6e-6, log=lines.append)
    ctx.log(42)
    assert lines == ["42"] and ctx.stop_reason is None
    ctx.stop()
    assert ctx.stop_reason == "a callback asked to stop"
    ctx.stop("phi reached")
    assert ctx.stop_reason == "phi reached"


def test_write_frames_writes_the_state_and_the_container_once_per_step():
    writer = FakeWriter()
    op = WriteFrames(writer, Periodic(10))
    sim = FakeSim()
    op.act(EventContext(sim, 10, 1e-5))
    op.act(EventContext(sim, 10, 1e-5))  # a resumed run replays its checkpoint step
    assert len(writer.frames) == 1
    step, time, arrays = writer.frames[0]
    assert (step, time) == (10, 1e-5)
    assert np.array_equal(arrays["position"], sim.get_state()["position"])
    assert np.array_equal(arrays["box_offset"], [0.0, 0.0, 0.25]) and np.array_equal(arrays["box_edges"], [2.0, 3.0, 4.0])


def test_a_user_observable_is_recorded_as_float64_at_each_new_step():
    writer = FakeWriter()
    op = RecordObservable("top", lambda ctx, scale: scale * ctx.state["position"][:, 2].max(), {"scale": 2.0}, "m",
                          Periodic(1), writer, label="hooks.top")
    op.act(EventContext(FakeSim(), 3, 3e-6))
    op.act(EventContext(FakeSim(), 3, 3e-6))
    assert len(writer.user) == 1
    name, step, _, value = writer.user[0]
    assert (name, step) == ("top", 3) and value.dtype == np.float64 and float(value) == 16.0


@pytest.mark.parametrize("func, message", [
    (lambda ctx: math.nan, "returned NaN or inf at shaking step 4"),
    (lambda ctx: "high", "returned str at shaking step 4, not a number"),
    (lambda ctx: 1 / 0, "raised ZeroDivisionError at shaking step 4"),
])
def test_a_failing_observable_is_a_hook_error_naming_it_and_the_step(func, message):
    op = RecordObservable("top", func, {}, "", Periodic(1), FakeWriter(), label="hooks.top")
    with pytest.raises(HookError, match="hooks.top") as info:
        op.act(EventContext(FakeSim(), 4, 4e-6))
    assert message in str(info.value)


def test_a_callback_gets_its_params_and_its_errors_name_it():
    seen = []
    RunCallback("c", lambda ctx, phi: seen.append((ctx.step, phi)), {"phi": 0.6}, Never()).act(
        EventContext(FakeSim(), 7, 7e-6))
    assert seen == [(7, 0.6)]
    with pytest.raises(HookError, match=r"hooks\.c raised KeyError at shaking step 8"):
        RunCallback("c", lambda ctx: {}["x"], {}, Never(), label="hooks.c").act(EventContext(FakeSim(), 8, 8e-6))


def test_hook_triggers_from_every_at_and_the_default():
    dt = 1e-3
    assert isinstance(hook_trigger(0.0, [], dt), Never)
    t = hook_trigger(0.0, [], dt, default_every=5e-3)
    assert isinstance(t, Periodic) and t.period == 5
    t = hook_trigger(0.0, [2e-3, 7e-3], dt)
    assert isinstance(t, At) and t.steps == [2, 7]
    t = hook_trigger(4e-3, [3e-3], dt, always=[10])
    assert [s for s in range(13) if t(s)] == [0, 3, 4, 8, 10, 12]
