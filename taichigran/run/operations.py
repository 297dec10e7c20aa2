"""Operations of a run: what acts on the simulation at its trigger's steps (HOOMD's writers/computes).

An operation has a :class:`~taichigran.run.triggers.Trigger` and one method, ``act(ctx)``, called
by the run loop at every step where the trigger fires. ``ctx`` is an :class:`EventContext`: the
shaking step and time, the simulation, and ``ctx.state`` (``sim.get_state()``, fetched at most
once per event step and shared by every operation acting there).

User code can add its own: any object with ``trigger`` and ``act(ctx)`` appended to
``Run.operations`` runs in the same loop (in list order, after the built-in ones). The hooks of
a preset (:mod:`taichigran.scripting.hooks`) become :class:`RecordObservable` and
:class:`RunCallback` operations; what they raise, or an observable's NaN, ends the run as a
:class:`HookError` naming the hook and the step.
"""

from __future__ import annotations

import numpy as np

from ..errors import SimulationError
from .observables import box_of, measure
from .triggers import Trigger


class HookError(SimulationError):
    """User code failed during a run (raised, or returned NaN): the message names the hook and the step."""


class EventContext:
    """What an operation sees at an event: ``step`` (shaking clock), ``time`` [s], ``sim``, the
    lazily fetched ``state`` dict of ``sim.get_state()``, ``observables`` (the latest built-in
    scalar observables, name -> float), ``log(text)`` (a line in the run's log) and
    ``stop(reason)`` (end the run cleanly after this event: the last frame, the observables and
    a checkpoint are written)."""

    def __init__(self, sim, step: int, time: float, observables=None, log=None):
        self.sim = sim
        self.step = int(step)
        self.time = float(time)
        self.observables = observables if observables is not None else {}
        self._log = log or print
        self._state = None
        self.stop_reason = None

    @property
    def state(self) -> dict:
        if self._state is None:
            self._state = self.sim.get_state()
        return self._state

    def log(self, text: str) -> None:
        self._log(str(text))

    def stop(self, reason: str = "") -> None:
        self.stop_reason = reason or "a callback asked to stop"


class Operation:
    """Base class: ``trigger`` says when, ``act(ctx)`` what."""

    trigger: Trigger

    def act(self, ctx: EventContext) -> None:
        raise NotImplementedError


class AccumulateMSD(Operation):
    """Feed the (r)MSD accumulator and store what changed in the trajectory."""

    def __init__(self, accumulator, writer):
        self.accumulator = accumulator
        self.writer = writer
        self.trigger = accumulator.trigger

    def act(self, ctx):
        changed = self.accumulator.update(ctx.step, ctx.state)
        means = self.accumulator.means if changed["means"] else {}
        pf = self.accumulator.packing_fraction if changed["packing_fraction"] else None
        if means or pf is not None or changed["per_particle"]:
            self.writer.write_msd(means, packing_fraction=pf, per_particle=changed["per_particle"])


class WriteFrames(Operation):
    """Append a frame (positions, velocities, angular velocities, orientations, box) to trajectory.h5."""

    def __init__(self, writer, trigger):
        self.writer = writer
        self.trigger = trigger

    def act(self, ctx):
        if self.writer.last_frame_step is not None and self.writer.last_frame_step >= ctx.step:
            return  # already written (a resumed run replays its checkpoint step)
        s = ctx.state
        box = box_of(ctx.sim)
        self.writer.write_frame(
            ctx.step, ctx.time, position=s["position"], velocity=s["velocity"],
            angular_velocity=s["angular_velocity"], orientation=s["orientation"],
            box_edges=box.edges, box_offset=box.lower,
        )


class WriteObservables(Operation):
    """Append one row of the scalar observables; remembers the latest for the progress display."""

    def __init__(self, writer, trigger):
        self.writer = writer
        self.trigger = trigger
        self.latest: dict = {}

    def act(self, ctx):
        if self.writer.last_observable_step is not None and self.writer.last_observable_step >= ctx.step:
            return
        values = measure(ctx.sim, ctx.state)
        self.writer.write_observables(ctx.step, ctx.time, values)
        self.latest = values


def _call_hook(label, func, ctx, params):
    try:
        return func(ctx, **params)
    except HookError:
        raise
    except (Exception, SystemExit) as exc:  # sys.exit() in user code ends no run: ctx.stop() does
        raise HookError(f"{label} raised {type(exc).__name__} at shaking step {ctx.step}: {exc}") from exc


class RecordObservable(Operation):
    """A user observable: ``func(ctx, **params)`` (a number or an array of a fixed shape),
    appended to ``/observables/NAME`` of trajectory.h5 at its trigger's steps; ``latest``: the
    last value written (None before the first)."""

    def __init__(self, name, func, params, unit, trigger, writer=None, label=None):
        self.name = name
        self.label = label or name
        self.func = func
        self.params = dict(params)
        self.unit = unit
        self.trigger = trigger
        self.writer = writer
        self.latest = None

    def evaluate(self, ctx) -> np.ndarray:
        """The value now (float64); HookError when it raises, is not numeric or holds NaN."""
        value = _call_hook(self.label, self.func, ctx, self.params)
        try:
            value = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise HookError(f"{self.label} returned {type(value).__name__} at shaking step {ctx.step}, "
                            "not a number or an array of numbers") from None
        if not np.all(np.isfinite(value)):
            raise HookError(f"{self.label} returned NaN or inf at shaking step {ctx.step}")
        return value

    def act(self, ctx):
        last = self.writer.last_user_observable_step(self.name)
        if last is not None and last >= ctx.step:
            return
        value, shape = self.evaluate(ctx), self.writer.user_observable_shape(self.name)
        if value.shape != shape:
            raise HookError(f"{self.label} returned an array of shape {value.shape} at shaking step {ctx.step}, "
                            f"not the shape {shape} of its first value")
        self.latest = value
        self.writer.write_user_observable(self.name, ctx.step, ctx.time, value)


class RunCallback(Operation):
    """A user callback, ``func(ctx, **params)`` at its trigger's steps (between step calls)."""

    def __init__(self, name, func, params, trigger, label=None):
        self.name = name
        self.label = label or name
        self.func = func
        self.params = dict(params)
        self.trigger = trigger

    def act(self, ctx):
        _call_hook(self.label, self.func, ctx, self.params)


def hook_trigger(every: float, at, dt: float, default_every: float = 0.0, always=()) -> Trigger:
    """The trigger of a hook: every ``every`` s (``default_every`` when 0), at the shaking times
    ``at`` [s], and at the steps ``always``."""
    from .triggers import At, Never, every as every_trigger

    t = every_trigger(every or default_every, dt)
    steps = [int(round(a / dt)) for a in at] + [int(s) for s in always]
    if not steps:
        return t
    return At(steps) if isinstance(t, Never) else t | At(steps)

