"""Operations of a run: what acts on the simulation at its trigger's steps (HOOMD's writers/computes).

An operation has a :class:`~taichigran.run.triggers.Trigger` and one method, ``act(ctx)``, called
by the run loop at every step where the trigger fires. ``ctx`` is an :class:`EventContext`: the
shaking step and time, the simulation, and ``ctx.state`` (``sim.get_state()``, fetched at most
once per event step and shared by every operation acting there).

User code can add its own: any object with ``trigger`` and ``act(ctx)`` appended to
``Run.operations`` runs in the same loop (in list order, after the built-in ones).
"""

from __future__ import annotations

from .observables import box_of, measure
from .triggers import Trigger


class EventContext:
    """What an operation sees at an event: ``step`` (shaking clock), ``time`` [s], ``sim``, and
    the lazily fetched ``state`` dict of ``sim.get_state()``."""

    def __init__(self, sim, step: int, time: float):
        self.sim = sim
        self.step = int(step)
        self.time = float(time)
        self._state = None

    @property
    def state(self) -> dict:
        if self._state is None:
            self._state = self.sim.get_state()
        return self._state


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
