"""The sandbox's hooks: the preset's ``[hooks]`` run live, with a slider per force parameter.

:class:`HookPanel` gives the sandbox's Simulation the force hooks (compiled into the step), draws
a window with a slider for every number among their params (applied with
``Simulation.set_force_parameters`` while the simulation runs), shows the latest value of each
scalar observable and calls the callbacks when their time comes (checked after each redraw's
steps, on the shaking clock; ``ctx.stop()`` pauses the sandbox).
"""

from __future__ import annotations

import numpy as np

#: a slider spans [0, SLIDER_SPAN x the preset's value] (mirrored for a negative value; [-1, 1] for 0)
SLIDER_SPAN = 4.0


def slider_range(value: float) -> tuple[float, float]:
    """The range of a parameter's slider, from the preset's value."""
    if value > 0:
        return 0.0, SLIDER_SPAN * value
    if value < 0:
        return SLIDER_SPAN * value, 0.0
    return -1.0, 1.0


class HookPanel:
    """The loaded :class:`~taichigran.scripting.hooks.Hooks` of the sandbox's preset; ``log``:
    where messages go (one line each)."""

    def __init__(self, hooks, log=print):
        self.hooks = hooks
        self.log = log
        #: (force name, parameter, slider range) of every scalar force parameter
        self.sliders = [(h.label, key, slider_range(v)) for h in hooks.forces for key, v in h.hook.params.items()
                        if isinstance(v, float)]
        self.values: dict = {}
        self.stop_reason = None
        self.reset()

    def extra_forces(self) -> list:
        return self.hooks.extra_forces()

    def reset(self) -> None:
        """A new simulation: the preset's parameter values, no observable values, callbacks from t = 0."""
        self.values = {(name, key): float(h.hook.params[key]) for h in self.hooks.forces
                       for name, key, _ in self.sliders if name == h.label}
        self.latest = {}
        self.next_every = {}  # name -> the next time [s] of its `every` cadence
        self.checked_until = -1.0  # the shaking time [s] of the last after_steps
        self.stop_reason = None

    def set(self, sim, name: str, key: str, value: float) -> None:
        """Drive the parameter ``key`` of the force hook ``name`` (``hooks.NAME``) live."""
        sim.set_force_parameters(name, **{key: float(value)})
        self.values[(name, key)] = float(value)

    def after_steps(self, sim) -> None:
        """Run the observables and callbacks whose time has come (shaking clock)."""
        if not sim.shaking:
            return
        from ..run.operations import EventContext, HookError, RecordObservable, RunCallback

        ctx = EventContext(sim, sim.shaking_steps, sim.shaking_time, observables=self.latest, log=self.log)
        for h in self.hooks.observables + self.hooks.callbacks:
            if not self._due(h, ctx.time, sim.cfg.output.observable_interval):
                continue
            try:
                if h.kind == "observable":
                    op = RecordObservable(h.name, h.obj, h.hook.params, h.hook.unit, None, label=h.label)
                    self.latest[h.name] = op.evaluate(ctx)
                else:
                    RunCallback(h.name, h.obj, h.hook.params, None, label=h.label).act(ctx)
            except HookError as exc:
                self.stop_reason = str(exc)
        self.checked_until = ctx.time
        if ctx.stop_reason is not None:
            self.stop_reason = ctx.stop_reason

    def _due(self, h, t: float, observable_every: float) -> bool:
        """Whether hook h runs at shaking time t: its `every` cadence (an observable's default:
        output.observable_interval) has come round, or one of its `at` times has passed."""
        due = any(self.checked_until < a <= t for a in h.hook.at)
        every = h.hook.every or (observable_every if h.kind == "observable" else 0.0)
        if every > 0 and t >= self.next_every.get(h.name, 0.0):
            self.next_every[h.name] = t + every
            due = True
        return due

    def draw(self, gui, sim, y0: float = 0.63, width: float = 0.27) -> None:
        """The hooks window (nothing when the preset has no hooks)."""
        if not self.hooks.all:
            return
        with gui.sub_window("hooks", 0.0, y0, width, 0.99 - y0) as w:
            for name, key, (lo, hi) in self.sliders:
                value = w.slider_float(f"{name.split('.', 1)[1]}.{key}", self.values[(name, key)], lo, hi)
                if value != self.values[(name, key)]:
                    self.set(sim, name, key, value)
            for name, value in self.latest.items():
                v = np.asarray(value)
                w.text(f"{name} = {float(v):.5g}" if v.ndim == 0 else f"{name} = {np.array2string(v, precision=4)}")
            for h in self.hooks.callbacks:
                w.text(f"callback {h.name} (every {h.hook.every:g} s)" if h.hook.every else f"callback {h.name}")
