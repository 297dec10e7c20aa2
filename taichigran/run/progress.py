"""The progress display moved to :mod:`taichigran.ui` (and a run's log to :mod:`.log`): this
name is kept for ``taichigran.app`` until the sandbox imports :mod:`taichigran.ui` itself; delete
it then."""

from ..ui import COMPILING

__all__ = ["COMPILING"]
