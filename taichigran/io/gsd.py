"""GSD export (HOOMD-blue's trajectory format; OVITO, freud, MDAnalysis and HOOMD read it).

:func:`write_gsd` takes the frames of :func:`taichigran.io.dump.write_dump` and writes one GSD
frame each, in the HOOMD schema (``gsd.hoomd``; needs the ``gsd`` package from PyPI):

- ``configuration/box`` = [Lx, Ly, Lz, 0, 0, 0], the container's edges; ``configuration/step``.
- ``particles/position``: GSD boxes are centred on the origin, so positions are relative to the
  container's centre: lab position = position + ``log/taichigran/box_center``.
- ``particles/diameter``, ``mass``, ``velocity``, ``orientation`` (unit quaternions (w, x, y, z),
  body -> lab, HOOMD's convention as ours), ``moment_inertia`` (principal moments, a solid
  sphere's 2/5 m r^2 on each axis) and ``angmom``: HOOMD's angular momentum conjugate quaternion
  p = 2 q (0, I omega_body) = 2 I (0, omega) q (quaternion products; omega the lab-frame angular
  velocity), so that HOOMD's omega_body = (conj(q) p / 2).v / I gives back ours.
- ``particles/types`` = ["sphere"], every typeid 0.
- ``log/taichigran/time`` (the frame's time [s]) and ``log/taichigran/box_center`` (3,) [m].

Units are SI (m, s, kg): GSD has none of its own. HOOMD's schema stores particle data as float32
(about 7 significant digits; positions are relative to the centre, so the error is ~1e-7 of the
box); the walls are not periodic, which GSD cannot say.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

INSTALL_HINT = "GSD export needs the gsd package: pip install gsd"
TYPE_NAME = "sphere"


def _gsd_hoomd():
    try:
        import gsd.hoomd
    except ImportError:
        raise InputError(INSTALL_HINT) from None
    return gsd.hoomd


def angular_momentum_quaternion(orientation, angular_velocity, moment_inertia) -> np.ndarray:
    """HOOMD's ``angmom`` (N,4): p = 2 I (0, omega) q for spheres of moment of inertia I (N,)
    [kg m^2], orientations q (N,4) (w, x, y, z) and lab-frame angular velocities omega (N,3) [1/s]."""
    q = np.asarray(orientation, dtype=float)
    w = np.asarray(angular_velocity, dtype=float)
    scale = 2.0 * np.asarray(moment_inertia, dtype=float)[:, None]
    p = np.empty_like(q)
    p[:, 0] = -np.einsum("ij,ij->i", w, q[:, 1:])
    p[:, 1:] = q[:, :1] * w + np.cross(w, q[:, 1:])
    return scale * p


def _frame(hoomd, frame: dict):
    x = np.asarray(frame["position"], dtype=float)
    n = len(x)
    order = np.argsort(np.asarray(frame["id"]), kind="stable") if frame.get("id") is not None else np.arange(n)
    box = np.asarray(frame["box"], dtype=float).reshape(3, 2)
    center = box.mean(axis=1)
    g = hoomd.Frame()
    g.configuration.step = int(frame.get("step", 0))
    g.configuration.box = [*(box[:, 1] - box[:, 0]), 0.0, 0.0, 0.0]
    g.configuration.dimensions = 3
    p = g.particles
    p.N = n
    p.types = [TYPE_NAME]
    p.typeid = np.zeros(n, dtype=np.uint32)
    p.position = x[order] - center
    if frame.get("radius") is not None:
        p.diameter = 2.0 * np.asarray(frame["radius"], dtype=float)[order]
    if frame.get("velocity") is not None:
        p.velocity = np.asarray(frame["velocity"], dtype=float)[order]
    if frame.get("orientation") is not None:
        p.orientation = np.asarray(frame["orientation"], dtype=float)[order]
    if frame.get("mass") is not None:
        p.mass = np.asarray(frame["mass"], dtype=float)[order]
        if frame.get("radius") is not None:
            inertia = 0.4 * p.mass * (0.5 * p.diameter) ** 2
            p.moment_inertia = np.repeat(inertia[:, None], 3, axis=1)
            if frame.get("angular_velocity") is not None and frame.get("orientation") is not None:
                p.angmom = angular_momentum_quaternion(p.orientation, np.asarray(frame["angular_velocity"])[order],
                                                       inertia)
    for key, value in (("position", x), ("radius", frame.get("radius")), ("velocity", frame.get("velocity")),
                       ("angular_velocity", frame.get("angular_velocity")),
                       ("orientation", frame.get("orientation")), ("mass", frame.get("mass"))):
        if value is not None and len(value) != n:
            raise InputError(f"GSD frame: '{key}' has {len(value)} rows, expected {n}")
    g.log["taichigran/time"] = np.array([float(frame.get("time") or 0.0)])
    g.log["taichigran/box_center"] = center
    return g


def write_gsd(path, frames, *, append: bool = False) -> None:
    """Write frames as a GSD file (HOOMD schema; see the module docstring for the fields).

    frames: an iterable of dicts as for :func:`taichigran.io.dump.write_dump` (step, box (3,2)
    [m], position (N,3) [m], optional time [s], radius (N,) [m], velocity (N,3) [m/s],
    angular_velocity (N,3) [1/s], orientation (N,4) (w, x, y, z), id (N,): rows are written in id
    order) and, for moment_inertia and angmom, mass (N,) [kg]. append: add to an existing file.
    """
    hoomd = _gsd_hoomd()
    with hoomd.open(str(path), mode="a" if append else "w") as f:
        for frame in frames:
            f.append(_frame(hoomd, frame))
