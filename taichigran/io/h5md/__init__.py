"""H5MD 1.1 trajectories: :class:`TrajectoryWriter` writes ``trajectory.h5``, :class:`TrajectoryReader`
reads it back (numpy only; no Taichi).

The format (``docs/output-format.md``) and its names: :mod:`.layout`; writing: :mod:`.writer`;
reading: :mod:`.reader`; a file a killed writer left open: :mod:`.repair`.

Reading, for the analysis and render code::

    with TrajectoryReader("runs/quick/trajectory.h5") as tr:
        tr.n_particles, tr.n_frames                 # N, T
        tr.frame_steps, tr.frame_times              # (T,) int64 steps, (T,) float64 times [s]
        tr.radius, tr.mass, tr.ids                  # (N,) [m], (N,) [kg], (N,) int
        f = tr.frame(-1)                            # a Frame: .position (N,3) [m], .velocity, ...
        pos = tr.read("position", slice(0, 10))     # (10, N, 3) [m]
        obs = tr.observables()                      # dict name -> (T_obs,) arrays, plus "step", "time"
        series = tr.observable("packing_fraction_centers")   # a Series: .step, .time, .value, .unit
        msd = tr.msd()                              # MSDResults or None
        cfg = tr.config()                           # the run's taichigran.config.Config

A missing, truncated or corrupt file, or an HDF5 file that is not a taichigran H5MD trajectory,
raises :class:`~taichigran.errors.InputError` with a one-line message naming the file
(:class:`~taichigran.errors.DamagedFileError` when the file is damaged); :meth:`TrajectoryReader.verify`
reads every value once to find damage anywhere.
"""

from __future__ import annotations

from ...model.msd import MSDResults
from .layout import FRAME_UNITS, MSD_QUANTITIES, OBSERVABLE_UNITS
from .reader import Frame, Series, TrajectoryReader, file_is_readable
from .repair import open_readonly, rebuild
from .writer import TrajectoryWriter

__all__ = [
    "TrajectoryWriter", "TrajectoryReader", "Frame", "Series", "MSDResults",
    "FRAME_UNITS", "OBSERVABLE_UNITS", "MSD_QUANTITIES", "file_is_readable",
    "open_readonly", "rebuild",
]
