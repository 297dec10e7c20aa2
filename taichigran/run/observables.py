"""The scalar observables a run records (``/observables`` of ``trajectory.h5``; docs/model.md
section 6: observables).

The packing fractions come from :mod:`taichigran.model.packing` (numpy only), as the analysis's
do, so that a run and a later analysis of its frames agree to the last bit:

- ``packing_fraction_centers``: solid volume / bounding box of the centres (the paper's);
- ``packing_fraction_surfaces``: the same box grown by each particle's radius;
- ``packing_fraction_bulk``: the bulk plateau of the z-profile of the solid fraction;
- ``packing_fraction_core``: a central region away from walls, floor and free surface;

plus the container offset w(t) [m] and velocity w'(t) [m/s], the translational and rotational
kinetic energies [J] and the mean coordination number (pair contacts per particle).
"""

from __future__ import annotations

from ..model.box import Box
from ..model.packing import packing_fraction_centers, packing_fraction_surfaces
from ..model.packing import packing_fractions as all_packing_fractions

__all__ = ["packing_fraction_centers", "packing_fraction_surfaces", "packing_fractions", "measure"]


def packing_fractions(position, radius, box: Box | None = None) -> dict:
    """The four packing fractions of one frame: position (N,3) [m], radius (N,) [m], the
    container ``box`` (cross-section and floor of the z-profile)."""
    pf = all_packing_fractions(position, radius, box)
    return {
        "packing_fraction_centers": float(pf.centers[0]),
        "packing_fraction_surfaces": float(pf.surfaces[0]),
        "packing_fraction_bulk": float(pf.bulk[0]),
        "packing_fraction_core": float(pf.core[0]),
    }


def measure(sim, state: dict) -> dict:
    """Every scalar observable of :data:`taichigran.io.h5md.OBSERVABLE_UNITS` for the current
    state of ``sim`` (``state`` = ``sim.get_state()`` at the same step)."""
    values = packing_fractions(state["position"], state["radius"], box_of(sim))
    ke_t, ke_r = sim.kinetic_energy()
    values.update(
        container_offset=float(state["container_offset"]),
        container_velocity=float(state["container_velocity"]),
        kinetic_energy_translational=float(ke_t),
        kinetic_energy_rotational=float(ke_r),
        coordination_number=float(sim.coordination_number()),
    )
    return values


def box_of(sim) -> Box:
    """The current container of ``sim`` (corners (3,) [m])."""
    return Box(*sim.container_bounds())
