"""The state reached by densification (``initial.at_packing_fraction``): the packing fractions of
stored frames in every definition (:mod:`taichigran.model.packing`), and the first frame after
shaking started at which the chosen one crosses a threshold from below. Shared by the starts
from a taichigran trajectory (:mod:`taichigran.run.initial`) and from a LAMMPS dump
(:mod:`taichigran.run.initial_lammps`)."""

from __future__ import annotations

import numpy as np

from ..config import PACKING_DEFINITIONS
from ..errors import InputError
from ..model.packing import packing_fractions


def frame_packing_fractions(position, radius, box=None) -> dict:
    """definition -> (T,) packing fractions of frames: position (T,N,3) [m], radius (N,) [m],
    box the containers (a :class:`~taichigran.model.box.Box` of (T,3) corners, or None)."""
    pf = packing_fractions(position, radius, box)
    return {d: np.atleast_1d(np.asarray(getattr(pf, d), dtype=float)) for d in PACKING_DEFINITIONS}


def first_crossing(times, phis, target: float, definition: str, where: str) -> int:
    """Index of the first frame after shaking started (times >= 0) whose packing fraction
    ``phis`` (T,) reaches ``target`` from below. InputError when the first shaking frame is
    already at or above it (not a state reached by densification), when it is never reached,
    or when no frame is of the shaking."""
    times, phis = np.asarray(times, float), np.asarray(phis, float)
    shaking = np.nonzero(times >= 0)[0]
    if shaking.size == 0:
        raise InputError(f"initial.from = {where} holds no frame of the shaking (t >= 0)")
    s = int(shaking[0])
    if phis[s] >= target:
        raise InputError(
            f"initial.from = {where} starts at packing fraction {phis[s]:.4f} ({definition}) at t = {times[s]:.4g} s, "
            f"at or above initial.at_packing_fraction = {target:g}: that is no state reached by densification "
            f"(choose a higher threshold or another initial.packing_definition)")
    later = shaking[shaking > s]
    hits = later[phis[later] >= target]
    if hits.size == 0:
        best = int(shaking[np.nanargmax(phis[shaking])])
        raise InputError(
            f"initial.from = {where} never reaches packing fraction {target:g} ({definition}) during shaking "
            f"(from {phis[s]:.4f}, highest {phis[best]:.4f} at t = {times[best]:.4g} s)")
    return int(hits[0])
