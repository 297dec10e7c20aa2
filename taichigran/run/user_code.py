"""The user code of a run: the preset's ``[hooks]`` observables and callbacks, and those added
from Python (:meth:`Run.add_observable <taichigran.run.runner.Run.add_observable>`,
:meth:`~taichigran.run.runner.Run.add_callback`), as operations of the run loop; and the check
that a resumed run's code files are those it started with.

The force hooks are not here: they are compiled into the engine
(``Simulation(cfg, extra_forces=hooks.extra_forces())``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import InputError
from .operations import RecordObservable, RunCallback, hook_trigger


@dataclass
class _Entry:
    name: str
    label: str  # how messages name it: hooks.NAME for a preset's
    func: object
    params: dict
    every: float
    at: list
    unit: str = ""
    kind: str = "observable"


@dataclass
class UserCode:
    """The observables and callbacks of a run; ``hooks``: the loaded
    :class:`~taichigran.scripting.hooks.Hooks` of its config (None: none loaded)."""

    hooks: object = None
    entries: list = field(default_factory=list)

    @classmethod
    def from_hooks(cls, hooks) -> "UserCode":
        code = cls(hooks=hooks)
        for h in hooks.observables + hooks.callbacks:
            code.entries.append(_Entry(h.name, h.label, h.obj, dict(h.hook.params), h.hook.every, list(h.hook.at),
                                       h.hook.unit, h.kind))
        return code

    @property
    def records(self) -> list:
        """The :class:`~taichigran.scripting.hooks.CodeRecord` of the config's code."""
        return list(self.hooks.records) if self.hooks is not None else []

    @property
    def sha256(self) -> dict:
        return dict(self.hooks.sha256) if self.hooks is not None else {}

    @property
    def has_observables(self) -> bool:
        return any(e.kind == "observable" for e in self.entries)

    def add(self, kind: str, name: str, func, *, every=0.0, at=(), params=None, unit="") -> None:
        """Add an observable or a callback (``kind``) from Python; InputError for a taken name."""
        from ..io.h5md.layout import OBSERVABLE_UNITS

        taken = {e.name for e in self.entries}
        if not str(name).isidentifier() or name in taken or name in OBSERVABLE_UNITS or name == "msd":
            raise InputError(f"{name!r}: a hook name must be a new identifier (not a built-in observable)")
        if not callable(func):
            raise InputError(f"{name}: must be a function f(ctx, **params), got {type(func).__name__}")
        if kind == "callback" and not every and not at:
            raise InputError(f"{name}: a callback needs every (s) or at (s)")
        self.entries.append(_Entry(name, name, func, dict(params or {}), float(every), list(at), unit, kind))

    def operations(self, plan, cfg, writer) -> list:
        """The observables (every ``every`` s, default output.observable_interval, at ``at``, at
        the start and the end), then the callbacks, as operations of the run loop."""
        dt, end = plan.dt, plan.shake_steps
        ops = []
        for e in self.entries:
            if e.kind == "observable":
                trigger = hook_trigger(e.every, e.at, dt, cfg.output.observable_interval, always=(0, end))
                ops.append(RecordObservable(e.name, e.func, e.params, e.unit, trigger, writer, e.label))
        for e in self.entries:
            if e.kind == "callback":
                ops.append(RunCallback(e.name, e.func, e.params, hook_trigger(e.every, e.at, dt), e.label))
        return ops

    def observable_shapes(self, ctx, plan, cfg) -> dict:
        """{name: (shape, unit)} of the observables, from their values at ``ctx`` (the start)."""
        return {op.name: (op.evaluate(ctx).shape, op.unit)
                for op in self.operations(plan, cfg, None) if isinstance(op, RecordObservable)}

    def check_unchanged(self, recorded: dict, directory: str, allow: bool) -> None:
        """InputError naming the first code file whose sha256 differs from ``recorded`` (unless ``allow``)."""
        if allow or self.hooks is None:
            return
        for r in self.hooks.records:
            if r.sha256 and r.name in recorded and recorded[r.name] != r.sha256:
                raise InputError(f"{r.name}: {r.file} changed since the run started (sha256 {r.sha256[:12]}..., "
                                 f"recorded {recorded[r.name][:12]}...; the original is in {directory}/hooks/); "
                                 "resume with --allow-changed-hooks to use it anyway")
