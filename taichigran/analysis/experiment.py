"""Measured curves (e.g. DWS experiments) to set beside the simulation: the CSV format, reading
it, and the ratios simulation / experiment.

The format (no experimental data is shipped): a text file of comma-separated values, SI units,
a header line naming the columns, then one row per point; blank lines and lines starting with
``#`` are skipped; extra columns are ignored.

- packing fraction: columns ``t_s,phi`` (shaking time [s], packing fraction);
- mean-squared displacement: columns ``lag_s,msd_m2`` (lag [s] > 0, MSD [m^2] > 0).

``taichigran analyze RUN --experiment-phi FILE --experiment-msd FILE`` draws them on Fig. 1
(phi(t), panel a) and Fig. 3 (MSD and rMSD) and writes, per ensemble, MSD_sim / MSD_exp and
rMSD / MSD_exp at the experiment's lags to ``summary.json`` (:func:`ratios_at_experiment_lags`).
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .exponents import msd_at_lag

#: the columns of each kind of file
COLUMNS = {"phi": ("t_s", "phi"), "msd": ("lag_s", "msd_m2")}


@dataclass(frozen=True)
class ExperimentCurve:
    """One measured curve: x (P,) [s] (time or lag), y (P,) (phi or MSD [m^2]), its file and kind."""

    kind: str
    path: str
    x: np.ndarray
    y: np.ndarray


def read_experiment_csv(path, kind: str) -> ExperimentCurve:
    """Read a measured ``kind`` ("phi" or "msd") curve in the format of the module docstring.
    InputError (one line, naming the file and line) for a missing file, a header without the
    columns, a value that is not a finite number, a non-positive lag or MSD, or no data rows."""
    if kind not in COLUMNS:
        raise InputError(f"unknown experiment curve {kind!r}; choose {', '.join(COLUMNS)}")
    xname, yname = COLUMNS[kind]
    path = os.fspath(path)
    option = f"--experiment-{kind}"
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            lines = [(k + 1, line) for k, line in enumerate(fh) if line.strip() and not line.lstrip().startswith("#")]
    except FileNotFoundError:
        raise InputError(f"{option} {path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{option} {path}: cannot read it as text ({type(exc).__name__})") from None
    if not lines:
        raise InputError(f"{option} {path}: empty; expected a header line '{xname},{yname}' and data rows")
    rows = list(csv.reader(line for _, line in lines))
    header = [h.strip() for h in rows[0]]
    missing = [c for c in (xname, yname) if c not in header]
    if missing:
        raise InputError(f"{option} {path}: line {lines[0][0]}: the header {','.join(header)!r} lacks the column "
                         f"{missing[0]!r} (expected '{xname},{yname}', SI units)")
    ix, iy = header.index(xname), header.index(yname)
    xs, ys = [], []
    for (lineno, _), row in zip(lines[1:], rows[1:]):
        try:
            x, y = float(row[ix]), float(row[iy])
        except (ValueError, IndexError):
            raise InputError(f"{option} {path}: line {lineno}: expected numbers in the columns {xname} and {yname}, "
                             f"got {','.join(row)!r}") from None
        if not (np.isfinite(x) and np.isfinite(y)):
            raise InputError(f"{option} {path}: line {lineno}: {xname} and {yname} must be finite")
        if kind == "msd" and not (x > 0 and y > 0):
            raise InputError(f"{option} {path}: line {lineno}: lag_s and msd_m2 must be positive")
        if kind == "phi" and not (0 <= y <= 1):
            raise InputError(f"{option} {path}: line {lineno}: phi must lie in [0, 1], got {y:g}")
        xs.append(x)
        ys.append(y)
    if not xs:
        raise InputError(f"{option} {path}: no data rows after the header")
    order = np.argsort(xs, kind="stable")
    return ExperimentCurve(kind=kind, path=os.path.abspath(path), x=np.asarray(xs)[order], y=np.asarray(ys)[order])


def ratios_at_experiment_lags(experiment: ExperimentCurve, lags, waiting_times, msd, rmsd=None) -> list:
    """Per waiting time: the simulated MSD (and rMSD) at the experiment's lags (log-log
    interpolation, None outside the simulated lags) over the measured MSD. lags (L,) [s];
    msd, rmsd (W, L) [m^2] ensemble means. Returns [{"waiting_time", "msd_sim_over_exp": (P,),
    "rmsd_over_exp": (P,) or None}]."""
    out = []
    for w, tw in enumerate(np.asarray(waiting_times, float)):
        def ratio(curves):
            vals = [msd_at_lag(lags, curves[w], lag) / m for lag, m in zip(experiment.x, experiment.y)]
            return [float(v) if np.isfinite(v) else None for v in vals]

        out.append({"waiting_time": float(tw), "msd_sim_over_exp": ratio(msd),
                    "rmsd_over_exp": None if rmsd is None else ratio(rmsd)})
    return out
