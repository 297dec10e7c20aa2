"""LAMMPS interchange: data files, input scripts that reproduce the model, and LAMMPS run in this
process.

The model of docs/model.md sections 2-4 (contact law to integration) is LAMMPS' classic
granular model, so a taichigran state can be handed to LAMMPS and run there step for step:

- :func:`write_data` writes a state as an ``atom_style sphere`` data file;
- :func:`input_script` writes the equivalent LAMMPS commands (``pair_style gran/hooke/history``,
  six ``fix wall/gran hooke/history`` walls shaken with ``wiggle z``, ``fix nve/sphere``, gravity);
- :func:`run_lammps` runs LAMMPS in this process through its Python module (PyPI ``lammps`` +
  ``mpich``) and returns the final state in id order and the wall-clock time of the timed run.

The text trajectory formats (LAMMPS ``dump custom``, extended XYZ) are :mod:`taichigran.io.dump`
and :mod:`taichigran.io.xyz`.

Conventions: SI units (LAMMPS ``units si``); taichigran particle ids are 0..N-1 (row order),
LAMMPS atom ids are 1..N (id + 1). Importing this package needs numpy only.

Data files: :mod:`.data`; input scripts and the shaking: :mod:`.script`; running LAMMPS: :mod:`.run`.
"""

from __future__ import annotations

from .data import box_bounds, file_kind, read_data, write_data
from .run import INSTALL_HINT, lammps_available, lammps_version, run_lammps
from .script import input_script, wiggle_clock_shift

__all__ = [
    "INSTALL_HINT", "box_bounds", "file_kind", "input_script", "lammps_available", "lammps_version",
    "read_data", "run_lammps", "wiggle_clock_shift", "write_data",
]
