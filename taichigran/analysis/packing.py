"""Packing fraction, four definitions (MODEL.md section 6), and the z-profile of the solid fraction.

- ``centers``: the paper's, solid volume over the volume of the bounding box of the centres;
- ``surfaces``: the same box grown by each particle's radius (bounding box of the surfaces);
- ``bulk``: the plateau of the z-profile of the local solid fraction, boundary layers excluded
  at the floor and the free surface (the side walls' layers are inside its cross-section);
- ``core``: the solid fraction of a central region away from all boundaries, the bulk's z range
  and the container's x-y section shrunk by the same boundary layer at each side wall; the
  spheres are counted by their centres (sum of the volumes of the spheres whose centre lies in
  the region over the region's volume: unbiased for a homogeneous packing, exact for a lattice
  whose cells tile the region). The one definition that does not depend on the box size.

The profile is exact: each sphere contributes its intersection volume with each z-slab,
V = pi [r^2 u - u^3/3] between u1 = clip(z_lo - z_c, -r, r) and u2 = clip(z_hi - z_c, -r, r),
divided by the slab volume (cross-section area times the bin width).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..model.box import Box
from ._base import Compute, as_array, new_axes, result


def sphere_volume(radius) -> np.ndarray:
    """4/3 pi r^3 [m^3] of each radius [m]."""
    return 4.0 / 3.0 * np.pi * np.asarray(radius, dtype=float) ** 3


def _frames_and_radius(position, radius):
    pos = as_array("position", position, ndim=(2, 3), last=3)
    single = pos.ndim == 2
    if single:
        pos = pos[None]
    r = as_array("radius", radius, ndim=(0, 1))
    r = np.broadcast_to(r, pos.shape[1:2]).astype(float)
    if pos.shape[1] == 0:
        raise InputError("packing fraction of an empty set of particles")
    return pos, r, single


#: why a packing fraction is NaN, by definition (the centres' box of a bed one layer deep, or of
#: a single sphere, has no volume; a bed without a bulk has no plateau)
UNDEFINED_REASONS = {
    "centers": "the centres' bounding box has no volume (the centres lie in one plane: a one-layer bed)",
    "surfaces": "the surfaces' bounding box has no volume",
    "bulk": "the solid-fraction profile has no bulk plateau (a bed too shallow)",
    "core": "no central region away from the walls, floor and free surface (a box or bed too small)",
}


def _solid_over_box(solid: float, extent) -> np.ndarray:
    """solid volume / prod(extent) per frame; NaN where the box has no volume
    (:data:`UNDEFINED_REASONS`)."""
    volume = np.prod(extent, axis=1)
    return np.divide(solid, volume, out=np.full(volume.shape, np.nan), where=volume > 0)


def packing_fraction_centers(position, radius):
    """The paper's packing fraction: sum of sphere volumes over the volume of the bounding box
    of the centres. position (N,3) or (T,N,3) [m]; radius (N,) or scalar [m]. Returns a float or (T,);
    NaN where the centres' box has no volume (``UNDEFINED_REASONS["centers"]``)."""
    pos, r, single = _frames_and_radius(position, radius)
    phi = _solid_over_box(sphere_volume(r).sum(), pos.max(axis=1) - pos.min(axis=1))
    return float(phi[0]) if single else phi


def packing_fraction_surfaces(position, radius):
    """Sum of sphere volumes over the volume of the bounding box of the sphere surfaces
    (min(x - r) .. max(x + r) on each axis). Same shapes as :func:`packing_fraction_centers`."""
    pos, r, single = _frames_and_radius(position, radius)
    lo = (pos - r[None, :, None]).min(axis=1)
    hi = (pos + r[None, :, None]).max(axis=1)
    phi = _solid_over_box(sphere_volume(r).sum(), hi - lo)
    return float(phi[0]) if single else phi


