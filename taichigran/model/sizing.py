"""Sizes of the engine's arrays (no Taichi needed: ``taichigran info`` and ``bench`` use it)."""

import math

from ..config import Config
from .stability import diameter_range


def list_capacity(r_min: float, r_max: float, skin: float) -> int:
    """Upper bound on the partners within r_i + r_j + skin of a sphere, from the solid angle:
    two partners are at least 2 r_min apart (2 % overlap allowed) and at most
    D = r_min + r_max + skin from the centre, so they subtend at least an angle alpha there, and
    caps of half-angle alpha/2 fit at most 2 / (1 - cos(alpha/2)) times on the sphere. The
    volume bound (disjoint balls of radius r_min within reach) is used where it is tighter."""
    reach = 2.0 * r_max + skin + r_min
    volume_bound = int(math.ceil(0.75 * (reach / r_min) ** 3))
    sep = 2.0 * 0.98 * r_min
    far = r_min + r_max + skin
    near = r_min + 0.98 * r_min
    num = sep * sep - (far - near) ** 2
    bound = volume_bound
    if num > 0:
        cos_alpha = 1.0 - num / (2.0 * far * far)
        half = 0.5 * math.acos(max(-1.0, min(1.0, cos_alpha)))
        bound = min(volume_bound, int(math.floor(2.0 / (1.0 - math.cos(half)))))
    return bound + 2


def bytes_per_particle(capacity: int) -> int:
    """Bytes of the Taichi fields per particle, for ``capacity`` partner slots: the state
    (position, velocity, angular velocity, force, torque, int omega: 6 vec3; orientation;
    radius, mass, int |omega|; the two kick factors; wall shear 6 x vec3 and its mask), the
    Verlet list (partner id, mirror slot, shear vec3 and pushed torque vec3 per slot; count,
    first owned slot, reference position, cell index, cell order, touching partners), the CPU
    schedule's deferred flag and list, and the reorder's permutation and its inverse."""
    state = 8 * (6 * 3 + 4 + 3 + 2) + 8 * 6 * 3 + 4
    neighbor_list = capacity * (4 + 4 + 24 + 24) + 4 + 4 + 24 + 4 + 4 + 4
    schedule = 4 + 4
    reorder = 4 + 4
    return state + neighbor_list + schedule + reorder


def config_capacity(cfg: Config) -> int:
    """Partner slots per particle for the size distribution and skin of cfg."""
    d_lo, d_hi = diameter_range(cfg)
    return list_capacity(0.5 * d_lo, 0.5 * d_hi, cfg.skin)
