"""User code in a run: a preset's ``[hooks.NAME]`` tables loaded, checked and bound to the
engine and the outputs (:mod:`.hooks`).

A preset names every piece of user code it runs (container motions, gravity schedules, extra
forces, observables, callbacks); only the modules named there are imported, never a string
evaluated. The module may be an importable module or a ``.py`` file next to the preset; the
lookup and the import are :func:`taichigran.config.code.load` (re-exported here), which sits
below the engine (its motions and gravity load user classes by name) while the hooks sit above
it (a force hook becomes an engine ``ExtraForce``).
"""

from ..config.code import HookSource, load

__all__ = ["HookSource", "load"]