def solid_volume_below(z, centers_z, radius) -> np.ndarray:
    """Exact solid volume [m^3] of the spheres below each height ``z`` (any shape) [m]:
    sum_i pi [r_i^2 u - u^3/3]_{-r_i}^{clip(z - z_i, -r_i, r_i)}.

    A sphere wholly below z adds its volume 4/3 pi r_i^3 (summed in the order of the spheres'
    tops, a cumulative sum); only the spheres that z cuts (|z - z_i| < r_i, a few per height)
    add a cap, so the cost is O(N log N + cuts) instead of O(N x heights)."""
    z = np.asarray(z, dtype=float)
    zc = np.asarray(centers_z, dtype=float).reshape(-1)
    r = np.broadcast_to(np.asarray(radius, dtype=float), zc.shape)
    flat = z.reshape(-1)
    # spheres wholly below: those whose top z_i + r_i <= z
    top = zc + r
    by_top = np.argsort(top, kind="stable")
    whole = np.concatenate([[0.0], np.cumsum(4.0 / 3.0 * np.pi * r[by_top] ** 3)])
    out = whole[np.searchsorted(top[by_top], flat, side="right")]
    # spheres cut by a height: z_i - r_i < z < z_i + r_i
    order = np.argsort(flat, kind="stable")
    zs = flat[order]
    first = np.searchsorted(zs, zc - r, side="right")
    last = np.searchsorted(zs, top, side="left")
    count = np.maximum(last - first, 0)
    total = int(count.sum())
    if total:
        sphere = np.repeat(np.arange(len(zc)), count)
        k = np.repeat(first, count) + (np.arange(total) - np.repeat(np.cumsum(count) - count, count))
        u = zs[k] - zc[sphere]
        rs = r[sphere]
        cap = np.pi * (rs**2 * u - u**3 / 3.0 + 2.0 / 3.0 * rs**3)
        out[order] += np.bincount(k, cap, minlength=len(zs))
    return out.reshape(z.shape)


def packing_fraction_in_region(position, radius, lower, upper) -> float:
    """Solid fraction of the region lower..upper (3,) [m], spheres counted by their centres:
    sum of 4/3 pi r_i^3 over the centres inside, over the region's volume. position (N,3) [m],
    radius (N,) or scalar [m]. NaN for a region without volume."""
    pos, r, _ = _frames_and_radius(position, radius)
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    volume = float(np.prod(hi - lo))
    if not (np.all(hi > lo) and volume > 0):
        return float("nan")
    inside = np.all((pos[0] >= lo) & (pos[0] < hi), axis=1)
    return float(sphere_volume(r[inside]).sum() / volume)


