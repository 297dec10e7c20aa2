"""User code in a run: named explicitly as ``"module:name"`` and loaded by :mod:`.loader`.

A preset names every piece of user code it runs (container motions, gravity schedules, extra
forces, observables, callbacks); only the modules named there are imported, never a string
evaluated. The module may be an importable module or a ``.py`` file next to the preset.
"""

from .loader import HookSource, load

__all__ = ["HookSource", "load"]
