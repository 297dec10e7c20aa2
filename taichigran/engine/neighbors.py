"""Neighbour search: a cell list (counting sort) and a full Verlet list with a skin.

Each particle i keeps up to ``capacity`` partners j with |x_i - x_j| < r_i + r_j + skin, in
its own row of ``partner`` (the pair appears in both rows), together with the contact's shear
history in ``shear``. The list is rebuilt when a particle has moved more than skin/2 since the
last build. A rebuild keeps the surviving partners in their slots, with their history, and
appends the new ones in cell order: history survives rebuilds, and every step of the build is
in a fixed order (serial binning, a per-particle scan), so results never depend on thread
scheduling. The pair criterion is symmetric bitwise, so i lists j exactly when j lists i.

``sheared[i]`` has bit k set where ``shear[i, k]`` may be nonzero (a clear bit means it is zero;
slots from 32 on have no bit): the force loop reads histories only there. A rebuild recomputes
the bits from the histories; code that writes nonzero histories from outside should request one.
"""

import numpy as np
import taichi as ti

from .sizing import list_capacity  # noqa: F401  (re-exported)

vec3 = ti.types.vector(3, ti.f64)


@ti.data_oriented
class NeighborList:
    """Cell grid over [lo, hi] (particles outside are clamped into the border cells, which keeps
    the list exact) and the Verlet list of ``n`` particles.

    lo, hi: grid corners [m] (3,); cutoff: the largest pair cutoff 2 r_max + skin [m];
    skin [m]; capacity: partner slots per particle.
    """

    def __init__(self, n: int, lo, hi, cutoff: float, skin: float, capacity: int):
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

        fb = ti.FieldsBuilder()
        self.partner = ti.field(ti.i32)
        self.shear = ti.Vector.field(3, ti.f64)
        fb.dense(ti.ij, (self.n, self.capacity)).place(self.partner)
        fb.dense(ti.ij, (self.n, self.capacity)).place(self.shear)
        self.count = ti.field(ti.i32)
        self.sheared = ti.field(ti.i32)
        self.x_ref = ti.Vector.field(3, ti.f64)
        fb.dense(ti.i, self.n).place(self.count, self.sheared, self.x_ref)
        self.cell_of = ti.field(ti.i32)
        self.cell_particles = ti.field(ti.i32)
        self.touching = ti.field(ti.i32)  # partners in contact at the last rebuild (a work estimate)
        fb.dense(ti.i, self.n).place(self.cell_of, self.cell_particles, self.touching)
        self.cell_start = ti.field(ti.i32)
        self.cell_fill = ti.field(ti.i32)
        fb.dense(ti.i, self.n_cells + 1).place(self.cell_start, self.cell_fill)
        # flags: [0] rebuild requested, [1] overflow seen, [2] rebuilds done, [3] particles to rebuild
        self.flags = ti.field(ti.i32)
        fb.dense(ti.i, 4).place(self.flags)
        self._tree = fb.finalize()
        self.request_rebuild()

    # ---- Python side ---------------------------------------------------------------------
    def request_rebuild(self) -> None:
        self.flags[0] = 1

    @property
    def overflowed(self) -> bool:
        return bool(self.flags[1])

    @property
    def rebuilds(self) -> int:
        return int(self.flags[2])

    def clear_history(self) -> None:
        self.shear.fill(0.0)
        self.sheared.fill(0)
        self.count.fill(0)
        self.request_rebuild()

    def to_numpy(self) -> dict:
        return {
            "partner": self.partner.to_numpy(),
            "shear": self.shear.to_numpy(),
            "count": self.count.to_numpy(),
            "x_ref": self.x_ref.to_numpy(),
            "flags": self.flags.to_numpy(),
        }

    def load(self, arrays: dict) -> None:
        for name in ("partner", "shear", "count", "x_ref", "flags"):
            dtype = np.int32 if name in ("partner", "count", "flags") else np.float64
            getattr(self, name).from_numpy(np.ascontiguousarray(arrays[name], dtype=dtype))
        self.sheared.fill(-1)  # every slot may hold a history until the next rebuild

    def destroy(self) -> None:
        if self._tree is not None:
            self._tree.destroy()
            self._tree = None

    # ---- Taichi side -----------------------------------------------------------------------
    @ti.func
    def mark_if_moved(self, state: ti.template(), i):
        """Request a rebuild when particle i moved more than skin/2 since the last build."""
        d = state.position[i] - self.x_ref[i]
        if d.dot(d) > 0.25 * self.skin * self.skin:
            self.flags[0] = 1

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
        """Rebuild row i: keep surviving partners (and their history), append new ones."""
        kept = 0
        sheared = 0
        for k in range(self.count[i]):
            j = self.partner[i, k]
            if self.within_cutoff(state, i, j):
                s = self.shear[i, k]
                self.partner[i, kept] = j
                self.shear[i, kept] = s
                if kept < 32 and s.any():
                    sheared |= 1 << kept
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
                                known = 0
                                for k in range(kept):
                                    if self.partner[i, k] == j:
                                        known = 1
                                        break
                                if not known:
                                    if filled < self.capacity:
                                        self.partner[i, filled] = j
                                        self.shear[i, filled] = vec3(0.0)
                                        filled += 1
                                    else:
                                        self.flags[1] = 1
        self.count[i] = filled
        self.sheared[i] = sheared
        self.x_ref[i] = state.position[i]
        touching = 0
        for k in range(filled):
            j = self.partner[i, k]
            d = state.position[i] - state.position[j]
            rs = state.radius[i] + state.radius[j]
            if d.dot(d) < rs * rs:
                touching += 1
        self.touching[i] = touching
