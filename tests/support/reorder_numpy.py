"""The reorder done in numpy, row by row from the definition: the reference for the engine's
one-kernel :class:`~taichigran.engine.ordering.RowPermutation` (which must equal it bitwise)."""

import numpy as np

from taichigran.engine.state import SCALAR_FIELDS, VECTOR_FIELDS

PARTICLE_FIELDS = VECTOR_FIELDS + SCALAR_FIELDS + ("orientation", "wall_shear", "wall_sheared")


def permute_numpy(state, nlist, order: np.ndarray) -> None:
    """Move the particles of ``state`` (a ParticleState) and ``nlist`` (a NeighborList) so that
    new row k holds the particle of old row order[k], through numpy copies."""
    order = np.asarray(order, dtype=np.int64)
    for name in PARTICLE_FIELDS:
        f = getattr(state, name)
        f.from_numpy(np.ascontiguousarray(f.to_numpy()[order]))
    nlist.load(permuted_neighbors(nlist.to_numpy(), nlist.rows(nlist.mirror), order))


def permuted_neighbors(arrays: dict, mirror: np.ndarray, order: np.ndarray) -> dict:
    """The ``NeighborList.to_numpy`` arrays (with the ``mirror`` slots (N, capacity)) of the rows
    permuted by ``order`` (new row k = old row order[k]): partners renamed, each owned slot
    holding its pair's history as seen by the new owner (flipped where the owner changed), the
    partner slots zero. Rows come out unsorted; ``NeighborList.load`` sorts them."""
    n, capacity = arrays["partner"].shape
    new_row = np.empty(n, dtype=np.int64)
    new_row[order] = np.arange(n)
    partner = arrays["partner"].astype(np.int64)
    count = arrays["count"].astype(np.int64)
    shear = arrays["shear"]
    listed = np.arange(capacity)[None, :] < count[:, None]
    j = np.where(listed, partner, 0)
    i = np.arange(n)[:, None]
    owned_before = listed & (j > i)
    owned_after = listed & (new_row[j] > new_row[i])
    flipped = -shear[j, np.where(listed, mirror, 0)]  # the partner's owned slot of the pair
    history = np.where(owned_after[..., None], np.where(owned_before[..., None], shear, flipped), 0.0)
    return {
        "partner": np.where(listed, new_row[j], 0)[order].astype(np.int32),
        "shear": history[order],
        "count": count[order].astype(np.int32),
        "x_ref": arrays["x_ref"][order],
        "flags": arrays["flags"],
    }