class SolidFractionProfile(Compute):
    """z-profile of the local solid fraction, exact sphere-slab intersection volumes per bin.

    Parameters
    ----------
    bin_width : float, optional
        Bin width [m]; default a tenth of the mean diameter.
    z_range : (float, float), optional
        Profile range [m]; default from the container floor (``box.lower[2]``, else the lowest
        sphere bottom) to the highest sphere top.
    """

    def __init__(self, bin_width: float | None = None, z_range=None):
        if bin_width is not None and not (bin_width > 0):
            raise InputError(f"bin_width must be positive, got {bin_width!r}")
        self.bin_width = bin_width
        self.z_range = z_range

    def _params(self):
        return {"bin_width": self.bin_width, "z_range": self.z_range}

    def compute(self, position, radius, box=None):
        """position (N,3) [m]; radius (N,) [m]; box: the container, a
        :class:`~taichigran.model.box.Box` of corners (3,) [m] (its x-y cross-section is the slab
        area; default the bounding box of the surfaces)."""
        pos, r, single = _frames_and_radius(position, radius)
        if not single:
            raise InputError("SolidFractionProfile.compute takes one frame: position of shape (N,3)")
        pos = pos[0]
        lo_s = (pos - r[:, None]).min(axis=0)
        hi_s = (pos + r[:, None]).max(axis=0)
        lo = lo_s if box is None else box.lower
        hi = hi_s if box is None else box.upper
        self._area = float((hi[0] - lo[0]) * (hi[1] - lo[1]))
        if not self._area > 0:
            raise InputError("the cross-section of the container is empty")
        if self.z_range is not None:
            z0, z1 = map(float, self.z_range)
        else:
            z0 = float(lo[2])
            z1 = float(hi_s[2])
        width = self.bin_width if self.bin_width is not None else 0.2 * float(np.mean(r))
        nbins = max(1, int(np.ceil((z1 - z0) / width - 1e-9)))
        self._edges = z0 + width * np.arange(nbins + 1)
        self._z = pos[:, 2].copy()
        self._r = r.copy()
        below = solid_volume_below(self._edges, self._z, self._r)
        self._fraction = np.diff(below) / (self._area * width)
        self._diameter = 2.0 * float(np.mean(r))
        return self._mark_computed()

    def solid_volume_between(self, z_lo: float, z_hi: float) -> float:
        """Exact solid volume [m^3] between two heights [m] (needs ``compute``)."""
        if not self._computed:
            raise InputError("call compute() first")
        v = solid_volume_below(np.array([z_lo, z_hi]), self._z, self._r)
        return float(v[1] - v[0])

    @result
    def bin_edges(self) -> np.ndarray:
        """(B+1,) [m] bin edges in z."""
        return self._edges

    @result
    def bin_centers(self) -> np.ndarray:
        """(B,) [m] bin centres in z."""
        return 0.5 * (self._edges[1:] + self._edges[:-1])

    @result
    def solid_fraction(self) -> np.ndarray:
        """(B,) local solid fraction (dimensionless) per bin."""
        return self._fraction

    @result
    def area(self) -> float:
        """Cross-section area [m^2] of the slabs."""
        return self._area

    @result
    def diameter(self) -> float:
        """Mean particle diameter [m]."""
        return self._diameter

    def plot(self, ax=None, plateau=None, **kwargs):
        """Solid fraction against height in diameters; ``plateau`` = (z1, z2, phi) shades it."""
        ax = new_axes(ax)
        d = self.diameter
        ax.plot(self.solid_fraction, (self.bin_centers - self._edges[0]) / d, lw=1, **kwargs)
        if plateau is not None:
            z1, z2, phi = plateau
            ax.axhspan((z1 - self._edges[0]) / d, (z2 - self._edges[0]) / d, color="0.9", zorder=0)
            ax.axvline(phi, color="0.4", ls="--", lw=0.8)
        ax.set_xlabel(r"solid fraction $\phi(z)$")
        ax.set_ylabel(r"height $z/d$")
        return ax


