"""``initial.from``: start a run from a configuration saved by an earlier run.

The source is a run directory (its ``trajectory.h5``), a trajectory file, a checkpoint file, or
a LAMMPS data or dump file (:mod:`taichigran.run.initial_lammps`).
``initial.at_packing_fraction`` > 0 picks the frame reached by densification: the first stored
frame after shaking started (shaking time t >= 0) at which the packing fraction, in the definition
``initial.packing_definition`` (computed from the stored positions, :mod:`taichigran.model.packing`),
crosses the threshold from below (:func:`first_crossing`); with ``initial.at_packing_fraction_rise``
the threshold is the first shaking frame's packing fraction plus that rise (a trajectory only). A source whose first shaking frame is
already at or above the threshold (a settled bed that reads dense: nothing was densified), or that
never reaches it, is refused; so is a single state (a checkpoint, a LAMMPS data file), which
cannot show the crossing. 0 picks the last stored state. What was chosen (frame, step, time, the
packing fraction in every definition) is logged and written to ``initial_state.json`` in the new
run directory (:data:`INITIAL_STATE_FILE`). The new run then applies its own config (contact
parameters, friction, shaking) from shaking time 0.

The state is carried over in the container frame: positions are shifted by the source
container's displacement u(t_src) (its lower corner), and the container velocity is replaced by
the new container's, v -> v - u'(t_src) + u'_new(0), so the packing keeps its place and its
motion relative to the walls. Orientations,
angular velocities and radii are kept; contact histories start empty (as with LAMMPS
``read_data``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from ..config import Config
from ..errors import InputError, first_line
from ..model import shaking
from ..model.packing import report_text, undefined_reason
from .densification import first_crossing, frame_packing_fractions
from ..model.stability import diameter_range


#: the record of the chosen source state, in the new run directory
INITIAL_STATE_FILE = "initial_state.json"


@dataclass
class InitialState:
    """A saved state to start from: (N,3) position, velocity, angular_velocity; (N,4) orientation;
    (N,) radius [m]; and where it came from (description, source time [s], the packing fraction in
    the threshold's definition, and :attr:`record`: source, frame, step, time, threshold and the
    packing fraction in every definition, as written to :data:`INITIAL_STATE_FILE`)."""

    position: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    orientation: np.ndarray
    radius: np.ndarray
    description: str
    source_time: float
    packing_fraction: float
    record: dict = field(default_factory=dict)


def resolve_source(path: str) -> tuple[str, str]:
    """(kind, file) of an ``initial.from`` path: kind is "trajectory", "checkpoint", or
    "lammps-data" / "lammps-dump" (see :mod:`taichigran.run.initial_lammps`)."""
    from ..io.h5md import open_readonly

    path = os.path.expanduser(path)
    if os.path.isdir(path):
        for name, kind in (("trajectory.h5", "trajectory"), ("checkpoint.h5", "checkpoint")):
            f = os.path.join(path, name)
            if os.path.exists(f):
                return kind, f
        raise InputError(f"initial.from = {path}: the folder holds neither trajectory.h5 nor checkpoint.h5")
    if not os.path.exists(path):
        raise InputError(f"initial.from = {path}: no such run directory or file")
    if os.path.getsize(path) == 0:
        raise InputError(f"initial.from = {path} is an empty file")
    from .initial_lammps import lammps_kind

    kind = lammps_kind(path)
    if kind is not None:
        return kind, path
    import h5py

    if not h5py.is_hdf5(path):
        raise InputError(f"initial.from = {path} is not a readable HDF5 file (no HDF5 signature: a trajectory or "
                         "checkpoint corrupt or truncated, or another kind of file) nor a LAMMPS data or dump file")
    try:
        with open_readonly(path) as f:
            if "h5md" in f:
                return "trajectory", path
            if "engine" in f and "state" in f:
                return "checkpoint", path
    except (OSError, RuntimeError, KeyError, ValueError) as exc:  # h5py's errors of a damaged file
        raise InputError(f"initial.from = {path} is not a readable HDF5 file, corrupt or truncated ({first_line(exc)})") from None
    raise InputError(f"initial.from = {path} is neither a taichigran trajectory nor a checkpoint "
                     f"(nor a LAMMPS data or dump file)")


def load_initial_state(cfg: Config, motion=None) -> InitialState:
    """Read the state ``cfg.initial`` asks for and put it into the frame of the new container
    (``motion``: its :class:`~taichigran.engine.container.ContainerMotion`; default the
    sinusoid of cfg.shaking). InputError for an unreadable source, a threshold not crossed by
    densification (:func:`first_crossing`), a single state with a threshold, a particle count
    that differs from particles.count, values the engine cannot take (not finite, a zero
    orientation, radii outside cfg's size distribution), or particles outside the new box. The
    packing fractions of a damaged source's frames are computed without numpy's warnings (the
    state chosen is checked)."""
    with np.errstate(all="ignore"):
        return _load_initial_state(cfg, motion)


def _load_initial_state(cfg: Config, motion) -> InitialState:
    kind, path = resolve_source(cfg.initial.source)
    target, rise = cfg.initial.at_packing_fraction, cfg.initial.at_packing_fraction_rise
    definition = cfg.initial.packing_definition
    record = {"source": path, "kind": kind, "threshold": target or None, "threshold_rise": rise or None,
              "threshold_definition": definition if (target > 0 or rise > 0) else None}
    if rise > 0 and kind != "trajectory":
        raise InputError(f"initial.from = {path} ({kind}): initial.at_packing_fraction_rise needs a taichigran "
                         f"trajectory (the shaking frames to measure the rise from)")
    if target > 0 and kind in ("checkpoint", "lammps-data"):
        raise InputError(f"initial.from = {path} is a single state ({kind}): initial.at_packing_fraction needs "
                         f"the frames of a densification (a trajectory or a LAMMPS dump) to find the crossing in")
    if kind == "trajectory":
        from ..io.h5md import TrajectoryReader
        from ..model.box import Box

        with TrajectoryReader(path) as tr:
            if tr.n_frames == 0:
                raise InputError(f"initial.from = {path} holds no frames")
            n = tr.n_frames
            if target > 0 or rise > 0:
                box = Box.from_h5md(tr.read("box_edges")[:n], tr.read("box_offset")[:n])
                phis = frame_packing_fractions(tr.read("position")[:n], tr.radius, box)
                shaking_frames = np.nonzero(tr.frame_times[:n] >= 0)[0]
                start = float(phis[definition][shaking_frames[0]]) if shaking_frames.size else None
                if rise > 0 and start is not None:
                    target = start + rise
                    record["threshold"] = target
                i = first_crossing(tr.frame_times[:n], phis[definition], target, definition, path)
                record["phi_at_shaking_start"] = start
            else:
                i = n - 1
            fr = tr.frame(i)
            all_phi = frame_packing_fractions(fr.position[None], tr.radius, Box(fr.box.lower[None], fr.box.upper[None]))
            src_cfg = tr.config()
            w_src = np.asarray(fr.box_offset, dtype=np.float64)
            wv_src = _container_velocity(tr, fr.step, src_cfg, fr.time)
            state = dict(position=fr.position, velocity=fr.velocity, angular_velocity=fr.angular_velocity,
                         orientation=fr.orientation, radius=tr.radius)
            t_src = fr.time
            record.update(frame=i, step=fr.step, time=float(fr.time))
            where = f"frame {i} (t = {t_src:.6g} s) of {path}"
    elif kind == "checkpoint":
        from ..io.checkpoint import load_checkpoint

        ck = load_checkpoint(path)
        s = ck.state
        all_phi = frame_packing_fractions(np.asarray(s["position"])[None], s["radius"])
        w_src = _vector(s, "container_offset")
        wv_src = _vector(s, "container_velocity")
        t_src = float(s.get("shaking_time", 0.0))
        state = {k: s[k] for k in ("position", "velocity", "angular_velocity", "orientation", "radius")}
        record.update(frame=None, step=None, time=t_src)
        where = f"the checkpoint {path} (t = {t_src:.6g} s)"
    else:
        from .initial_lammps import load_lammps_source

        state, w_src, wv_src, t_src, all_phi, frame, where = load_lammps_source(path, kind, cfg)
        record.update(frame=frame, step=None, time=float(t_src))
    first = {d: float(v[0]) for d, v in all_phi.items()}  # null where undefined (NaN, or above 1)
    record["packing_fraction"] = {d: None if undefined_reason(d, v, first.get("surfaces")) else v
                                  for d, v in first.items()}
    phi = float(all_phi[definition][0])

    n = len(state["radius"])
    if n != cfg.particles.count:
        raise InputError(f"initial.from has {n} particles but particles.count = {cfg.particles.count}")
    _check_values(path, state, cfg)
    pos = np.array(state["position"], dtype=np.float64)
    vel = np.array(state["velocity"], dtype=np.float64)
    pos -= _as_vector(w_src)
    wv_new = np.zeros(3)
    if motion is not None:
        wv_new[motion.axis] = motion.velocity_py(0.0)
    else:
        sh = cfg.shaking
        wv_new[2] = shaking.velocity(sh.amplitude, sh.frequency, sh.phase, 0.0)
    vel += wv_new - _as_vector(wv_src)
    box = np.asarray(cfg.box.size, dtype=np.float64)
    outside = np.nonzero(np.any((pos < 0) | (pos > box[None, :]), axis=1))[0]
    if outside.size:
        i = int(outside[0])
        raise InputError(
            f"initial.from: particle {i} at {pos[i].tolist()} m lies outside box.size {cfg.box.size} "
            f"({outside.size} particles outside)"
        )
    phis_text = report_text(first)
    return InitialState(
        position=pos, velocity=vel, angular_velocity=np.array(state["angular_velocity"], dtype=np.float64),
        orientation=np.array(state["orientation"], dtype=np.float64), radius=np.array(state["radius"], dtype=np.float64),
        description=f"{where}, packing fraction {phis_text}", source_time=float(t_src), packing_fraction=phi,
        record=record,
    )


def _check_values(path, state: dict, cfg: Config) -> None:
    """InputError naming the first particle of ``state`` the engine cannot take: a value that is not
    finite, an orientation of zero length, or a radius outside the range of cfg's size
    distribution (the neighbour grid and list are sized for that range)."""
    for name in ("position", "velocity", "angular_velocity", "orientation", "radius"):
        a = np.asarray(state[name], dtype=np.float64)
        bad = np.nonzero(~np.isfinite(a.reshape(len(a), -1)).all(axis=1))[0]
        if bad.size:
            raise InputError(f"initial.from = {path}: particle {int(bad[0])} has a {name} that is not finite "
                             f"({bad.size} particles)")
    q = np.linalg.norm(np.asarray(state["orientation"], dtype=np.float64), axis=1)
    if np.any(q == 0):
        raise InputError(f"initial.from = {path}: particle {int(np.argmin(q))} has an orientation of zero length")
    r = np.asarray(state["radius"], dtype=np.float64)
    lo, hi = (0.5 * d for d in diameter_range(cfg))
    bad = np.nonzero((r < lo * (1 - 1e-9)) | (r > hi * (1 + 1e-9)))[0]
    if bad.size:
        d = cfg.particles.diameter
        spread = max(2 * r.max() / d - 1, 1 - 2 * r.min() / d)
        raise InputError(f"initial.from = {path}: particle {int(bad[0])} has radius {r[bad[0]]:g} m, outside "
                         f"{lo:g}-{hi:g} m, the radii of particles.diameter = {d:g} m and its "
                         f"polydispersity ({bad.size} particles; the file's diameters "
                         f"{2 * r.min():g}-{2 * r.max():g} m need particles.polydispersity >= {spread:.3g} "
                         f"with a uniform distribution)")


def _finite(x):
    x = float(x)
    return x if np.isfinite(x) else None


def _as_vector(u) -> np.ndarray:
    """A container displacement or velocity as (3,): a scalar is the z component."""
    u = np.asarray(u, dtype=np.float64)
    return u if u.shape == (3,) else np.array([0.0, 0.0, float(u)])


def _vector(state: dict, name: str) -> np.ndarray:
    """state[name + "_vector"] (3,), else state[name] along z (checkpoints of older versions)."""
    if f"{name}_vector" in state:
        return np.asarray(state[f"{name}_vector"], dtype=np.float64)
    return _as_vector(state.get(name, 0.0))


def _container_velocity(tr, step: int, src_cfg: Config, t: float) -> np.ndarray:
    """u'(t) (3,) [m/s] of the source run at a frame: from its config's law for a built-in motion
    that is not vertical, else the stored z observable at that step, else the law's (0 for a
    user class without the observable)."""
    law = src_cfg.shaking.law()
    if law is not None and law.axis != 2:
        v = np.zeros(3)
        v[law.axis] = law.velocity(t)
        return v
    try:
        s = tr.observable("container_velocity")
        hit = np.nonzero(s.step == step)[0]
        if hit.size:
            return _as_vector(float(s.value[hit[0]]))
    except InputError:
        pass
    if law is None:
        return np.zeros(3)
    return _as_vector(law.velocity(t))
