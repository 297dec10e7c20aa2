"""The state reached by densification (``initial.at_packing_fraction``): the packing fractions of
stored frames in every definition (:mod:`taichigran.model.packing`), and the first frame after
shaking started at which the chosen one crosses a threshold from below. Shared by the starts
from a taichigran trajectory (:mod:`taichigran.run.initial`) and from a LAMMPS dump
(:mod:`taichigran.run.initial_lammps`)."""

from __future__ import annotations

import numpy as np

from ..config import PACKING_DEFINITIONS
from ..errors import InputError
from ..model.box import Box
from ..model.packing import packing_fractions


#: the widest spread of spheres, in diameters, whose packing fraction is computed without a box
MAX_SPREAD = 1e5


def frame_packing_fractions(position, radius, box=None) -> dict:
    """definition -> (T,) packing fractions of frames: position (T,N,3) [m], radius (N,) [m],
    box the containers (a :class:`~taichigran.model.box.Box` of (T,3) corners, or None). NaN for
    a frame of a damaged source, which the packing fractions do not take: a position, radius or
    corner that is not finite, a radius <= 0, a centre beyond its box by more than the box's size
    (or, without a box, spheres spread over more than MAX_SPREAD diameters)."""
    position, radius = np.asarray(position, dtype=np.float64), np.asarray(radius, dtype=np.float64)
    out = {d: np.full(len(position), np.nan) for d in PACKING_DEFINITIONS}
    if position.ndim != 3 or position.shape[2] != 3 or radius.shape != position.shape[1:2]:
        return out
    good = np.isfinite(position).all(axis=(1, 2)) & bool(np.all(np.isfinite(radius)) and np.all(radius > 0))
    x = np.where(good[:, None, None], position, 0.0)
    if box is not None:
        lower, upper = np.atleast_2d(box.lower), np.atleast_2d(box.upper)
        good &= np.isfinite(lower).all(axis=1) & np.isfinite(upper).all(axis=1)
        lower, upper = np.where(good[:, None], lower, 0.0), np.where(good[:, None], upper, 1.0)
        size = upper - lower
        good &= ((x >= (lower - size)[:, None, :]) & (x <= (upper + size)[:, None, :])).all(axis=(1, 2))
    elif radius.size:
        good &= (x.max(axis=1) - x.min(axis=1)).max(axis=1) <= MAX_SPREAD * 2 * radius.mean()
    if good.any():
        sub = None if box is None else Box(np.atleast_2d(box.lower)[good], np.atleast_2d(box.upper)[good])
        pf = packing_fractions(position[good], radius, sub)
        for d in PACKING_DEFINITIONS:
            out[d][good] = np.atleast_1d(np.asarray(getattr(pf, d), dtype=float))
    return out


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
