"""``taichigran export``: a trajectory's frames in the formats other tools open.

- ``lammps-dump``: LAMMPS ``dump custom`` text (:func:`taichigran.io.dump.write_dump`); OVITO
  maps id, x y z, radius, vx vy vz, omegax omegay omegaz and quatw quati quatj quatk to Particle
  Identifier, Position, Radius, Velocity, Angular Velocity and Orientation, the box to the cell.
- ``lammps-dump-mdanalysis``: the same dump for MDAnalysis' own ``LAMMPSDUMP`` reader
  (:func:`taichigran.io.mdanalysis.write_dump_for_mdanalysis`): no ``ITEM: TIME`` (which that
  reader cannot parse), MDAnalysis' units (Angstrom, ps); MDAnalysis opens ``.lammpsdump`` by
  its extension.
- ``xyz``: extended XYZ (:func:`taichigran.io.xyz.write_xyz`), the same properties for OVITO
  and ASE.
- ``gsd``: HOOMD-blue's GSD (:func:`taichigran.io.gsd.write_gsd`), for OVITO, freud, MDAnalysis
  and HOOMD; needs the ``gsd`` package.

Every format gets, per frame, the step and shaking time (the MDAnalysis dump: the step only), the
container at its offset (its motion makes the cell move), and per particle the LAMMPS-style id
(taichigran id + 1), position, radius, velocity, angular velocity and orientation (and for GSD
the mass); SI units except in the MDAnalysis dump.
"""

from __future__ import annotations

import os

from ..errors import InputError

#: format name -> default file extension
FORMATS = {"lammps-dump": ".dump", "lammps-dump-mdanalysis": ".lammpsdump", "xyz": ".xyz", "gsd": ".gsd"}


def trajectory_frames(tr, indices):
    """The frames ``indices`` of an open :class:`~taichigran.io.h5md.TrajectoryReader` as the
    frame dicts of :func:`taichigran.io.dump.write_dump` (SI units; ids 1..N)."""
    ids = tr.ids + 1  # LAMMPS ids start at 1
    for i in indices:
        f = tr.frame(i)
        yield {"step": f.step, "time": f.time, "box": f.box.bounds(),
               "position": f.position, "radius": tr.radius, "mass": tr.mass, "velocity": f.velocity,
               "angular_velocity": f.angular_velocity, "orientation": f.orientation, "id": ids}


def writer(fmt: str):
    """The writer function ``(path, frames)`` of an export format."""
    if fmt == "lammps-dump":
        from .dump import write_dump

        return write_dump
    if fmt == "lammps-dump-mdanalysis":
        from .mdanalysis import write_dump_for_mdanalysis

        return write_dump_for_mdanalysis
    if fmt == "xyz":
        from .xyz import write_xyz

        return write_xyz
    if fmt == "gsd":
        from .gsd import write_gsd

        return write_gsd
    raise InputError(f"unknown export format {fmt!r} (one of {', '.join(FORMATS)})")


def export_trajectory(tr, indices, out: str, fmt: str, track=None) -> int:
    """Write the frames ``indices`` of the open trajectory ``tr`` to ``out`` in format ``fmt``
    (one of :data:`FORMATS`), atomically (a temporary file renamed into place). Returns the
    number of frames written; InputError for an unknown format or an unwritable file.
    track: ``track(items, description)`` iterates over the frame indices as they are written
    (such as :func:`taichigran.ui.track`; default plain iteration)."""
    write = writer(fmt)
    frames = list(indices)
    folder = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(folder) or not os.access(folder, os.W_OK):
        raise InputError(f"cannot write {out}: {folder} is not a writable directory")
    tmp = out + ".tmp"
    try:
        write(tmp, trajectory_frames(tr, frames if track is None else track(frames, f"exporting ({fmt})")))
        os.replace(tmp, out)
    except OSError as exc:
        raise InputError(f"cannot write {out}: {exc.strerror or exc}") from None
    finally:  # a failure (a damaged frame, a full disk) leaves no partial output
        if os.path.exists(tmp):
            os.remove(tmp)
    return len(frames)
