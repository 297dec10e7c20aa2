"""The sandbox's hooks window: a slider for every number among the force hooks' params, the
latest value of each recorded observable, the callbacks.

The preset's ``[hooks]`` run in the record (:class:`~taichigran.run.recording.LiveRun`: force
terms compiled into the step, observables and callbacks on the shaking clock, as in a run); this
window only drives and shows them: a slider changes a force parameter live through
:meth:`Lab.set_force_parameter <taichigran.sandbox.lab.Lab.set_force_parameter>` (entered in
the log, kept by "save as run").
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


def force_sliders(hooks) -> list:
    """(force name ``hooks.NAME``, parameter, slider range) of every scalar force parameter of
    the loaded :class:`~taichigran.scripting.hooks.Hooks`."""
    return [(h.label, key, slider_range(v)) for h in hooks.forces for key, v in h.hook.params.items()
            if isinstance(v, float)]


def recorded_values(record) -> dict:
    """name -> the latest value the record wrote of each user observable (those written yet)."""
    from ..run.operations import RecordObservable

    if record is None:
        return {}
    return {op.name: op.latest for op in record.operations if isinstance(op, RecordObservable) and op.latest is not None}


def draw_hooks(gui, lab, y0: float = 0.7, width: float = 0.24) -> None:
    """The hooks window (nothing when the preset has none)."""
    hooks = lab.hooks
    if not hooks.all:
        return
    with gui.sub_window("hooks", 0.0, y0, width, 0.99 - y0) as w:
        for name, key, (lo, hi) in force_sliders(hooks):
            value = float(lab.sim.force_parameters(name)[key])
            shown = float(np.float32(value))  # the slider holds a float32: unmoved, it returns this
            new = w.slider_float(f"{name.split('.', 1)[1]}.{key}", shown, lo, hi)
            if new != shown:
                lab.set_force_parameter(name, key, new)
        for name, value in recorded_values(lab.record).items():
            v = np.asarray(value)
            w.text(f"{name} = {float(v):.5g}" if v.ndim == 0 else f"{name} = {np.array2string(v, precision=4)}")
        for h in hooks.callbacks:
            w.text(f"callback {h.name} (every {h.hook.every:g} s)" if h.hook.every else f"callback {h.name}")
