"""Sizes of the engine's arrays (no Taichi needed: ``taichigran info`` and ``bench`` use it)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ..errors import InputError
from .stability import diameter_range

if TYPE_CHECKING:  # model/ is below config/: the type only, for the reader
    from ..config import Config


#: Systems below this many particles keep their fields in the caches of a small machine: the
#: engine neither reorders their rows nor splits its list slots in two blocks (docs/performance.md).
CACHE_RESIDENT_PARTICLES = 4096

#: Taichi indexes a field with int32: the most entries one field may have (the neighbour list's
#: N x capacity partner slots, the cells of the neighbour grid).
MAX_FIELD_ENTRIES = 2**31 - 1

#: Proven solutions of the Tammes problem: N points on a sphere cannot all be more than
#: TAMMES_ANGLE[N] degrees apart (Fejes Toth 1943 for N <= 12; Robinson 1961 for N = 24; Musin
#: and Tarasov 2012 and 2015 for N = 13, 14). The optimal angle does not grow with N, so more
#: than N points cannot be either.
TAMMES_ANGLE = {4: 109.4712206, 5: 90.0, 6: 90.0, 7: 77.8695421, 8: 74.8584922, 9: 70.5287794, 10: 66.1468220,
                11: 63.4349488, 12: 63.4349488, 13: 57.1367031, 14: 55.6705700, 24: 43.6907671}


def list_capacity(r_min: float, r_max: float, skin: float) -> int:
    """Upper bound on the partners within r_i + r_j + skin of a sphere, plus two spare slots.

    Two partners are at least 2 r_min apart (2 % overlap allowed) and at most
    D = r_min + r_max + skin from the centre, so seen from it they are at least an angle alpha
    apart. Their directions are then a spherical code of minimal angle alpha: fewer than N of
    them where alpha exceeds the proven Tammes angle of N points (:data:`TAMMES_ANGLE`), and at
    most 2 / (1 - cos(alpha/2)) by the area of the caps of half-angle alpha/2. The volume
    bound (disjoint balls of radius r_min within reach) is used where it is tighter. For the
    paper's spheres at a skin of 0.03 d, alpha = 56.8 degrees: at most 13 partners."""
    reach = 2.0 * r_max + skin + r_min
    ratio = reach / r_min
    volume_bound = int(math.ceil(min(0.75 * ratio * ratio * ratio, 2.0**62)))  # 2^62: beyond any field
    sep = 2.0 * 0.98 * r_min
    far = r_min + r_max + skin
    near = r_min + 0.98 * r_min
    num = sep * sep - (far - near) * (far - near)
    bound = volume_bound
    if num > 0:
        cos_alpha = 1.0 - num / (2.0 * far * far)
        alpha = math.acos(max(-1.0, min(1.0, cos_alpha)))
        bound = min(volume_bound, int(math.floor(2.0 / (1.0 - math.cos(0.5 * alpha)))))
        impossible = [n for n, angle in TAMMES_ANGLE.items() if math.degrees(alpha) > angle]
        if impossible:
            bound = min(bound, min(impossible) - 1)
    return bound + 2


def bytes_per_particle(capacity: int) -> int:
    """Bytes of the Taichi fields per particle, for ``capacity`` partner slots: the state
    (position, velocity, angular velocity, force, torque, int omega: 6 vec3; orientation;
    radius, mass, int |omega|; wall shear 6 x vec3 and its mask), the
    Verlet list (partner id, mirror slot, shear vec3, pushed torque vec3 and the sliding hint
    byte per slot; the two
    vec3 sums of the pushes that arrived; count, first owned slot, reference position, cell
    index, cell order, touching partners), the CPU schedule's deferred flag and list, and the
    reorder's permutation and its inverse."""
    state = 8 * (6 * 3 + 4 + 3) + 8 * 6 * 3 + 4
    neighbor_list = capacity * (4 + 4 + 24 + 24 + 1) + 24 + 24 + 4 + 4 + 24 + 4 + 4 + 4
    schedule = 4 + 4
    reorder = 4 + 4
    return state + neighbor_list + schedule + reorder


def config_capacity(cfg: Config) -> int:
    """Partner slots per particle for the size distribution and skin of cfg."""
    d_lo, d_hi = diameter_range(cfg)
    return list_capacity(0.5 * d_lo, 0.5 * d_hi, cfg.skin)


def cell_grid(box, lid_height: float, axis: int, peak: float, cutoff: float) -> tuple[tuple, tuple, tuple]:
    """(lo, hi, dims) of the neighbour grid: corners [m] and cells per axis. The grid covers the
    box (up to the higher of box.size[2] and the lid) and, along the shaking ``axis``, the walls'
    reach: ``peak`` [m] (the motion's largest offset) twice over plus ``cutoff`` [m] (2 r_max +
    skin) past both walls; cells are at least ``cutoff`` wide. Cells are counted in floats, so
    a grid too large for any field gives a large count (:func:`check_cell_grid`), never an
    overflow."""
    margins = [0.0, 0.0, 0.0]
    margins[axis] = 2 * peak + cutoff
    lo = tuple(0.0 - m for m in margins)
    top = max(lid_height, float(box[2]))
    hi = (float(box[0]) + margins[0], float(box[1]) + margins[1], top + margins[2])
    dims = tuple(max(1, int(math.floor(min((h - l) / cutoff, 2.0**62)))) for l, h in zip(lo, hi))
    return lo, hi, dims


def check_cell_grid(dims, cutoff: float, peak: float, box) -> None:
    """InputError naming box.size or shaking.amplitude (the larger part of the grid) when the
    grid of ``dims`` cells has more than :data:`MAX_FIELD_ENTRIES`."""
    cells = math.prod(dims)
    if cells <= MAX_FIELD_ENTRIES:
        return
    if 2 * peak > max(box):
        what = f"shaking.amplitude: the container's reach {peak:.3g} m"
    else:
        what = f"box.size = {list(box)} m"
    raise InputError(f"{what} needs a neighbour grid of {cells:.3g} cells of {cutoff:.3g} m (2 r_max + skin), beyond "
                     f"the {MAX_FIELD_ENTRIES} entries of a Taichi field (int32 indices)")


def check_list_slots(n: int, capacity: int) -> None:
    """InputError naming particles.count (and neighbor.skin where the capacity is large) when the
    neighbour list's N x capacity slots exceed :data:`MAX_FIELD_ENTRIES`."""
    if n * capacity > MAX_FIELD_ENTRIES:
        raise InputError(f"particles.count = {n} with {capacity} partner slots per sphere (set by the diameters and "
                         f"neighbor.skin) needs {n * capacity:.3g} neighbour-list slots, beyond the "
                         f"{MAX_FIELD_ENTRIES} entries of a Taichi field (int32 indices)")
