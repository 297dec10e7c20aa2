"""Checked numpy inputs: :func:`as_array`, the one check of an array argument's type, number of
dimensions and last axis (for the formulas of :mod:`taichigran.model` and the analysis)."""

from __future__ import annotations

import numpy as np

from ..errors import InputError


def as_array(name: str, value, ndim: int | tuple = None, last: int | None = None, dtype=float) -> np.ndarray:
    """``value`` as a numpy array, checked: ``ndim`` (an int or a tuple of allowed values) and
    the size of the last axis; InputError with a one-line message naming ``name`` otherwise."""
    try:
        arr = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a numeric array") from None
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else tuple(ndim)
        if arr.ndim not in allowed:
            raise InputError(f"{name} must have {' or '.join(map(str, allowed))} dimensions, got shape {arr.shape}")
    if last is not None and (arr.ndim == 0 or arr.shape[-1] != last):
        raise InputError(f"{name} must have {last} components on its last axis, got shape {arr.shape}")
    return arr
