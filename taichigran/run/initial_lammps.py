"""``initial.from`` a LAMMPS file: a ``write_data`` file (``atom_style sphere``) or a frame of a
``dump custom`` text file, for a packing settled in a LAMMPS study.

The LAMMPS simulation box is taken as the container: its edge lengths must equal ``box.size``
(to 1e-9 relative) and positions are shifted so that its lower corner is the container's origin
(the box's zlo plays the source container offset w(t_src); its velocity w'(t_src) is taken as 0).
Rows are sorted by atom id (the new run's particle i is the i-th smallest id, id i + 1 in the
exports; where the file's ids are not 1..N the run's log says they were renumbered). Needed from the
file: positions and diameters (``radius`` or ``diameter`` column of a dump); velocities and
angular velocities are kept where the file has them (else zero), orientations where a dump has
``quatw quati quatj quatk`` (else the identity). A data file's densities must equal
``particles.density``: the run computes the masses from it. A dump frame is chosen as for a
taichigran trajectory (:func:`taichigran.run.densification.first_crossing`, every frame counted as
shaking, the dump's box as the container): the first frame at which the packing fraction in
``initial.packing_definition`` crosses ``initial.at_packing_fraction`` from below, else (0) the
last frame. A data file is a single state: it takes no threshold.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .densification import first_crossing, frame_packing_fractions

#: initial.from kinds handled here (resolve_source's kind -> io.lammps.file_kind)
KINDS = {"lammps-data": "data", "lammps-dump": "dump"}
_BOX_RTOL = 1e-9
_DENSITY_RTOL = 1e-9


def lammps_kind(path) -> str | None:
    """"lammps-data" or "lammps-dump" for a LAMMPS file, else None."""
    from ..io.lammps import file_kind

    kind = file_kind(path)
    return None if kind is None else f"lammps-{kind}"


def _check_box(path, box, cfg, where: str) -> np.ndarray:
    """The box's lower corner (3,) [m]; InputError unless its edges are ``box.size``."""
    box = np.asarray(box, dtype=float)
    edges = box[:, 1] - box[:, 0]
    size = np.asarray(cfg.box.size, dtype=float)
    if not np.allclose(edges, size, rtol=_BOX_RTOL, atol=0):
        raise InputError(
            f"initial.from = {path}: {where}'s box has edges {[float(f'{e:.9g}') for e in edges]} m, "
            f"box.size is {list(cfg.box.size)} m (the LAMMPS box is taken as the container)"
        )
    return box[:, 0]


def _dump_frame(path, cfg):
    from ..io.dump import read_dump
    from ..model.box import Box

    frames = read_dump(path)
    if not frames:
        raise InputError(f"initial.from = {path}: the dump file holds no frames")
    positions = []
    for k, fr in enumerate(frames):
        positions.append(_dump_positions(path, fr, k))
        if "radius" not in fr and "diameter" not in fr:
            raise InputError(f"initial.from = {path}: dump frame {k} has no radius or diameter column "
                             f"(columns {' '.join(fr['columns'])})")
    radius = [fr["radius"] if "radius" in fr else 0.5 * fr["diameter"] for fr in frames]

    def phis_of(k):
        box = np.asarray(frames[k]["box"], dtype=float)
        return frame_packing_fractions(positions[k][None], radius[k], Box(box[None, :, 0], box[None, :, 1]))

    target, definition = cfg.initial.at_packing_fraction, cfg.initial.packing_definition
    if target > 0:
        phis = np.array([phis_of(k)[definition][0] for k in range(len(frames))])
        times = np.array([float(fr.get("time", 0.0)) for fr in frames])
        i = first_crossing(times, phis, target, definition, path)
    else:
        i = len(frames) - 1
    return frames[i], positions[i], radius[i], phis_of(i), i


