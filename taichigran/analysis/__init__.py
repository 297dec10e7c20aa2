"""Analysis of taichigran runs (and of LAMMPS dumps): numpy, h5py and matplotlib only, no Taichi.

Classes follow freud: parameters in ``__init__``, ``compute(...)`` returns ``self``, results are
read-only properties (units and shapes in their docstrings), ``plot(ax=None)`` draws them.

- :mod:`.data`          the reader layer (run directories / H5MD, LAMMPS dumps)
- :mod:`.packing`       packing fraction (three definitions), solid-fraction z-profile
- :mod:`.msd`           MSD, rMSD, body-point MSD from frames (the core: :mod:`taichigran.model.msd`)
- :mod:`.exponents`     local exponent, power-law fits, regimes, plateau, Lindemann line
- :mod:`.fields`        coarse-grained xz velocity and angular-velocity fields
- :mod:`.dws`           predicted DWS g1(t) from (r)MSD
- :mod:`.ensemble`      means and uncertainty bands over runs
- :mod:`.grouping`      runs read for the report, ensembles of runs that differ only by seed
- :mod:`.summary`       per-ensemble statistics: summary.json groups and typed curves
- :mod:`.figure_choice` which figures the data allows, and their entries
- :mod:`.figures`       the paper's figures from typed entries (:mod:`.figure_style`: the look)
- :mod:`.report`        ``analyze()`` and the ``taichigran analyze`` subcommand
"""

from ..model.msd import MSDResults, log_spaced_lags
from .data import Frames, RunData, TimeSeries, frames_from_lammps_dump
from .dws import DWS, rotational_displacement
from .ensemble import EnsembleAverage, common_time_grid
from .exponents import LocalExponent, PowerLawFit, Regimes, lindemann_msd, msd_at_lag
from .fields import VelocityField
from .msd import (
    MSD,
    BodyPointMSD,
    RotationalMSD,
    container_frame,
    integrate_angular_velocity,
    msd_from_frames,
    quaternion_to_matrix,
)
from .packing import (
    PackingFraction,
    SolidFractionProfile,
    packing_fraction_centers,
    packing_fraction_surfaces,
    packing_fraction_in_region,
    sphere_volume,
)

__all__ = [
    "BodyPointMSD",
    "DWS",
    "EnsembleAverage",
    "Frames",
    "LocalExponent",
    "MSD",
    "MSDResults",
    "PackingFraction",
    "PowerLawFit",
    "Regimes",
    "RotationalMSD",
    "RunData",
    "SolidFractionProfile",
    "TimeSeries",
    "VelocityField",
    "common_time_grid",
    "container_frame",
    "frames_from_lammps_dump",
    "integrate_angular_velocity",
    "lindemann_msd",
    "log_spaced_lags",
    "msd_at_lag",
    "msd_from_frames",
    "packing_fraction_centers",
    "packing_fraction_surfaces",
    "packing_fraction_in_region",
    "quaternion_to_matrix",
    "rotational_displacement",
    "sphere_volume",
]
