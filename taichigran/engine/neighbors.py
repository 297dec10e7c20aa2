"""Neighbour search: a cell list (counting sort) and a full Verlet list with a skin.

Each particle i keeps up to ``capacity`` partners j with |x_i - x_j| < r_i + r_j + skin, in its
own row of ``partner`` (the pair appears in both rows; ``mirror[i, k]`` is the slot of i in the
row of its k-th partner). The pair's *owner* is its particle of the lower index. One vec3 per
slot serves both ends of the pair, under two names: in the owner's slot it is the contact's
shear history s [m] (``shear_history``); in the partner's slot, the force F [N] on the owner
that the owner pushes at each force evaluation (``pushed_force``; the partner's force is -F),
next to the pushed torque vector (``pushed_torque``); the CPU workers sum most pushes on
arrival instead, in the per-particle ``arrived_force`` and ``arrived_torque``
(:mod:`taichigran.engine.forces`). The list is rebuilt when a particle has moved more than
skin/2 since the last build, relative to the container (whose motion moves the whole bed
without changing any pair distance). Rows are sorted
by partner index: the partners j < i come first, the owned ones from ``first_owned[i]`` on, and
the contacts are summed in that order whenever the list was built. A rebuild keeps the surviving
partners with their history and inserts the new ones in order, so the history survives rebuilds
and results depend neither on thread scheduling nor on when rebuilds happen. The pair criterion
is symmetric bitwise, so i lists j exactly when j lists i.

The owner rewrites the history of every owned slot at each force evaluation (zero for an open
contact), so an owned slot's history is zero exactly when its contact is open.

Layout. A row has ``capacity`` slots (the proven bound of
:func:`~taichigran.model.sizing.list_capacity`, 15 for the paper's spheres), but a dense bed
lists about 7 partners per sphere. The slot fields are therefore one-dimensional: the first
``primary`` slots of every row sit side by side, row after row, and the other slots of every row
after them (:meth:`NeighborList.slot`; :func:`primary_slots`: 8, or all of them in systems small
enough for the caches). The slots a step touches are then dense in memory, and a row's first 8
vec3 fill three cache lines, where rows of 15 slots would leave the unused slots between them
(the measurement: docs/performance.md). ``rows`` and ``load_rows`` give the slot fields as
(N, capacity) numpy rows."""

import numpy as np
import taichi as ti

from ..errors import InputError
from ..model.sizing import CACHE_RESIDENT_PARTICLES

vec3 = ti.types.vector(3, ti.f64)

#: Slots per row in the list's primary block: a dense bed of the paper's spheres lists about 7
#: partners per sphere at the default skin (at most 12), so the rows' slots that the step touches
#: sit in three cache lines per vec3 field, without the rarely used slots between them.
PRIMARY_SLOTS = 8
#: Systems smaller than this keep each row's slots in one block (primary = capacity): their
#: fields fit in the caches, and the two-block index costs a few per cent (docs/performance.md).
TWO_BLOCKS_FROM = CACHE_RESIDENT_PARTICLES


def primary_slots(n: int, capacity: int) -> int:
    """The primary block's slots per row for n particles with ``capacity`` slots per row."""
    return capacity if n < TWO_BLOCKS_FROM else min(capacity, PRIMARY_SLOTS)

#: the list's scalar counters, in the order of the ``flags`` array of its checkpoint group
#: (:meth:`NeighborList.to_numpy`): rebuild_request (1: rebuild the list before the next force
#: evaluation), overflow (1: a row was full, a partner was dropped), rebuild_count (rebuilds
#: done), rows_to_rebuild (the particles whose rows the current rebuild builds: n or 0)
FLAGS = ("rebuild_request", "overflow", "rebuild_count", "rows_to_rebuild")


