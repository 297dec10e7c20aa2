"""The engine's fields: what they take in memory is what the run plan and the bench report."""

import numpy as np
import taichi as ti

from support.engine_cases import frictional_pile
from taichigran.benchmark.speed import field_bytes

ITEM_BYTES = {ti.f64: 8, ti.i64: 8, ti.f32: 4, ti.i32: 4, ti.u8: 1}


def allocated_fields(engine):
    """(shape, bytes) of every distinct Taichi field held by the engine's parts."""
    seen, out = set(), []
    for part in vars(engine).values():
        for value in vars(part).values() if hasattr(part, "__dict__") else ():
            if isinstance(value, ti.Field) and id(value) not in seen:
                seen.add(id(value))
                components = value.n * value.m if isinstance(value, ti.MatrixField) else 1
                out.append((tuple(value.shape), int(np.prod(value.shape)) * components * ITEM_BYTES[value.dtype]))
    return out


def test_the_fields_per_particle_are_those_model_sizing_counts():
    sim = frictional_pile(n=120)
    n, capacity, cells = sim.n, sim.nlist.capacity, sim.nlist.n_cells
    fields = allocated_fields(sim._engine)
    assert len(fields) > 30  # the state's, the list's, the schedules', the reorder's
    grows = lambda shape: bool(shape) and shape[0] in (n, n + 1, n * capacity, cells + 1)  # noqa: E731
    scaling = sum(b for shape, b in fields if grows(shape))
    rest = sum(b for shape, b in fields if not grows(shape))
    # every field that grows with N or the grid is counted (deferred_list holds n + 1 entries)
    assert scaling == field_bytes(sim) + 4
    assert rest < 131_072  # the fixed ones: the schedule's counters (one cache line each), flags, clocks
