"""The user code a config names, loaded and checked before anything runs.

A preset's ``[hooks.NAME]`` tables (:class:`taichigran.config.Hook`) name three kinds of code::

    [hooks.drag]                       # a @ti.func compiled into the step
    force = "drag.py:air_drag"         # f(i, x, v, omega, radius, mass, t, p) -> (force, torque)
    params = {gamma = 50.0}            # p.gamma (see taichigran.engine.extra_forces)

    [hooks.top]                        # f(ctx, **params) -> number or array, stored in /observables/top
    observable = "obs.py:bed_top"
    every = 1e-3                       # s of shaking (default output.observable_interval)
    unit = "m"

    [hooks.stop]                       # f(ctx, **params), between steps
    callback = "steer.py:stop_at_phi"
    every = 1e-3                       # and/or at = [t1, t2] (s of shaking)
    params = {phi = 0.6}

``ctx`` is the run's :class:`~taichigran.run.operations.EventContext`: ``step``, ``time`` [s],
``sim`` (the Simulation: ``set_shaking``, ``set_friction``, ``set_force_parameters``, ...),
``state`` (``sim.get_state()``), ``observables`` (the latest built-in ones, e.g.
``packing_fraction_centers``), ``log(text)`` and ``stop(reason)`` (end the run cleanly at this
step: data and checkpoint written).

Only the modules named there are imported (:func:`taichigran.config.code.load`). Every
problem found here (a missing module or name, a force that is not an 8-argument ``@ti.func``, a
callable that cannot take ``(ctx, **params)``, a parameter of the wrong type) is an InputError
whose one line names the hook.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass

from ..config import Config, Hook
from ..errors import InputError
from ..config.code import HookSource, load

#: the config fields (besides ``[hooks]``) that may name user code as "module:name"
CODE_FIELDS = ("shaking.kind", "gravity.function")


@dataclass(frozen=True)
class LoadedHook:
    """One hook: its ``name`` (the table's), the config :class:`~taichigran.config.Hook`, the
    loaded object and where it came from."""

    name: str
    hook: Hook
    obj: object
    source: HookSource

    @property
    def kind(self) -> str:
        return self.hook.kind

    @property
    def label(self) -> str:
        """How messages name it: ``hooks.NAME``."""
        return f"hooks.{self.name}"


@dataclass(frozen=True)
class CodeRecord:
    """What a run records of one piece of user code: the config ``name`` (``hooks.drag``,
    ``shaking.kind``), its ``kind``, the ``spec`` as stored, the module ``file`` ("" for an
    installed module without one) and its ``sha256``."""

    name: str
    kind: str
    spec: str
    file: str
    sha256: str

    def as_dict(self) -> dict:
        return {"name": self.name, "kind": self.kind, "spec": self.spec, "file": self.file, "sha256": self.sha256}


class Hooks:
    """The loaded hooks of a config (:func:`load_hooks`): ``forces``, ``observables`` and
    ``callbacks`` (lists of :class:`LoadedHook`), and ``records`` (:class:`CodeRecord` of every
    piece of user code the config names, hooks and "module:name" fields alike)."""

    def __init__(self, hooks: list, records: list):
        self.all = list(hooks)
        self.records = list(records)

    def of_kind(self, kind: str) -> list:
        return [h for h in self.all if h.kind == kind]

    @property
    def forces(self) -> list:
        return self.of_kind("force")

    @property
    def observables(self) -> list:
        return self.of_kind("observable")

    @property
    def callbacks(self) -> list:
        return self.of_kind("callback")

    def extra_forces(self) -> list:
        """The force hooks as :class:`~taichigran.engine.extra_forces.ExtraForce` terms (named
        ``hooks.NAME``), for ``Simulation(cfg, extra_forces=...)``."""
        from ..engine.extra_forces import ExtraForce

        return [ExtraForce(h.label, h.obj, h.hook.params) for h in self.forces]

    @property
    def sha256(self) -> dict:
        """{record name: sha256} of the code with a file."""
        return {r.name: r.sha256 for r in self.records if r.sha256}


def _check_callable(label: str, spec: str, obj, params: dict) -> None:
    if not callable(obj) or getattr(obj, "_is_taichi_function", False):
        raise InputError(f"{label} {spec!r}: an observable or callback must be a Python function f(ctx, **params), "
                         f"got {type(obj).__name__}")
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return  # a builtin without a signature: called as it is
    try:
        sig.bind(None, **params)
    except TypeError as exc:
        raise InputError(f"{label} {spec!r}: {getattr(obj, '__name__', spec)}{sig} cannot be called as "
                         f"f(ctx{''.join(', ' + k + '=...' for k in params)}): {exc}") from None


def load_hooks(cfg: Config, base_dir=None) -> Hooks:
    """Import and check the code of ``cfg.hooks`` (``base_dir``: where relative module files
    are looked up; :func:`~taichigran.config.load_preset` has already made a preset's absolute),
    and record the "module:name" values of :data:`CODE_FIELDS`. InputError naming the hook."""
    from ..io.h5md.layout import OBSERVABLE_UNITS

    loaded, records = [], []
    for name, hook in cfg.hooks.items():
        label = f"hooks.{name}"
        if hook.kind == "observable" and (name in OBSERVABLE_UNITS or name == "msd"):
            raise InputError(f"{label}: the name is taken by a built-in observable (/observables/{name}); rename the hook")
        obj, source = load(hook.spec, base_dir, what=label)
        if hook.kind == "force":
            from ..engine.extra_forces import ExtraForce

            try:
                ExtraForce(label, obj, hook.params)
            except InputError as exc:
                raise InputError(f"{str(exc).replace(label, f'{label} {hook.spec!r}', 1)}") from None
        else:
            _check_callable(label, hook.spec, obj, hook.params)
        loaded.append(LoadedHook(name, hook, obj, source))
        records.append(CodeRecord(label, hook.kind, hook.spec, source.path, source.sha256))
    for key in CODE_FIELDS:
        section, attr = key.split(".")
        value = getattr(getattr(cfg, section), attr, None)
        if isinstance(value, str) and ":" in value:
            _, source = load(value, base_dir, what=key)
            records.append(CodeRecord(key, attr, value, source.path, source.sha256))
    return Hooks(loaded, records)
