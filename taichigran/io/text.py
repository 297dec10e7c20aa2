"""Numbers as text that reads back to the same bits: the one float format of the text files
taichigran writes (LAMMPS data files and input scripts, LAMMPS dumps, extended XYZ)."""

from __future__ import annotations

import numpy as np


def float_text(x: float) -> str:
    """A float as text that reads back to the same double."""
    return repr(float(x))


def write_rows(fh, cols) -> None:
    """Columns (each (N,)) as text rows: integers as integers, floats with 17 significant digits
    (reads back to the same double)."""
    if not len(cols) or not len(cols[0]):
        return
    def fmt_of(c):
        dtype = np.asarray(c).dtype
        if dtype == object or dtype.kind in "US":
            return "%s"
        return "%d" if np.issubdtype(dtype, np.integer) else "%.17g"

    fmt = [fmt_of(c) for c in cols]
    table = np.empty((len(cols[0]), len(cols)), dtype=object)
    for k, c in enumerate(cols):
        table[:, k] = c
    np.savetxt(fh, table, fmt=fmt, delimiter=" ")
