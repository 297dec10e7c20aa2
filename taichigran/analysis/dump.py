"""A LAMMPS dump file as a run of the report: :class:`DumpRun`, the frames of
:func:`~taichigran.analysis.data.frames_from_lammps_dump` with the container motion added, read
by :func:`taichigran.analysis.grouping.load_run` like a run directory (``taichigran analyze
DUMP``).

The times [s] of the frames are the dump's own ``ITEM: TIME`` where every snapshot has one (a
taichigran export: the shaking clock), else (step - first step) dt with the LAMMPS time step dt
[s] given (``--dt``, which also overrides the dump's times). A dump holds neither the container
motion nor the recorded observables, so:

- the container offset w(t) [m] and velocity w'(t) [m/s] come from a given sinusoid
  (:class:`SinusoidalMotion`, w = A sin(2 pi f t + phase), docs/model.md section 3: container
  motion), else the offset from the dump's box, w = zlo(t) - zlo at rest (a taichigran export
  moves its box with the container; a box that does not move gives the lab frame), and the
  velocity is unknown;
- the container of each frame is the rest box (``box``, bounds (3, 2) [m]) lifted by w(t) when
  given, else the dump's box;
- the packing fractions and the (r)MSD are computed from the frames (at ``waiting_times`` [s],
  default four spread over the first half of the dump).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from ..config import Gravity
from ..errors import InputError
from ..model import shaking
from ..model.box import Box
from .data import Frames, frames_from_lammps_dump

__all__ = ["DumpRun", "SinusoidalMotion"]


@dataclass(frozen=True)
class SinusoidalMotion:
    """w(t) = A sin(2 pi f t + phase): amplitude A [m], frequency f [Hz], phase [rad] (the law of
    :mod:`taichigran.model.shaking`, at an array of times); g [m/s^2]: |g| of the run that wrote
    the dump, for Gamma (default the paper's, :class:`taichigran.config.Gravity`'s)."""

    amplitude: float
    frequency: float
    phase: float = 0.0
    g: float = Gravity.g

    def __post_init__(self):
        if not (self.amplitude >= 0 and self.frequency >= 0 and math.isfinite(self.phase)):
            raise InputError(f"the container motion needs amplitude >= 0, frequency >= 0 and a finite phase, got "
                             f"{self.amplitude!r}, {self.frequency!r}, {self.phase!r}")

    def _at(self, law, t) -> np.ndarray:
        t = np.asarray(t, float)
        return np.array([law(self.amplitude, self.frequency, self.phase, s) for s in t.ravel()]).reshape(t.shape)

    def offset(self, t) -> np.ndarray:
        """w(t) [m] at times t [s]."""
        return self._at(shaking.offset, t)

    def velocity(self, t) -> np.ndarray:
        """w'(t) [m/s] at times t [s]."""
        return self._at(shaking.velocity, t)

    @property
    def gamma(self) -> float:
        """Peak acceleration over g, A (2 pi f)^2 / g."""
        return shaking.gamma(self.amplitude, self.frequency, self.g)


class DumpRun:
    """A LAMMPS dump read as a run (the reading side of :class:`~taichigran.analysis.data.RunData`
    that the report uses: frames, no observables, no config).

    path: the dump file; dt [s]: the LAMMPS time step (times = (step - first step) dt), or
    None: the times of the dump's ``ITEM: TIME`` (InputError naming ``--dt`` without them);
    motion: a :class:`SinusoidalMotion` or None (read the offset from the box); box: the
    container at rest, bounds (3, 2) [m], or None (the dump's box); waiting_times [s] of the
    MSD computed from the frames, or None."""

    def __init__(self, path, dt: float | None = None, motion: SinusoidalMotion | None = None, box=None,
                 waiting_times=None):
        self.path = os.fspath(path)
        if not os.path.isfile(self.path):
            raise InputError(f"LAMMPS dump not found: {self.path}")
        fr = frames_from_lammps_dump(self.path, dt=dt)
        self.directory = os.path.dirname(os.path.abspath(self.path))
        self.motion = motion
        self.waiting_times = None if waiting_times is None else [float(t) for t in waiting_times]
        self.notes = []
        rest = None if box is None else np.asarray(box, float).reshape(3, 2)
        if rest is not None and not np.all(rest[:, 1] > rest[:, 0]):
            raise InputError(f"--box needs xlo < xhi, ylo < yhi, zlo < zhi, got {rest.reshape(-1).tolist()}")
        if motion is not None:
            offset, velocity = motion.offset(fr.time), motion.velocity(fr.time)
        else:
            zlo_rest = 0.0 if rest is None else rest[2, 0]
            offset, velocity = fr.box.lower[:, 2] - zlo_rest, None
            self.notes.append("container offset from the dump's box (no --amplitude/--frequency); "
                              "container velocity unknown")
        container = fr.box
        if rest is not None:
            lift = np.column_stack([np.zeros_like(offset), np.zeros_like(offset), offset])
            container = Box(rest[:, 0][None] + lift, rest[:, 1][None] + lift)
        self._frames = Frames(time=fr.time, step=fr.step, position=fr.position, radius=fr.radius, velocity=fr.velocity,
                              angular_velocity=fr.angular_velocity, orientation=fr.orientation, mass=fr.mass,
                              container_offset=offset, container_velocity=velocity, box=container)
        self.radius = fr.radius
        self.mass = fr.mass

    @property
    def label(self) -> str:
        return os.path.splitext(os.path.basename(self.path))[0]

    config = None
    observable_names = ()
    msd = None
    has_frames = True

    def observable(self, name):
        return None

    def n_frames(self) -> int:
        return self._frames.n_frames

    def frame_times(self) -> np.ndarray:
        return self._frames.time.copy()

    def frames(self, select=slice(None), fields=None) -> Frames:
        """The frames ``select`` (a slice or an index array); ``fields`` is accepted for the
        interface of :meth:`RunData.frames` (a dump is read whole)."""
        index = np.atleast_1d(np.arange(self.n_frames())[select])
        f = self._frames

        def pick(a):
            return None if a is None else a[index]

        return Frames(time=f.time[index], step=f.step[index], position=f.position[index], radius=f.radius,
                      velocity=pick(f.velocity), angular_velocity=pick(f.angular_velocity),
                      orientation=pick(f.orientation), mass=f.mass, container_offset=f.container_offset[index],
                      container_velocity=pick(f.container_velocity), box=f.box[index],
                      container_offset_vector=pick(f.container_offset_vector))

    def __repr__(self):
        return f"DumpRun({self.path!r})"
