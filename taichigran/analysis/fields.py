"""Coarse-grained velocity fields in the xz plane (docs/model.md section 6: observables, the paper's Fig. 5).

Particles are binned by their centre on an (nz, nx) grid over the container's x and z;
each bin averages, over the particles in it (all y) and over the frames of a time window:

- the translational velocity with the container motion subtracted, v - w'(t) e_z (docs/model.md
  section 6: observables; ``subtract="container"``), or with the affine part subtracted, v - <v>(t), the
  instantaneous mean velocity of all particles (the bed's collective translation, which also
  contains the container's motion; the paper's Fig. 5a; ``subtract="affine"``),
  components (v_x, v_z) [m/s];
- the angular velocity in the plane, (omega_x, omega_z) [1/s], and omega_y [1/s].

Averages are particle-number weighted (every particle-frame counts once); bins with no
particle are NaN.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ._base import Compute, as_array, new_axes, result


class VelocityField(Compute):
    """Coarse-grained xz fields averaged over y and over frames.

    Parameters
    ----------
    bins : int or (int, int)
        Number of bins (nx, nz); an int gives square-ish bins: nx = bins and nz chosen so that
        the bins are as tall as they are wide over the z range.
    x_range, z_range : (float, float), optional
        Grid extent [m]; default the container (``box`` of ``compute``) when given, else the bounding
        box of the centres.
    subtract : "container" or "affine"
        What is subtracted from the translational velocities: the container velocity w'(t) e_z
        (passed to ``compute``; nothing when it is not given), or each frame's mean particle
        velocity.
    """

    def __init__(self, bins=16, x_range=None, z_range=None, subtract: str = "container"):
        if subtract not in ("container", "affine"):
            raise InputError(f"subtract must be 'container' or 'affine', got {subtract!r}")
        self.bins = bins
        self.x_range = x_range
        self.z_range = z_range
        self.subtract = subtract

    def _params(self):
        return {"bins": self.bins, "x_range": self.x_range, "z_range": self.z_range, "subtract": self.subtract}

    def compute(self, position, velocity=None, angular_velocity=None, container_velocity=None, box=None):
        """position (T,N,3) or (N,3) [m]; velocity, angular_velocity of the same shape
        [m/s], [1/s]; container_velocity (T,) or scalar [m/s] w'(t), subtracted from v_z;
        box: the container (a :class:`~taichigran.model.box.Box`, corners (3,) [m]) for the default grid."""
        pos = as_array("position", position, ndim=(2, 3), last=3)
        if pos.ndim == 2:
            pos = pos[None]
        t, n = pos.shape[:2]

        def frames(name, arr):
            if arr is None:
                return None
            a = as_array(name, arr, ndim=(2, 3), last=3)
            a = a[None] if a.ndim == 2 else a
            if a.shape != pos.shape:
                raise InputError(f"{name} has shape {a.shape}, position has {pos.shape}")
            return a

        vel = frames("velocity", velocity)
        omega = frames("angular_velocity", angular_velocity)
        if vel is None and omega is None:
            raise InputError("VelocityField needs velocity or angular_velocity")
        if vel is not None and self.subtract == "affine":
            vel = vel - vel.mean(axis=1, keepdims=True)
        elif vel is not None and container_velocity is not None:
            wv = np.broadcast_to(np.asarray(container_velocity, dtype=float).reshape(-1), (t,))
            vel = vel.copy()
            vel[..., 2] -= wv[:, None]
        lo = None if box is None else box.lower.reshape(-1, 3)[0]
        hi = None if box is None else box.upper.reshape(-1, 3)[0]
        xr = self.x_range or ((lo[0], hi[0]) if box is not None else (pos[..., 0].min(), pos[..., 0].max()))
        zr = self.z_range or ((lo[2], hi[2]) if box is not None else (pos[..., 2].min(), pos[..., 2].max()))
        xr, zr = tuple(map(float, xr)), tuple(map(float, zr))
        if not (xr[1] > xr[0] and zr[1] > zr[0]):
            raise InputError("the field grid has zero extent")
        if np.isscalar(self.bins):
            nx = int(self.bins)
            nz = max(1, int(round(nx * (zr[1] - zr[0]) / (xr[1] - xr[0]))))
        else:
            nx, nz = map(int, self.bins)
        if nx < 1 or nz < 1:
            raise InputError(f"bins must be >= 1, got {self.bins!r}")
        ix = np.floor((pos[..., 0] - xr[0]) / (xr[1] - xr[0]) * nx).astype(np.int64)
        iz = np.floor((pos[..., 2] - zr[0]) / (zr[1] - zr[0]) * nz).astype(np.int64)
        ix = np.where(pos[..., 0] == xr[1], nx - 1, ix)
        iz = np.where(pos[..., 2] == zr[1], nz - 1, iz)
        inside = (ix >= 0) & (ix < nx) & (iz >= 0) & (iz < nz)
        flat = (iz * nx + ix)[inside]
        counts = np.bincount(flat, minlength=nx * nz).astype(float)

        def average(values):
            out = np.full(nx * nz, np.nan)
            sums = np.bincount(flat, weights=values[inside], minlength=nx * nz)
            np.divide(sums, counts, out=out, where=counts > 0)
            return out.reshape(nz, nx)

        self._counts = counts.reshape(nz, nx)
        self._xedges = np.linspace(*xr, nx + 1)
        self._zedges = np.linspace(*zr, nz + 1)
        self._mean_x = average(pos[..., 0])
        self._mean_z = average(pos[..., 2])
        self._v = None if vel is None else np.stack([average(vel[..., 0]), average(vel[..., 2])], axis=-1)
        self._vy = None if vel is None else average(vel[..., 1])
        self._w = None if omega is None else np.stack([average(omega[..., 0]), average(omega[..., 2])], axis=-1)
        self._wy = None if omega is None else average(omega[..., 1])
        self._n_frames = t
        return self._mark_computed()

    @result
    def x_edges(self) -> np.ndarray:
        """(nx+1,) [m]."""
        return self._xedges

    @result
    def z_edges(self) -> np.ndarray:
        """(nz+1,) [m]."""
        return self._zedges

    @result
    def counts(self) -> np.ndarray:
        """(nz,nx) particle-frames per bin."""
        return self._counts

    @result
    def mean_position(self) -> np.ndarray:
        """(nz,nx,2) [m] the mean (x, z) of the particle-frames in each bin."""
        return np.stack([self._mean_x, self._mean_z], axis=-1)

    @result
    def velocity_xz(self):
        """(nz,nx,2) [m/s] (v_x, v_z) with the container or affine motion subtracted, or None."""
        return self._v

    @result
    def velocity_y(self):
        """(nz,nx) [m/s] v_y or None."""
        return self._vy

    @result
    def angular_velocity_xz(self):
        """(nz,nx,2) [1/s] (omega_x, omega_z) or None."""
        return self._w

    @result
    def angular_velocity_y(self):
        """(nz,nx) [1/s] omega_y or None."""
        return self._wy

    @result
    def n_frames(self) -> int:
        return self._n_frames

    def plot(self, ax=None, kind: str = "velocity", length_unit: float = 1e-3):
        """One panel: ``kind`` = "velocity" (arrows of (v_x, v_z), colour |v|), "angular"
        (arrows of (omega_x, omega_z)) or "omega_y" (colour map). Axes in units of
        ``length_unit`` [m] (default mm)."""
        from .figure_style import draw_field_panel

        ax = new_axes(ax)
        draw_field_panel(ax, self, kind, length_unit=length_unit)
        return ax
