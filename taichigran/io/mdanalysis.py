"""A taichigran trajectory as an MDAnalysis Universe.

MDAnalysis' own H5MD reader refuses ``trajectory.h5``: it knows no SI units ("length unit 'm' is
not recognized by H5MDReader"; its lengths are Angstrom, its times ps). :func:`universe` hands
MDAnalysis the trajectory through a reader of its own (:class:`TrajectoryReader
<taichigran.io.h5md.TrajectoryReader>` underneath, frames read one at a time) that converts to
MDAnalysis' units::

    from taichigran.io.mdanalysis import universe
    u = universe("runs/quick")          # a run directory or its trajectory.h5
    u.atoms.radii, u.atoms.ids          # (N,) Angstrom; taichigran id + 1, as in the exports
    for ts in u.trajectory:
        ts.time, ts.positions, ts.velocities, ts.dimensions   # ps, Angstrom, Angstrom/ps, Angstrom
        ts.data["step"], ts.data["box_offset"]                # shaking-clock step, container corner [Angstrom]
        ts.data["orientation"], ts.data["angular_velocity"]   # (N,4) (w, x, y, z), (N,3) [1/ps]

Positions are the lab frame of ``trajectory.h5`` (the container spans box_offset ..
box_offset + dimensions[:3]); masses are in atomic mass units as MDAnalysis expects. Needs the
``MDAnalysis`` package (PyPI).

Without taichigran at hand, :func:`write_dump_for_mdanalysis` (``taichigran export RUN --format
lammps-dump-mdanalysis``) writes a LAMMPS dump that MDAnalysis' own ``LAMMPSDUMP`` reader opens
(``MDAnalysis.Universe("trajectory.lammpsdump", dt=DT_PS)``): that reader takes the time of a
frame as step * dt and cannot parse ``ITEM: TIME``, so the dump has none, and it takes the
numbers as they stand, so they are in MDAnalysis' units. This module needs no MDAnalysis for it.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

INSTALL_HINT = "opening a trajectory in MDAnalysis needs it: pip install MDAnalysis"

ANGSTROM_PER_M = 1e10
PS_PER_S = 1e12
#: (Angstrom/ps) per (m/s)
VELOCITY_FACTOR = ANGSTROM_PER_M / PS_PER_S
#: atomic mass units per kg (CODATA 2018)
AMU_PER_KG = 1.0 / 1.66053906660e-27
TYPE_NAME = "sphere"

_reader_class = None


def _mda():
    try:
        import MDAnalysis
    except ImportError:
        raise InputError(INSTALL_HINT) from None
    return MDAnalysis


def reader_class():
    """The MDAnalysis reader class for taichigran trajectories (defined on first use, so that
    this module imports without MDAnalysis)."""
    global _reader_class
    if _reader_class is not None:
        return _reader_class
    _mda()
    from MDAnalysis.coordinates.base import ReaderBase

    from .h5md import TrajectoryReader

    class TaichigranReader(ReaderBase):
        """MDAnalysis reader of a taichigran H5MD trajectory, in MDAnalysis units (see
        :mod:`taichigran.io.mdanalysis`; ``convert_units`` changes nothing: the values are
        converted from SI already)."""

        units = {"time": "ps", "length": "Angstrom", "velocity": "Angstrom/ps"}

        def __init__(self, filename, convert_units=True, n_atoms=None, **kwargs):
            super().__init__(filename, convert_units=convert_units, **kwargs)
            self._tr = TrajectoryReader(self.filename)
            self.n_atoms = self._tr.n_particles
            if n_atoms is not None and n_atoms != self.n_atoms:
                raise ValueError(f"{self.filename} has {self.n_atoms} particles, the topology {n_atoms} atoms")
            times = self._tr.frame_times[: self._tr.n_frames]
            if len(times) > 1:
                self._ts_kwargs.setdefault("dt", float(times[1] - times[0]) * PS_PER_S)
            self.ts = self._Timestep(self.n_atoms, positions=True, velocities=True, **self._ts_kwargs)
            self._frame = -1
            self._read_next_timestep()

        @property
        def n_frames(self):
            return self._tr.n_frames

        def _read_frame(self, frame):
            if not 0 <= frame < self._tr.n_frames:
                raise IOError(f"frame {frame} out of range ({self._tr.n_frames} frames)")
            f = self._tr.frame(frame)
            self._frame = frame
            ts = self.ts
            ts.frame = frame
            ts.time = f.time * PS_PER_S
            ts.positions = f.position * ANGSTROM_PER_M
            ts.velocities = f.velocity * VELOCITY_FACTOR
            ts.dimensions = [*(f.box_edges * ANGSTROM_PER_M), 90.0, 90.0, 90.0]
            ts.data["step"] = f.step
            ts.data["box_offset"] = f.box_offset * ANGSTROM_PER_M
            ts.data["orientation"] = f.orientation
            ts.data["angular_velocity"] = f.angular_velocity / PS_PER_S
            return ts

        def _read_next_timestep(self, ts=None):
            return self._read_frame(self._frame + 1)

        def _reopen(self):
            self._frame = -1

        def close(self):
            if getattr(self, "_tr", None) is not None:
                self._tr.close()

    _reader_class = TaichigranReader
    return TaichigranReader


def universe(source):
    """An MDAnalysis Universe of a taichigran run directory or ``trajectory.h5``: one atom per
    sphere (type "sphere", ids = taichigran id + 1, radii [Angstrom], masses [u]) and one timestep
    per stored frame (see the module docstring for the units). InputError when MDAnalysis is
    missing or the trajectory cannot be read."""
    mda = _mda()
    from .h5md import TrajectoryReader

    with TrajectoryReader(source) as tr:
        path, n = tr.path, tr.n_particles
        radius, mass, ids = tr.radius, tr.mass, tr.ids
    u = mda.Universe.empty(n, n_residues=1, atom_resindex=np.zeros(n, dtype=np.int64), trajectory=False)
    u.add_TopologyAttr("ids", ids + 1)
    u.add_TopologyAttr("types", [TYPE_NAME] * n)
    u.add_TopologyAttr("radii", radius * ANGSTROM_PER_M)
    u.add_TopologyAttr("masses", mass * AMU_PER_KG)
    u.load_new(path, format=reader_class())
    return u


def dump_frame_for_mdanalysis(frame: dict) -> dict:
    """A frame dict of :func:`taichigran.io.dump.write_dump` (SI units) in MDAnalysis' units and
    without its time: position, box, radius [Angstrom], velocity [Angstrom/ps], angular_velocity
    [1/ps]; step, id, type and orientation as they are (MDAnalysis' time is step * dt)."""
    out = {key: value for key, value in frame.items() if key not in ("time", "mass")}
    for key in ("position", "box", "radius"):
        if out.get(key) is not None:
            out[key] = np.asarray(out[key], dtype=float) * ANGSTROM_PER_M
    if out.get("velocity") is not None:
        out["velocity"] = np.asarray(out["velocity"], dtype=float) * VELOCITY_FACTOR
    if out.get("angular_velocity") is not None:
        out["angular_velocity"] = np.asarray(out["angular_velocity"], dtype=float) / PS_PER_S
    return out


def write_dump_for_mdanalysis(path, frames) -> None:
    """Write frames (the dicts of :func:`taichigran.io.dump.write_dump`, SI units) as a LAMMPS
    dump that MDAnalysis' ``LAMMPSDUMP`` reader opens: no ``ITEM: TIME``, lengths [Angstrom],
    velocities [Angstrom/ps], angular velocities [1/ps] (:func:`dump_frame_for_mdanalysis`).
    MDAnalysis then gives the time step * dt with the ``dt`` [ps] it is opened with, and
    positions relative to the box's lower corner: the container frame, since the box is the
    container at its offset."""
    from .dump import write_dump

    write_dump(path, (dump_frame_for_mdanalysis(f) for f in frames))
