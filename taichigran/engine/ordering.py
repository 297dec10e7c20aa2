"""The engine's internal particle order: rows of the fields are kept in spatial order.

The CPU workers own contiguous index ranges and every contact reads its partner's row, so the
step is fastest when particles near each other in space are near each other in index: then a
worker's slice is a compact slab of the bed and a particle's partners sit in nearby cache lines.
The engine therefore keeps its rows in (z, y, x) cell order (:func:`engine_order`), whatever
order the user's particles come in, and tracks which particle (its *id*, the row of
``Simulation.get_state()``) sits in which row: :class:`ParticleOrder` (``ids[row]`` is the id
of the particle in that row, ``rows[id]`` its row).

When (a :class:`ReorderPolicy`). A state set with ``set_state`` (or a checkpoint written before
the order existed) is put in order at once. While the simulation runs, particles move and the
order decays; it is checked only at multiples of ``check_steps`` on the step counter
(``Simulation.step`` splits its calls there, in Python), by the mean index distance of the
touching pairs (:meth:`Locality.touching_spread`, an integer sum: exact for any thread count).
The first check after a reorder records that spread as the reference; a later check that finds
it grown by more than the factor ``decay`` reorders. The schedule thus depends only on the state
and the step count: not on threads, on the split of step calls, on the skin or on the wall
clock, and the checkpoint stores the order and the reference. Below ``min_particles`` the
engine keeps the rows as they are (its particle data fit in the caches: the order does not
pay, see docs/performance.md).

What moves. A reorder (:class:`RowPermutation`, one kernel) moves every per-particle field of
:class:`~taichigran.engine.state.ParticleState` (kinematics, forces, orientation
and rotation integrals, wall histories and their masks) and the Verlet list: rows move with
their particle, partner indices are renamed, and a pair whose owner (the lower index) changes
hands its shear history to the new owner's slot with the sign flipped (the history of the pair
seen from the other sphere is -s); the rows are sorted by partner and their mirror slots found, as
``NeighborList.load`` leaves them. The list is then rebuilt before the next force evaluation.
The next step computes the same physics; its sums run in another order, so results differ at
round-off (never more: a test compares runs with and without reordering).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import taichi as ti

from ..model.insertion import spatial_order
from ..model.sizing import CACHE_RESIDENT_PARTICLES
from .state import SCALAR_FIELDS, VECTOR_FIELDS

ORDER_CELL_DIAMETERS = 1.0  # edge of the ordering cells, in largest particle diameters

vec3 = ti.types.vector(3, ti.f64)


@dataclass(frozen=True)
class ReorderPolicy:
    """When the engine reorders (module docstring): ``check_steps``, the step counts (multiples of
    it) at which the order is checked; ``decay``, the growth of the touching pairs' mean index
    distance that triggers a reorder; ``min_particles``, the smallest system that is reordered."""

    check_steps: int = 1000
    decay: float = 1.5
    min_particles: int = CACHE_RESIDENT_PARTICLES

    def applies(self, n: int) -> bool:
        return n >= self.min_particles


def engine_order(position: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """The rows in the engine's order: indices into position (N,3) [m] / radius (N,) [m] sorted
    by (z, y, x) cell of edge ORDER_CELL_DIAMETERS largest diameters, ties in index order."""
    return spatial_order(position, ORDER_CELL_DIAMETERS * 2.0 * float(np.max(radius)))


class ParticleOrder:
    """Which particle sits in which row: ``ids`` (N,) int64, the id of the particle in each row;
    ``rows`` (N,), its inverse (the row of each id); ``reference_spread``: the touching pairs'
    mean index distance at the first check after the last reorder (-1: not measured yet);
    ``reorders``: the reorders of a running simulation so far."""

    def __init__(self, n: int):
        self.set_ids(np.arange(n, dtype=np.int64))
        self.reorders = 0  # reorders while running (not counting those of set_state)

    def set_ids(self, ids, reference_spread: float = -1.0) -> None:
        self.ids = np.asarray(ids, dtype=np.int64).copy()
        self.rows = np.empty_like(self.ids)
        self.rows[self.ids] = np.arange(len(self.ids))
        self.reference_spread = float(reference_spread)

    def to_ids(self, rows_array: np.ndarray) -> np.ndarray:
        """An array in row order (first axis), put in id order."""
        return rows_array[self.rows]

    def to_rows(self, id_array: np.ndarray) -> np.ndarray:
        """An array in id order (first axis), put in row order."""
        return id_array[self.ids]

    def moved(self, order: np.ndarray) -> None:
        """The rows were permuted: new row k holds what row order[k] held."""
        self.set_ids(self.ids[order])
        self.reorders += 1


@ti.data_oriented
class RowPermutation:
    """The reorder of ``state`` (a ParticleState) and ``nlist`` (a NeighborList), in one kernel
    (module docstring): new row a holds the particle of old row ``order[a]``.

    Fields: ``order`` (N,) i32 and its inverse ``new_row``. Every value is moved through a
    scratch that the step does not need between two force evaluations: the pushed torques
    (``nlist.pushed_torque``, a vec3 per slot of the N rows, written before they are read), so a
    reorder adds only these two integers per particle."""

    def __init__(self, state, nlist):
        self.state = state
        self.nlist = nlist
        self.n = n = state.n
        assert nlist.capacity >= state.wall_shear.shape[1], "the scratch row holds a particle's wall histories"
        self.order = ti.field(ti.i32, shape=n)
        self.new_row = ti.field(ti.i32, shape=n)
        self.scratch = nlist.pushed_torque
        self.vectors = tuple(getattr(state, name) for name in VECTOR_FIELDS + ("orientation",)) + (nlist.x_ref,)
        self.scalars = tuple(getattr(state, name) for name in SCALAR_FIELDS + ("wall_sheared",)) + (nlist.count,)

    def apply(self, order: np.ndarray) -> None:
        """Permute the rows (order (N,) ints, a permutation of 0..N-1); requests a list rebuild."""
        self.order.from_numpy(np.asarray(order, dtype=np.int32))
        self._permute()
        self.nlist.request_rebuild()

    @ti.kernel
    def _permute(self):
        nl = self.nlist
        for a in range(self.n):
            self.new_row[self.order[a]] = a
        # the list, in the old rows: each listed slot's history as its new owner sees it (the
        # pair's history seen from the other sphere is -s) to the scratch, the partner renamed
        # into its mirror slot (each slot reads only its own mirror: no race)
        for i, k in ti.ndrange(self.n, nl.capacity):
            history = vec3(0.0)
            renamed = 0
            if k < nl.count[i]:
                j = nl.partner[nl.slot(i, k)]
                renamed = self.new_row[j]
                if renamed > self.new_row[i]:
                    history = nl.shear_history[nl.slot(i, k)]
                    if j < i:
                        history = -nl.shear_history[nl.slot(j, nl.mirror[nl.slot(i, k)])]
            self.scratch[nl.slot(i, k)] = history
            nl.mirror[nl.slot(i, k)] = renamed
        for a, k in ti.ndrange(self.n, nl.capacity):
            nl.partner[nl.slot(a, k)] = nl.mirror[nl.slot(self.order[a], k)]
            nl.shear_history[nl.slot(a, k)] = self.scratch[nl.slot(self.order[a], k)]
        # the per-particle fields, one at a time through the scratch
        for f in ti.static(self.vectors):
            for i in range(self.n):
                for c in ti.static(range(f.n)):
                    self.scratch[nl.slot(i, c // 3)][c % 3] = f[i][c]
            for a in range(self.n):
                for c in ti.static(range(f.n)):
                    f[a][c] = self.scratch[nl.slot(self.order[a], c // 3)][c % 3]
        for f in ti.static(self.scalars):
            for i in range(self.n):
                self.scratch[nl.slot(i, 0)][0] = ti.cast(f[i], ti.f64)
            for a in range(self.n):
                f[a] = ti.cast(self.scratch[nl.slot(self.order[a], 0)][0], f.dtype)
        for i, w in self.state.wall_shear:
            self.scratch[nl.slot(i, w)] = self.state.wall_shear[i, w]
        for a, w in self.state.wall_shear:
            self.state.wall_shear[a, w] = self.scratch[nl.slot(self.order[a], w)]
        # each row sorted by partner (as a rebuild leaves it), empty slots zero, then the mirrors
        for a in range(self.n):
            count = nl.count[a]
            for k in range(1, count):
                j = nl.partner[nl.slot(a, k)]
                s = nl.shear_history[nl.slot(a, k)]
                q = k
                while q > 0 and nl.partner[nl.slot(a, q - 1)] > j:
                    nl.partner[nl.slot(a, q)] = nl.partner[nl.slot(a, q - 1)]
                    nl.shear_history[nl.slot(a, q)] = nl.shear_history[nl.slot(a, q - 1)]
                    q -= 1
                nl.partner[nl.slot(a, q)] = j
                nl.shear_history[nl.slot(a, q)] = s
            first = count
            for k in range(nl.capacity):
                if k >= count:
                    nl.partner[nl.slot(a, k)] = 0
                    nl.shear_history[nl.slot(a, k)] = vec3(0.0)
                elif nl.partner[nl.slot(a, k)] > a:
                    first = ti.min(first, k)
            nl.first_owned[a] = first
        for a in range(self.n):
            nl.find_mirrors(a)


@ti.data_oriented
class Locality:
    """How far apart in index the touching pairs of ``nlist`` (a NeighborList) over ``state``
    sit: the measure of the order's decay."""

    def __init__(self, state, nlist):
        self.state = state
        self.nlist = nlist
        self.n = nlist.n
        self.sums = ti.field(ti.i64, shape=2)  # sum of (j - i) over touching pairs i < j, their number

    def touching_spread(self) -> float:
        """Mean j - i over the touching pairs i < j (r < r_i + r_j) of the list (0 without any);
        the list must be valid for the current positions (as it is between step calls)."""
        self._sum()
        pairs = int(self.sums[1])
        return int(self.sums[0]) / pairs if pairs else 0.0

    @ti.kernel
    def _sum(self):
        self.sums[0] = 0
        self.sums[1] = 0
        for i in range(self.n):
            spread = ti.cast(0, ti.i64)
            pairs = ti.cast(0, ti.i64)
            for k in range(self.nlist.first_owned[i], self.nlist.count[i]):
                j = self.nlist.partner[self.nlist.slot(i, k)]
                d = self.state.position[i] - self.state.position[j]
                rs = self.state.radius[i] + self.state.radius[j]
                if d.dot(d) < rs * rs:
                    spread += j - i
                    pairs += 1
            ti.atomic_add(self.sums[0], spread)
            ti.atomic_add(self.sums[1], pairs)
