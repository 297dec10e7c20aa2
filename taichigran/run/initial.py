"""``initial.from``: start a run from a configuration saved by an earlier run.

The source is a run directory (its ``trajectory.h5``), a trajectory file, a checkpoint file, or
a LAMMPS data or dump file (:mod:`taichigran.run.initial_lammps`).
``initial.at_packing_fraction`` > 0 picks the first stored frame whose packing fraction (centres'
definition, computed from the stored positions) reaches it; 0 picks the last stored state. The
new run then applies its own config (contact parameters, friction, shaking) from shaking time 0.

The state is carried over in the container frame: positions are shifted by the source
container's displacement u(t_src) (its lower corner), and the container velocity is replaced by
the new container's, v -> v - u'(t_src) + u'_new(0), so the packing keeps its place and its
motion relative to the walls. Orientations,
angular velocities and radii are kept; contact histories start empty (as with LAMMPS
``read_data``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ..config import Config
from ..errors import InputError
from ..model import shaking


@dataclass
class InitialState:
    """A saved state to start from: (N,3) position, velocity, angular_velocity; (N,4) orientation;
    (N,) radius [m]; and where it came from (description, source time [s], packing fraction)."""

    position: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    orientation: np.ndarray
    radius: np.ndarray
    description: str
    source_time: float
    packing_fraction: float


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
    from .initial_lammps import lammps_kind

    kind = lammps_kind(path)
    if kind is not None:
        return kind, path
    try:
        with open_readonly(path) as f:
            if "h5md" in f:
                return "trajectory", path
            if "engine" in f and "state" in f:
                return "checkpoint", path
    except OSError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"initial.from = {path} is not a readable HDF5 file, corrupt or truncated ({first})") from None
    raise InputError(f"initial.from = {path} is neither a taichigran trajectory nor a checkpoint "
                     f"(nor a LAMMPS data or dump file)")


def load_initial_state(cfg: Config, motion=None) -> InitialState:
    """Read the state ``cfg.initial`` asks for and put it into the frame of the new container
    (``motion``: its :class:`~taichigran.engine.container.ContainerMotion`; default the
    sinusoid of cfg.shaking).
    InputError for an unreadable source, a packing fraction never reached, a particle count that
    differs from particles.count, or particles outside the new box."""
    from ..analysis.packing import packing_fraction_centers

    kind, path = resolve_source(cfg.initial.source)
    target = cfg.initial.at_packing_fraction
    if kind == "trajectory":
        from ..io.h5md import TrajectoryReader

        with TrajectoryReader(path) as tr:
            if tr.n_frames == 0:
                raise InputError(f"initial.from = {path} holds no frames")
            phis = np.array([packing_fraction_centers(tr.read("position", i), tr.radius) for i in range(tr.n_frames)])
            if target > 0:
                hits = np.nonzero(phis >= target)[0]
                if hits.size == 0:
                    raise InputError(
                        f"initial.from = {path} never reaches packing fraction {target:g} "
                        f"(highest {phis.max():.4f} at t = {tr.frame_times[int(np.argmax(phis))]:.4g} s)"
                    )
                i = int(hits[0])
            else:
                i = tr.n_frames - 1
            fr = tr.frame(i)
            src_cfg = tr.config()
            w_src = np.asarray(fr.box_offset, dtype=np.float64)
            wv_src = _container_velocity(tr, fr.step, src_cfg, fr.time)
            state = dict(position=fr.position, velocity=fr.velocity, angular_velocity=fr.angular_velocity,
                         orientation=fr.orientation, radius=tr.radius)
            t_src, phi = fr.time, float(phis[i])
            where = f"frame {i} (t = {t_src:.6g} s) of {path}"
    elif kind == "checkpoint":
        from ..io.checkpoint import load_checkpoint

        ck = load_checkpoint(path)
        s = ck.state
        phi = packing_fraction_centers(s["position"], s["radius"])
        if target > 0 and phi < target:
            raise InputError(f"initial.from = {path}: the checkpoint's packing fraction {phi:.4f} is below {target:g}")
        w_src = _vector(s, "container_offset")
        wv_src = _vector(s, "container_velocity")
        t_src = float(s.get("shaking_time", 0.0))
        state = {k: s[k] for k in ("position", "velocity", "angular_velocity", "orientation", "radius")}
        where = f"the checkpoint {path} (t = {t_src:.6g} s)"
    else:
        from .initial_lammps import load_lammps_source

        state, w_src, wv_src, t_src, phi, where = load_lammps_source(path, kind, cfg)

    n = len(state["radius"])
    if n != cfg.particles.count:
        raise InputError(f"initial.from has {n} particles but particles.count = {cfg.particles.count}")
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
    return InitialState(
        position=pos, velocity=vel, angular_velocity=np.array(state["angular_velocity"], dtype=np.float64),
        orientation=np.array(state["orientation"], dtype=np.float64), radius=np.array(state["radius"], dtype=np.float64),
        description=f"{where}, packing fraction {phi:.4f}", source_time=float(t_src), packing_fraction=float(phi),
    )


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
