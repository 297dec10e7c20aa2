"""The freud-style shape every analysis class shares.

Parameters go to ``__init__``, data to ``compute(...)``, which returns ``self``; results are
read-only properties that refuse to be read before ``compute`` has run.
"""

from __future__ import annotations

import functools

import numpy as np

from ..model.arrays import as_array  # noqa: F401 (the analysis classes' input check)


class NotComputedError(AttributeError):
    """A result property was read before ``compute`` was called."""


class Compute:
    """Base of the analysis classes: tracks whether ``compute`` has run."""

    _computed = False

    def _mark_computed(self):
        self._computed = True
        return self

    def __repr__(self):
        params = ", ".join(f"{k}={v!r}" for k, v in self._params().items())
        return f"{type(self).__name__}({params})"

    def _params(self) -> dict:
        return {}


def result(func):
    """A read-only result property that raises :class:`NotComputedError` before ``compute``."""

    @functools.wraps(func)
    def getter(self):
        if not self._computed:
            raise NotComputedError(
                f"{type(self).__name__}.{func.__name__} is not available: call compute() first"
            )
        value = func(self)
        if isinstance(value, np.ndarray) and value.flags.writeable:
            value = value.view()
            value.flags.writeable = False
        return value

    return property(getter, doc=func.__doc__)


def new_axes(ax=None, **subplot_kw):
    """Return ``ax`` or a fresh headless axes (``matplotlib.figure.Figure``, Agg canvas;
    pyplot's global state is never touched)."""
    if ax is not None:
        return ax
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3.4, 2.6), layout="constrained")
    return fig.add_subplot(**subplot_kw)