def _renumbering(ids) -> str:
    """For the run's log: nothing where the file's atom ids (sorted, (N,)) are 1..N, as the run's
    exports number the particles; else the note that they were renumbered."""
    if ids is None:
        return " (no id column: particles in the file's row order)"
    ids = np.asarray(ids, dtype=np.int64)
    if np.array_equal(ids, np.arange(1, len(ids) + 1)):
        return ""
    return (f" (atom ids {int(ids[0])}..{int(ids[-1])} are not 1..{len(ids)}: renumbered 1..{len(ids)} in id "
            f"order, as the run's outputs number them)")


def _dump_positions(path, fr: dict, k: int) -> np.ndarray:
    """Positions (N,3) [m] from x y z, xu yu zu or the scaled xs ys zs."""
    if "position" in fr:
        return fr["position"]
    if "unwrapped_position" in fr:
        return fr["unwrapped_position"]
    if all(c in fr for c in ("xs", "ys", "zs")):
        box = fr["box"]
        return box[:, 0] + np.stack([fr["xs"], fr["ys"], fr["zs"]], axis=1) * (box[:, 1] - box[:, 0])
    raise InputError(f"initial.from = {path}: dump frame {k} has no positions (x y z, xu yu zu or xs ys zs columns)")


def load_lammps_source(path, kind: str, cfg) -> tuple[dict, float, float, float, dict, int | None, str]:
    """(state, w_src, wv_src, t_src, packing fractions {definition: (1,)}, dump frame index (None
    for a data file), description) of a LAMMPS ``initial.from``
    file, as :func:`taichigran.run.initial.load_initial_state` takes them from a trajectory:
    state {position, velocity, angular_velocity (N,3), orientation (N,4), radius (N,)} in the lab
    frame of the file, w_src the box's zlo (x and y are shifted here by xlo, ylo), wv_src = 0,
    t_src the dump's ``ITEM: TIME`` (else 0)."""
    from ..model.box import Box

    if KINDS[kind] == "data":
        from ..io.lammps import read_data

        d = read_data(path)
        lo = _check_box(path, d["box"], cfg, "the data file")
        density = cfg.particles.density
        off = np.nonzero(~np.isclose(d["density"], density, rtol=_DENSITY_RTOL, atol=0))[0]
        if off.size:
            i = int(off[0])
            raise InputError(f"initial.from = {path}: atom {int(d['id'][i])} has density {d['density'][i]:g} "
                             f"kg/m^3, particles.density is {density:g} ({off.size} atoms differ)")
        position, radius = d["position"], d["radius"]
        box = np.asarray(d["box"], dtype=float)
        phis = frame_packing_fractions(np.asarray(position, float)[None], radius, Box(box[None, :, 0], box[None, :, 1]))
        frame = None
        n = d["n"]
        velocity = d.get("velocity", np.zeros((n, 3)))
        angular_velocity = d.get("angular_velocity", np.zeros((n, 3)))
        orientation, t_src = None, 0.0
        where = f"the LAMMPS data file {path}" + _renumbering(d["id"])
        if "velocity" not in d:
            where += " (no Velocities section: at rest)"
    else:
        fr, position, radius, phis, i = _dump_frame(path, cfg)
        frame = i
        lo = _check_box(path, fr["box"], cfg, f"dump frame {i}")
        n = fr["n"]
        velocity = fr.get("velocity", np.zeros((n, 3)))
        angular_velocity = fr.get("angular_velocity", np.zeros((n, 3)))
        orientation = fr.get("orientation")
        t_src = float(fr.get("time", 0.0))
        where = f"frame {i} (step {fr['step']}) of the LAMMPS dump {path}" + _renumbering(fr.get("id"))
    if orientation is None:
        orientation = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    position = np.array(position, dtype=np.float64)
    position[:, :2] -= lo[:2]
    state = dict(position=position, velocity=velocity, angular_velocity=angular_velocity,
                 orientation=orientation, radius=radius)
    return state, float(lo[2]), 0.0, t_src, phis, frame, where