@ti.data_oriented
class NeighborList:
    """Cell grid over [lo, hi] (particles outside are clamped into the border cells, which keeps
    the list exact) and the Verlet list of ``n`` particles.

    lo, hi: grid corners [m] (3,); cutoff: the largest pair cutoff 2 r_max + skin [m];
    skin [m]; capacity: partner slots per particle; primary: the slots per row in the primary
    block (:meth:`slot`).
    """

    def __init__(self, n: int, lo, hi, cutoff: float, skin: float, capacity: int, primary: int = PRIMARY_SLOTS):
        self.n = int(n)
        self.capacity = int(capacity)
        self.skin = float(skin)
        lo = np.asarray(lo, dtype=np.float64)
        hi = np.asarray(hi, dtype=np.float64)
        dims = np.maximum(1, np.floor((hi - lo) / cutoff)).astype(int)
        self.dims = tuple(int(d) for d in dims)
        self.n_cells = int(np.prod(dims))
        self.lo = tuple(float(v) for v in lo)
        self.cell_size = tuple(float(v) for v in (hi - lo) / dims)

        # the slots' physical layout (see slot()): the first `primary` slots of every row side by
        # side, then the rest of every row
        self.primary = max(1, min(self.capacity, int(primary)))
        self.overflow_width = self.capacity - self.primary
        fb = ti.FieldsBuilder()
        self.partner = ti.field(ti.i32)
        self.mirror = ti.field(ti.i32)
        self.shear_history = ti.Vector.field(3, ti.f64)  # [m], in the owner's slots (j > i)
        self.pushed_force = self.shear_history  # [N], in the partner's slots (j < i): the same field
        self.pushed_torque = ti.Vector.field(3, ti.f64)
        slots = self.n * self.capacity
        fb.dense(ti.i, slots).place(self.partner)  # read for every owned pair
        fb.dense(ti.i, slots).place(self.mirror)  # read for the pushes to the slots
        fb.dense(ti.i, slots).place(self.shear_history)
        fb.dense(ti.i, slots).place(self.pushed_torque)
        # in the owner's slots: 1 where the contact slid at its last evaluation, the Coulomb test's
        # branch hint (contacts.hooke_history): it decides the speed only, never a result, so
        # rebuilds, reorders and checkpoints leave it as it is
        self.slid = ti.field(ti.u8)
        fb.dense(ti.i, slots).place(self.slid)
        # the pushes summed on arrival (CPU schedule): S_F [N], S_tau [N m] (forces.pushed_pair_forces)
        self.arrived_force = ti.Vector.field(3, ti.f64)
        self.arrived_torque = ti.Vector.field(3, ti.f64)
        fb.dense(ti.i, self.n).place(self.arrived_force)
        fb.dense(ti.i, self.n).place(self.arrived_torque)
        self.count = ti.field(ti.i32)
        self.first_owned = ti.field(ti.i32)
        self.x_ref = ti.Vector.field(3, ti.f64)
        fb.dense(ti.i, self.n).place(self.count, self.first_owned, self.x_ref)
        self.cell_of = ti.field(ti.i32)
        self.cell_particles = ti.field(ti.i32)
        self.touching = ti.field(ti.i32)  # partners in contact at the last rebuild (a work estimate)
        fb.dense(ti.i, self.n).place(self.cell_of, self.cell_particles, self.touching)
        self.cell_start = ti.field(ti.i32)
        self.cell_fill = ti.field(ti.i32)
        fb.dense(ti.i, self.n_cells + 1).place(self.cell_start, self.cell_fill)
        self.rebuild_request, self.overflow, self.rebuild_count, self.rows_to_rebuild = (ti.field(ti.i32) for _ in FLAGS)
        fb.place(*self.flags())  # (:data:`FLAGS`) side by side
        self.ref_offset = ti.Vector.field(3, ti.f64)  # the container's displacement [m] at the last build
        fb.dense(ti.i, 1).place(self.ref_offset)
        self._tree = fb.finalize()
        self.request_rebuild()

    # ---- Python side ---------------------------------------------------------------------
    def flags(self) -> tuple:
        """The scalar fields of :data:`FLAGS`, in that order."""
        return tuple(getattr(self, name) for name in FLAGS)

    def request_rebuild(self) -> None:
        self.rebuild_request[None] = 1

    @property
    def rebuild_requested(self) -> bool:
        return bool(self.rebuild_request[None])

    @property
    def overflowed(self) -> bool:
        return bool(self.overflow[None])

    @property
    def rebuilds(self) -> int:
        return int(self.rebuild_count[None])

    def clear_history(self) -> None:
        self.shear_history.fill(0.0)
        self.pushed_torque.fill(0.0)
        self.arrived_force.fill(0.0)
        self.arrived_torque.fill(0.0)
        self.count.fill(0)
        self.request_rebuild()

    def slot_indices(self) -> np.ndarray:
        """(N, capacity) int64: the index in the slot fields of each row's slots (:meth:`slot`)."""
        i = np.arange(self.n, dtype=np.int64)[:, None]
        k = np.arange(self.capacity, dtype=np.int64)[None, :]
        return np.where(k < self.primary, i * self.primary + k,
                        self.n * self.primary + i * self.overflow_width + (k - self.primary))

    def rows(self, field) -> np.ndarray:
        """A slot field (partner, mirror, shear_history, pushed_force or pushed_torque) as
        (N, capacity[, 3]) numpy rows."""
        return field.to_numpy()[self.slot_indices()]

    def load_rows(self, field, rows) -> None:
        """Fill a slot field from (N, capacity[, 3]) rows."""
        flat = np.empty((self.n * self.capacity,) + np.shape(rows)[2:], dtype=np.asarray(rows).dtype)
        flat[self.slot_indices()] = rows
        field.from_numpy(flat)

    def to_numpy(self) -> dict:
        """The list as numpy arrays (the checkpoint's ``neighbors/`` group): partner (N, capacity),
        shear (N, capacity, 3): the slots' vec3 (shear history or pushed force), count, x_ref, flags."""
        return {
            "partner": self.rows(self.partner),
            "shear": self.rows(self.shear_history),
            "count": self.count.to_numpy(),
            "x_ref": self.x_ref.to_numpy(),
            "flags": np.array([f[None] for f in self.flags()], dtype=np.int32),
        }

    def load(self, arrays: dict) -> None:
        """Restore :meth:`to_numpy` arrays (rows are put in partner order, as a rebuild leaves them)."""
        arrays = dict(arrays)
        partner = np.array(arrays["partner"], dtype=np.int32)
        shear = np.array(arrays["shear"], dtype=np.float64)
        count = np.asarray(arrays["count"], dtype=np.int32)
        slots = np.arange(self.capacity)[None, :]
        key = np.where(slots < count[:, None], partner, np.iinfo(np.int32).max)
        order = np.argsort(key, axis=1, kind="stable")
        arrays["partner"] = np.take_along_axis(partner, order, axis=1)
        arrays["shear"] = np.take_along_axis(shear, order[:, :, None], axis=1)
        ids = np.arange(self.n)[:, None]
        owned = (arrays["partner"] > ids) & (slots < count[:, None])
        first = np.where(owned.any(axis=1), owned.argmax(axis=1), count)
        self.first_owned.from_numpy(first.astype(np.int32))
        self.load_rows(self.partner, arrays["partner"].astype(np.int32))
        self.load_rows(self.shear_history, arrays["shear"].astype(np.float64))
        for name, f in {"count": self.count, "x_ref": self.x_ref}.items():
            f.from_numpy(np.ascontiguousarray(arrays[name], dtype=np.float64 if name == "x_ref" else np.int32))
        for f, value in zip(self.flags(), np.asarray(arrays["flags"], dtype=np.int32)):
            f[None] = int(value)
        self._find_all_mirrors()
        self.request_rebuild()  # fresh reference positions and container offset (results do not change)

    def repack_rows(self, arrays: dict, position, radius) -> dict:
        """:meth:`to_numpy` arrays written with another skin (or list capacity), fitted to this
        list: the partners within this list's cutoff r_i + r_j + skin keep their slots' history,
        in order, the others (never touching, so with no history) are dropped; loading them
        requests a rebuild. Results do not depend on which non-touching pairs are listed, so the
        continuation stays bitwise the same. position (N,3) [m], radius (N,) [m]."""
        partner = np.asarray(arrays["partner"], dtype=np.int64)
        shear = np.asarray(arrays["shear"], dtype=np.float64)
        count = np.asarray(arrays["count"], dtype=np.int64)
        if partner.ndim != 2 or partner.shape[0] != self.n or shear.shape[:2] != partner.shape:
            raise InputError("checkpoint neighbour lists do not match this configuration (particle count differs)")
        slots = np.arange(partner.shape[1])[None, :]
        listed = slots < count[:, None]
        j = np.where(listed, partner, 0)
        d = position[:, None, :] - position[j]
        cut = radius[:, None] + radius[j] + self.skin
        keep = listed & ((d * d).sum(axis=2) < cut * cut)
        new_count = keep.sum(axis=1)
        if new_count.max(initial=0) > self.capacity:
            raise InputError("checkpoint neighbour lists do not fit this configuration's list capacity")
        order = np.argsort(~keep, axis=1, kind="stable")[:, : self.capacity]
        out = dict(arrays)
        out["partner"] = np.take_along_axis(partner, order, axis=1)
        out["shear"] = np.take_along_axis(shear, order[:, :, None], axis=1)
        width = out["partner"].shape[1]
        if width < self.capacity:  # a narrower checkpoint: pad with empty slots
            pad = self.capacity - width
            out["partner"] = np.pad(out["partner"], ((0, 0), (0, pad)))
            out["shear"] = np.pad(out["shear"], ((0, 0), (0, pad), (0, 0)))
        out["count"] = new_count
        return out

    def destroy(self) -> None:
        if self._tree is not None:
            self._tree.destroy()
            self._tree = None

    # ---- Taichi side -----------------------------------------------------------------------
    @ti.func
    def slot(self, i, k):
        """The index in the slot fields (partner, mirror, shear_history, pushed_force,
        pushed_torque) of slot k of row i: the first ``primary`` slots of all rows come first, row
        after row, then the other slots of all rows, so that the slots a step touches are dense."""
        index = i * self.primary + k
        if ti.static(self.overflow_width > 0):
            index = ti.select(k < self.primary, index,
                              self.n * self.primary + i * self.overflow_width + (k - self.primary))
        return index

    @ti.func
    def moved_too_far(self, state: ti.template(), i, displacement):
        """1 when particle i moved more than skin/2 since the last build, relative to the container
        (displacement: the container's now, vec3 [m]), else 0: then the list must be rebuilt. Any
        displacement u common to all particles may be subtracted: |dx_i - u| < skin/2 for every i
        gives |dx_i - dx_j| < skin for every pair, so no pair left out of the list can touch."""
        d = state.position[i] - self.x_ref[i]
        d -= displacement - self.ref_offset[0]
        return ti.select(d.dot(d) > 0.25 * self.skin * self.skin, 1, 0)

    @ti.func
    def find_mirrors(self, i):
        """mirror[i, k] = the slot of i in the row of partner[i, k] (all rows must be built)."""
        for k in range(self.count[i]):
            j = self.partner[self.slot(i, k)]
            m = 0
            for q in range(self.count[j]):
                if self.partner[self.slot(j, q)] == i:
                    m = q
                    break
            self.mirror[self.slot(i, k)] = m

    @ti.kernel
    def _find_all_mirrors(self):
        for i in range(self.n):
            self.find_mirrors(i)

    @ti.func
    def cell_coords(self, x):
        c = ti.Vector([0, 0, 0])
        for a in ti.static(range(3)):
            k = ti.cast(ti.floor((x[a] - self.lo[a]) / self.cell_size[a]), ti.i32)
            c[a] = ti.max(0, ti.min(self.dims[a] - 1, k))
        return c

    @ti.func
    def cell_index(self, c):
        return (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]

    @ti.func
    def bin_particles(self, state: ti.template()):
        """Counting sort of the particles into cells, in index order (call from a serial scope)."""
        for c in range(self.n_cells):
            self.cell_fill[c] = 0
        for i in range(self.n):
            c = self.cell_index(self.cell_coords(state.position[i]))
            self.cell_of[i] = c
            self.cell_fill[c] = self.cell_fill[c] + 1
        total = 0
        for c in range(self.n_cells):
            self.cell_start[c] = total
            total += self.cell_fill[c]
            self.cell_fill[c] = 0
        self.cell_start[self.n_cells] = total
        for i in range(self.n):
            c = self.cell_of[i]
            self.cell_particles[self.cell_start[c] + self.cell_fill[c]] = i
            self.cell_fill[c] = self.cell_fill[c] + 1

    @ti.func
    def within_cutoff(self, state: ti.template(), i, j):
        d = state.position[i] - state.position[j]
        cut = state.radius[i] + state.radius[j] + self.skin
        return d.dot(d) < cut * cut

    @ti.func
    def rebuild_particle(self, state: ti.template(), i):
        """Rebuild row i, sorted by partner index: keep the surviving partners (with their
        history), insert the new ones in order; then the masks and first_owned[i]."""
        kept = 0
        for k in range(self.count[i]):
            j = self.partner[self.slot(i, k)]
            if self.within_cutoff(state, i, j):
                self.partner[self.slot(i, kept)] = j
                self.shear_history[self.slot(i, kept)] = self.shear_history[self.slot(i, k)]
                kept += 1
        filled = kept
        c0 = self.cell_coords(state.position[i])
        for dz in range(-1, 2):
            for dy in range(-1, 2):
                for dx in range(-1, 2):
                    c = c0 + ti.Vector([dx, dy, dz])
                    inside = 1
                    for a in ti.static(range(3)):
                        if c[a] < 0 or c[a] >= self.dims[a]:
                            inside = 0
                    if inside:
                        cell = self.cell_index(c)
                        for p in range(self.cell_start[cell], self.cell_start[cell + 1]):
                            j = self.cell_particles[p]
                            if j != i and self.within_cutoff(state, i, j):
                                filled += self._insert_partner(i, j, filled)
        self.count[i] = filled
        self._finish_row(state, i)

    @ti.func
    def _insert_partner(self, i, j, filled):
        """Insert j into the sorted row i of `filled` partners unless it is there (it survived).
        Returns 1 if it was inserted; sets ``overflow`` if the row was full."""
        pos = 0
        while pos < filled and self.partner[self.slot(i, pos)] < j:
            pos += 1
        inserted = 0
        if pos == filled or self.partner[self.slot(i, pos)] != j:
            if filled < self.capacity:
                q = filled
                while q > pos:
                    self.partner[self.slot(i, q)] = self.partner[self.slot(i, q - 1)]
                    self.shear_history[self.slot(i, q)] = self.shear_history[self.slot(i, q - 1)]
                    q -= 1
                self.partner[self.slot(i, pos)] = j
                self.shear_history[self.slot(i, pos)] = vec3(0.0)
                inserted = 1
            else:
                self.overflow[None] = 1
        return inserted

    @ti.func
    def _finish_row(self, state: ti.template(), i):
        """first_owned[i], x_ref and the touching count."""
        first = self.count[i]
        touching = 0
        for k in range(self.count[i]):
            j = self.partner[self.slot(i, k)]
            if j > i:
                first = ti.min(first, k)
            d = state.position[i] - state.position[j]
            rs = state.radius[i] + state.radius[j]
            if d.dot(d) < rs * rs:
                touching += 1
        self.first_owned[i] = first
        self.touching[i] = touching
        self.x_ref[i] = state.position[i]
