"""Packing fraction, four definitions, and the z-profile of the solid fraction, as analysis
classes (parameters to ``__init__``, data to ``compute``, results as properties, plots).

The formulas, and what each definition means, are in :mod:`taichigran.model.packing` (the run
records them with the same code, so that a run and a later analysis of its frames agree to the
last bit); its functions are re-exported here.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..model.packing import (
    EXCEEDS_ITS_VOLUME, OVERLAPPING, UNDEFINED_REASONS, frames_and_radius, packing_fraction_centers,
    packing_fraction_in_region, packing_fraction_surfaces, packing_fractions, report_text, solid_fraction_profile,
    solid_volume_below, undefined_reason,
)
from ..model.spheres import sphere_volume
from ._base import Compute, new_axes, result

__all__ = [
    "EXCEEDS_ITS_VOLUME", "OVERLAPPING", "UNDEFINED_REASONS", "PackingFraction", "SolidFractionProfile",
    "packing_fraction_centers", "packing_fraction_in_region", "packing_fraction_surfaces", "report_text",
    "solid_volume_below", "sphere_volume", "undefined_reason",
]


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
        return self._from_model(solid_fraction_profile(position, radius, box, self.bin_width, self.z_range))

    def _from_model(self, p):
        """This profile holding the model's :class:`~taichigran.model.packing.Profile` ``p``."""
        self._area, self._edges, self._z, self._r = p.area, p.edges, p.z, p.radius
        self._fraction, self._diameter, self._model = p.fraction, p.diameter, p
        return self._mark_computed()

    def solid_volume_between(self, z_lo: float, z_hi: float) -> float:
        """Exact solid volume [m^3] between two heights [m] (needs ``compute``)."""
        if not self._computed:
            raise InputError("call compute() first")
        return self._model.solid_volume_between(z_lo, z_hi)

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
        _, _, single = frames_and_radius(position, radius)
        pfs = packing_fractions(position, radius, box, self.boundary_layer, self.bin_width)
        self._single = single
        self._centers, self._surfaces = pfs.centers, pfs.surfaces
        self._bulk, self._bulk_error, self._ranges = pfs.bulk, pfs.bulk_error, pfs.bulk_range
        self._core_values = pfs.core
        self._profile = SolidFractionProfile(self.bin_width)._from_model(pfs.profile)
        return self._mark_computed()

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
