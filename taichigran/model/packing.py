"""Packing fraction, four definitions (docs/model.md section 6: observables), and the z-profile of the solid
fraction: the formulas a run records (``/observables``) and the analysis recomputes from frames,
in one place so that both agree to the last bit.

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
A value is reported only where it is defined (:func:`undefined_reason`): NaN where the volume
has none (:data:`UNDEFINED_REASONS`), and never above 1, which no packing has
(:data:`OVERLAPPING`, "not a packing: overlapping spheres"); :func:`report_text` names each
definition, the box-independent ``core`` first. The formulas themselves return the raw ratio.
:mod:`taichigran.analysis.packing` wraps these in its result classes (with plots).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .arrays import as_array
from .box import Box
from .spheres import sphere_volume

#: the definitions, in the order of the module docstring
DEFINITIONS = ("centers", "surfaces", "bulk", "core")

#: why a packing fraction is NaN, by definition (the centres' box of a bed one layer deep, or of
#: a single sphere, has no volume; a bed without a bulk has no plateau)
UNDEFINED_REASONS = {
    "centers": "the centres' bounding box has no volume (the centres lie in one plane: a one-layer bed)",
    "surfaces": "the surfaces' bounding box has no volume",
    "bulk": "the solid-fraction profile has no bulk plateau (a bed too shallow)",
    "core": "no central region away from the walls, floor and free surface (a box or bed too small)",
}


#: why a packing fraction above 1 is undefined where the spheres' volume exceeds even the box of
#: their surfaces, which holds them all: they overlap (walkers, a blow-up), no packing has it
OVERLAPPING = "not a packing: overlapping spheres"
#: why one above 1 is undefined where the spheres do fit in their surfaces' box: the volume of
#: the definition is smaller than the spheres it counts (the centres' box of a bed a few layers
#: deep, a container given smaller than the bed)
EXCEEDS_ITS_VOLUME = "above 1: its volume is smaller than the spheres it counts (a bed a few layers deep?)"

#: the definitions in the order a report gives them, the box-independent one first
REPORT_ORDER = ("core", "bulk", "centers", "surfaces")
#: what each definition is, in a few words (for the run's summary and the reports)
DESCRIPTIONS = {
    "core": "box-independent: a central region 3 d from every boundary",
    "bulk": "the plateau of the z-profile",
    "centers": "the paper's: the centres' bounding box",
    "surfaces": "the surfaces' bounding box",
}


def undefined_reason(definition: str, value, surfaces=None) -> str | None:
    """Why the packing fraction ``value`` of ``definition`` is undefined, or None for a number
    to report (finite, at most 1): NaN -> :data:`UNDEFINED_REASONS`; above 1 ->
    :data:`OVERLAPPING` where ``surfaces`` (the same frame's ``surfaces`` value; None: unknown)
    is above 1 too, else :data:`EXCEEDS_ITS_VOLUME` (for ``surfaces`` itself: OVERLAPPING)."""
    value = float(value)
    if not math.isfinite(value):
        return UNDEFINED_REASONS[definition]
    if value <= 1.0:
        return None
    if definition == "surfaces" or (surfaces is not None and float(surfaces) > 1.0):
        return OVERLAPPING
    return EXCEEDS_ITS_VOLUME


def report_text(values: dict, digits: int = 4) -> str:
    """The packing fractions {definition: value} (those given, in :data:`REPORT_ORDER`), each
    named and described: "core 0.6390 (box-independent: ...), bulk ..."; an undefined one as
    "core undefined (its reason)"."""
    parts = []
    for d in REPORT_ORDER:
        if d not in values:
            continue
        why = undefined_reason(d, values[d], values.get("surfaces"))
        parts.append(f"{d} undefined ({why})" if why else f"{d} {float(values[d]):.{digits}f} ({DESCRIPTIONS[d]})")
    return ", ".join(parts)


def frames_and_radius(position, radius):
    """(positions (T,N,3) [m], radii (N,) [m], whether one frame (N,3) was given), checked."""
    pos = as_array("position", position, ndim=(2, 3), last=3)
    single = pos.ndim == 2
    if single:
        pos = pos[None]
    r = as_array("radius", radius, ndim=(0, 1))
    r = np.broadcast_to(r, pos.shape[1:2]).astype(float)
    if pos.shape[1] == 0:
        raise InputError("packing fraction of an empty set of particles")
    return pos, r, single


def _solid_over_box(solid: float, extent) -> np.ndarray:
    """solid volume / prod(extent) per frame; NaN where the box has no volume
    (:data:`UNDEFINED_REASONS`)."""
    volume = np.prod(extent, axis=1)
    return np.divide(solid, volume, out=np.full(volume.shape, np.nan), where=volume > 0)


def packing_fraction_centers(position, radius):
    """The paper's packing fraction: sum of sphere volumes over the volume of the bounding box
    of the centres. position (N,3) or (T,N,3) [m]; radius (N,) or scalar [m]. Returns a float or (T,);
    NaN where the centres' box has no volume (``UNDEFINED_REASONS["centers"]``)."""
    pos, r, single = frames_and_radius(position, radius)
    phi = _solid_over_box(sphere_volume(r).sum(), pos.max(axis=1) - pos.min(axis=1))
    return float(phi[0]) if single else phi


def packing_fraction_surfaces(position, radius):
    """Sum of sphere volumes over the volume of the bounding box of the sphere surfaces
    (min(x - r) .. max(x + r) on each axis). Same shapes as :func:`packing_fraction_centers`."""
    pos, r, single = frames_and_radius(position, radius)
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
    pos, r, _ = frames_and_radius(position, radius)
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    volume = float(np.prod(hi - lo))
    if not (np.all(hi > lo) and volume > 0):
        return float("nan")
    inside = np.all((pos[0] >= lo) & (pos[0] < hi), axis=1)
    return float(sphere_volume(r[inside]).sum() / volume)


@dataclass(frozen=True)
class Profile:
    """The z-profile of the solid fraction of one frame: ``edges`` (B+1,) [m], ``fraction`` (B,)
    (dimensionless), the slabs' cross-section ``area`` [m^2], the spheres' centre heights ``z``
    (N,) [m] and radii ``radius`` (N,) [m], and their mean ``diameter`` [m]."""

    edges: np.ndarray
    fraction: np.ndarray
    area: float
    z: np.ndarray
    radius: np.ndarray
    diameter: float

    def solid_volume_between(self, z_lo: float, z_hi: float) -> float:
        """Exact solid volume [m^3] between two heights [m]."""
        v = solid_volume_below(np.array([z_lo, z_hi]), self.z, self.radius)
        return float(v[1] - v[0])


def solid_fraction_profile(position, radius, box: Box | None = None, bin_width: float | None = None,
                           z_range=None) -> Profile:
    """The :class:`Profile` of one frame: position (N,3) [m]; radius (N,) [m]; box: the
    container (its x-y cross-section is the slab area; default the bounding box of the
    surfaces); bin_width [m] (default a tenth of the mean diameter); z_range (z0, z1) [m]
    (default from the container floor, else the lowest sphere bottom, to the highest sphere top)."""
    pos, r, single = frames_and_radius(position, radius)
    if not single:
        raise InputError("SolidFractionProfile.compute takes one frame: position of shape (N,3)")
    pos = pos[0]
    lo_s = (pos - r[:, None]).min(axis=0)
    hi_s = (pos + r[:, None]).max(axis=0)
    lo = lo_s if box is None else box.lower
    hi = hi_s if box is None else box.upper
    area = float((hi[0] - lo[0]) * (hi[1] - lo[1]))
    if not area > 0:
        raise InputError("the cross-section of the container is empty")
    if z_range is not None:
        z0, z1 = map(float, z_range)
    else:
        z0 = float(lo[2])
        z1 = float(hi_s[2])
    width = bin_width if bin_width is not None else 0.2 * float(np.mean(r))
    nbins = max(1, int(np.ceil((z1 - z0) / width - 1e-9)))
    edges = z0 + width * np.arange(nbins + 1)
    z = pos[:, 2].copy()
    r = r.copy()
    below = solid_volume_below(edges, z, r)
    fraction = np.diff(below) / (area * width)
    return Profile(edges, fraction, area, z, r, 2.0 * float(np.mean(r)))


def bulk_plateau(profile: Profile, boundary_layer: float):
    """(phi_bulk, its standard error, (z1, z2) [m]) of one profile. The bed surface is located
    where the profile, smoothed over one diameter, last exceeds half of its bulk level (the
    median of the smoothed profile over bins above half its maximum). The bulk value is the
    exact solid volume between floor + boundary_layer and surface - boundary_layer (in mean
    diameters) over that slab's volume; for a bed shallower than 2 boundary_layer + 2 d the
    central half of floor..surface is used. The error is the standard error of the solid
    fraction of the one-diameter layers inside the plateau (NaN for fewer than two)."""
    d = profile.diameter
    edges = profile.edges
    width = edges[1] - edges[0]
    phi = profile.fraction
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
        below = solid_volume_below(cuts, profile.z, profile.radius)
        layers = np.diff(below) / (profile.area * d)
        err = float(np.std(layers, ddof=1) / np.sqrt(n_layers))
    else:
        err = np.nan
    return bulk, err, (z1, z2)


def core_fraction(pos, r, box: Box | None, z_range, diameter: float, boundary_layer: float) -> float:
    """The core solid fraction of one frame (pos (N,3) [m], r (N,) [m]): the bulk's ``z_range``
    (z1, z2) [m] times the container's x-y section (the surfaces' without ``box``) less
    ``boundary_layer`` mean diameters (``diameter`` [m]) at each side wall; NaN when the range
    is undefined or less than two diameters are left across."""
    if not np.all(np.isfinite(z_range)):
        return float("nan")
    lo_xy = (pos[:, :2] - r[:, None]).min(axis=0) if box is None else np.asarray(box.lower, float)[:2]
    hi_xy = (pos[:, :2] + r[:, None]).max(axis=0) if box is None else np.asarray(box.upper, float)[:2]
    margin = boundary_layer * diameter
    lo = np.array([lo_xy[0] + margin, lo_xy[1] + margin, z_range[0]])
    hi = np.array([hi_xy[0] - margin, hi_xy[1] - margin, z_range[1]])
    if np.any(hi[:2] - lo[:2] < 2 * diameter):
        return float("nan")
    return packing_fraction_in_region(pos, r, lo, hi)


@dataclass(frozen=True)
class PackingFractions:
    """The four packing fractions of T frames, each (T,): ``centers``, ``surfaces``, ``bulk``
    (with ``bulk_error`` (T,) and ``bulk_range`` (T,2) [m]) and ``core``; ``profile``: the last
    frame's :class:`Profile`."""

    centers: np.ndarray
    surfaces: np.ndarray
    bulk: np.ndarray
    bulk_error: np.ndarray
    bulk_range: np.ndarray
    core: np.ndarray
    profile: Profile | None


def packing_fractions(position, radius, box: Box | None = None, boundary_layer: float = 3.0,
                      bin_width: float | None = None) -> PackingFractions:
    """The four definitions (module docstring) for frames: position (N,3) or (T,N,3) [m]; radius
    (N,) [m]; box: the container, a :class:`~taichigran.model.box.Box` of corners (3,) or (T,3)
    [m] (x-y cross-section and floor height for the profile); boundary_layer: the thickness, in
    mean diameters, excluded from the bulk plateau above the floor and below the bed surface,
    and from the core at each side wall (3: the wall layering and the loose surface layer decay
    within a few diameters); bin_width [m] of the profile (default a tenth of the mean diameter)."""
    pos, r, _ = frames_and_radius(position, radius)
    t = pos.shape[0]
    if box is not None and box.lower.ndim == 1:
        box = Box(np.broadcast_to(box.lower, (t, 3)), np.broadcast_to(box.upper, (t, 3)))
    centers = packing_fraction_centers(pos, r)
    surfaces = packing_fraction_surfaces(pos, r)
    bulk = np.empty(t)
    err = np.empty(t)
    core = np.empty(t)
    ranges = np.empty((t, 2))
    profile = None
    for k in range(t):
        frame_box = None if box is None else box[k]
        profile = solid_fraction_profile(pos[k], r, frame_box, bin_width)
        bulk[k], err[k], ranges[k] = bulk_plateau(profile, boundary_layer)
        core[k] = core_fraction(pos[k], r, frame_box, ranges[k], profile.diameter, boundary_layer)
    return PackingFractions(centers, surfaces, bulk, err, ranges, core, profile)
