"""Frames for rendering, and the thin loader that reads them from a run directory's trajectory.h5
(layout: docs/output-format.md) with the shared H5MD reader."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..model.box import Box


@dataclass(frozen=True)
class Frame:
    """One configuration: position (N,3) [m], radius (N,) [m], box (a
    :class:`~taichigran.model.box.Box`: the container's corners [m] at its shaken position), velocity (N,3) [m/s] and angular_velocity
    (N,3) [1/s] or None, time [s] on the shaking clock (NaN when unknown), step, packing_fraction
    (centres' definition, NaN when unknown), container_velocity w'(t) [m/s]."""

    position: np.ndarray
    radius: np.ndarray
    box: Box
    velocity: np.ndarray | None = None
    angular_velocity: np.ndarray | None = None
    time: float = float("nan")
    step: int = -1
    packing_fraction: float = float("nan")
    container_velocity: float = 0.0


class Trajectory:
    """The frames of a run's trajectory.h5 as :class:`Frame` s, read one at a time through the
    shared :class:`~taichigran.io.h5md.TrajectoryReader`.

    run: a run directory or its trajectory.h5. InputError when missing or not a trajectory.

    >>> with Trajectory("runs/quick") as traj:
    ...     len(traj), traj[-1].time
    """

    def __init__(self, run: str):
        from ..io.h5md import TrajectoryReader

        self._reader = TrajectoryReader(run)
        self.path = self._reader.path
        self._n = len(self._reader)
        if self._n == 0:
            self._reader.close()
            raise InputError(f"{self.path} has no frames yet")
        names = set(self._reader.observable_names)
        self._observables = {
            name: self._reader.observable(name)
            for name in ("packing_fraction_centers", "container_velocity")
            if name in names
        }

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, index: int) -> Frame:
        if not -self._n <= index < self._n:
            raise InputError(f"frame {index} out of range: the trajectory has {self._n} frames (0..{self._n - 1})")
        f = self._reader.frame(index)
        phi = self._observable_at("packing_fraction_centers", f.step)
        if not np.isfinite(phi):
            from ..model.packing import packing_fraction_centers

            phi = packing_fraction_centers(f.position, self._reader.radius)
        cv = self._observable_at("container_velocity", f.step)
        box = f.box
        return Frame(
            position=f.position,
            radius=self._reader.radius,
            box=box,
            velocity=f.velocity,
            angular_velocity=f.angular_velocity,
            time=f.time,
            step=f.step,
            packing_fraction=phi,
            container_velocity=cv if np.isfinite(cv) else 0.0,
        )

    def _observable_at(self, name: str, step: int) -> float:
        """The observable ``name`` at time step ``step`` (every frame step is an observable step), NaN if absent."""
        series = self._observables.get(name)
        if series is None or len(series.step) == 0:
            return float("nan")
        k = int(np.searchsorted(series.step, step))
        return float(series.value[k]) if k < len(series.step) and series.step[k] == step else float("nan")

    def close(self):
        self._reader.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