class PackingFraction(Compute):
    """The four packing fractions (module docstring) for one frame or a sequence of frames.

    Parameters
    ----------
    boundary_layer : float
        Thickness, in mean diameters, excluded from the bulk plateau above the floor and below
        the bed surface (default 3: the wall layering and the loose surface layer decay within
        a few diameters).
    bin_width : float, optional
        Profile bin width [m] (default a tenth of the mean diameter).

    The bed surface is located where the profile, smoothed over one diameter, last exceeds half
    of its bulk level (the median of the smoothed profile over bins above half its maximum).
    The bulk value is the exact solid volume between floor + boundary_layer and
    surface - boundary_layer over that slab's volume; for a bed shallower than
    2 boundary_layer + 2 d the central half of floor..surface is used. The core region is that
    z range times the container's x-y section less boundary_layer at each side wall (NaN when
    less than two diameters are left across).
    """

    def __init__(self, boundary_layer: float = 3.0, bin_width: float | None = None):
        if not (boundary_layer >= 0):
            raise InputError(f"boundary_layer must be >= 0, got {boundary_layer!r}")
        self.boundary_layer = float(boundary_layer)
        self.bin_width = bin_width

    def _params(self):
        return {"boundary_layer": self.boundary_layer, "bin_width": self.bin_width}

    def compute(self, position, radius, box=None):
        """position (N,3) or (T,N,3) [m]; radius (N,) [m]; box: the container, a
        :class:`~taichigran.model.box.Box` of corners (3,) or (T,3) [m] (x-y cross-section and
        floor height for the profile)."""
        pos, r, single = _frames_and_radius(position, radius)
        t = pos.shape[0]
        if box is not None and box.lower.ndim == 1:
            box = Box(np.broadcast_to(box.lower, (t, 3)), np.broadcast_to(box.upper, (t, 3)))
        self._single = single
        self._centers = packing_fraction_centers(pos, r)
        self._surfaces = packing_fraction_surfaces(pos, r)
        bulk = np.empty(t)
        err = np.empty(t)
        core = np.empty(t)
        ranges = np.empty((t, 2))
        profile = None
        for k in range(t):
            profile = SolidFractionProfile(self.bin_width).compute(pos[k], r, None if box is None else box[k])
            bulk[k], err[k], ranges[k] = _plateau(profile, self.boundary_layer)
            core[k] = self._core(pos[k], r, None if box is None else box[k], ranges[k], profile.diameter)
        self._bulk, self._bulk_error, self._ranges, self._profile = bulk, err, ranges, profile
        self._core_values = core
        return self._mark_computed()

    def _core(self, pos, r, box, z_range, diameter) -> float:
        """The core solid fraction of one frame (see the class docstring)."""
        if not np.all(np.isfinite(z_range)):
            return float("nan")
        lo_xy = (pos[:, :2] - r[:, None]).min(axis=0) if box is None else np.asarray(box.lower, float)[:2]
        hi_xy = (pos[:, :2] + r[:, None]).max(axis=0) if box is None else np.asarray(box.upper, float)[:2]
        margin = self.boundary_layer * diameter
        lo = np.array([lo_xy[0] + margin, lo_xy[1] + margin, z_range[0]])
        hi = np.array([hi_xy[0] - margin, hi_xy[1] - margin, z_range[1]])
        if np.any(hi[:2] - lo[:2] < 2 * diameter):
            return float("nan")
        return packing_fraction_in_region(pos, r, lo, hi)

    def _out(self, arr):
        return float(arr[0]) if self._single else arr

    @result
    def centers(self):
        """Paper's definition (bounding box of centres): float or (T,)."""
        return self._out(self._centers)

    @result
    def surfaces(self):
        """Bounding box of the surfaces: float or (T,)."""
        return self._out(self._surfaces)

    @result
    def bulk(self):
        """Bulk plateau of the solid-fraction profile: float or (T,) (NaN when the bed has no bulk)."""
        return self._out(self._bulk)

    @result
    def core(self):
        """Central region away from every boundary, centres counted: float or (T,) (NaN when
        there is no such region)."""
        return self._out(self._core_values)

    @result
    def bulk_error(self):
        """Standard error of the bulk plateau from its layer-to-layer scatter: float or (T,)."""
        return self._out(self._bulk_error)

    @result
    def bulk_range(self) -> np.ndarray:
        """(2,) or (T,2) [m]: the z range of the plateau."""
        return self._ranges[0] if self._single else self._ranges

    @result
    def profile(self) -> SolidFractionProfile:
        """The :class:`SolidFractionProfile` of the last frame."""
        return self._profile

    def plot(self, ax=None):
        """The last frame's profile with its plateau."""
        z = self._ranges[-1]
        return self._profile.plot(ax, plateau=(z[0], z[1], self._bulk[-1]))


def _plateau(profile: SolidFractionProfile, boundary_layer: float):
    """(phi_bulk, its standard error, (z1, z2)) of one profile."""
    d = profile.diameter
    edges = profile.bin_edges
    width = edges[1] - edges[0]
    phi = profile.solid_fraction
    k = max(1, int(round(d / width)))
    smooth = np.convolve(phi, np.ones(k) / k, mode="same")
    nan = (np.nan, np.nan, (np.nan, np.nan))
    if not np.any(smooth > 0):
        return nan
    dense = smooth > 0.5 * smooth.max()
    level = float(np.median(smooth[dense]))
    above = np.nonzero(smooth >= 0.5 * level)[0]
    floor = edges[0]
    surface = edges[above[-1] + 1]
    z1, z2 = floor + boundary_layer * d, surface - boundary_layer * d
    if z2 - z1 < 2 * d:
        z1, z2 = floor + 0.25 * (surface - floor), surface - 0.25 * (surface - floor)
    if not z2 > z1:
        return nan
    volume = profile.solid_volume_between(z1, z2)
    bulk = volume / (profile.area * (z2 - z1))
    # layer-to-layer scatter: slabs one diameter thick inside the plateau
    n_layers = int((z2 - z1) // d)
    if n_layers >= 2:
        cuts = z1 + d * np.arange(n_layers + 1)
        below = solid_volume_below(cuts, profile._z, profile._r)
        layers = np.diff(below) / (profile.area * d)
        err = float(np.std(layers, ddof=1) / np.sqrt(n_layers))
    else:
        err = np.nan
    return bulk, err, (z1, z2)
