"""A sweep directory for ``taichigran analyze``: its member run directories.

``taichigran analyze SWEEP_DIR`` analyses the members of the sweep; the analysis groups them
into ensembles itself (runs whose configs differ only by run.seed and run-time settings, see
:mod:`taichigran.analysis.report`), so the members of one family that differ only by their seed
form one ensemble and those of other parameters do not.

>>> from taichigran.sweep.analysis import expand_run_dirs
>>> expand_run_dirs(["runs/sweep-quick"])         # -> the done members' directories
"""

from __future__ import annotations

import os

from ..errors import InputError
from . import layout


def member_dirs(sweep_dir, complete_only: bool = True) -> list:
    """The run directories of a sweep's members, in the sweep file's order: those that are done
    (``complete_only``), else every member with a trajectory. InputError when ``sweep_dir`` is no
    sweep directory or none of its members qualifies."""
    record = layout.read_record(sweep_dir)
    out = []
    for m in record.get("members", []):
        d = m["directory"]
        if complete_only:
            if layout.read_status(d).get("state") == "done":
                out.append(d)
        elif os.path.exists(os.path.join(d, "trajectory.h5")):
            out.append(d)
    if not out:
        what = "done" if complete_only else "with a trajectory"
        raise InputError(f"the sweep {sweep_dir} has no member {what} yet (see: taichigran sweep --status {sweep_dir})")
    return out


def expand_run_dirs(paths) -> list:
    """``paths`` with every sweep directory replaced by its done members' run directories."""
    out = []
    for p in paths:
        out.extend(member_dirs(p) if layout.is_sweep_dir(p) else [os.fspath(p)])
    return out
