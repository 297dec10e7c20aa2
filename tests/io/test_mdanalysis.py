"""A trajectory through MDAnalysis: taichigran.io.mdanalysis.universe gives MDAnalysis the frames
in its units (Angstrom, ps), with the radii, ids and masses, one timestep per frame at the stored
(unevenly spaced) times (MDAnalysis 2.11's own H5MD reader refuses the SI file: "length unit 'm'
is not recognized")."""

import numpy as np
import pytest

from taichigran.errors import InputError
from taichigran.io import mdanalysis as tg_mda

from support.optional import require
from support.trajectories import shaken_trajectory

mda = require("MDAnalysis")

ANGSTROM, PS = 1e10, 1e12
FLOAT32 = dict(rtol=1.2e-7, atol=0)  # MDAnalysis keeps positions and velocities as float32


def test_universe_holds_the_trajectory_in_mdanalysis_units(tmp_path):
    data = shaken_trajectory(tmp_path / "trajectory.h5")
    u = tg_mda.universe(tmp_path)  # the run directory
    n = len(data["radius"])
    assert len(u.atoms) == n and u.trajectory.n_frames == 4
    np.testing.assert_array_equal(u.atoms.ids, np.arange(1, n + 1))
    np.testing.assert_allclose(u.atoms.radii, data["radius"] * ANGSTROM, rtol=1e-15, atol=0)
    np.testing.assert_allclose(u.atoms.masses, data["mass"] / 1.66053906660e-27, rtol=1e-15, atol=0)
    times = []
    for ts in u.trajectory:
        k = ts.frame
        times.append(ts.time)
        np.testing.assert_allclose(ts.positions, data["position"][k] * ANGSTROM, **FLOAT32)
        np.testing.assert_allclose(ts.velocities, data["velocity"][k] * ANGSTROM / PS, **FLOAT32)
        np.testing.assert_allclose(ts.dimensions[:3], data["box_edges"][k] * ANGSTROM, **FLOAT32)
        np.testing.assert_array_equal(ts.dimensions[3:], [90, 90, 90])
        assert ts.data["step"] == data["step"][k]
        np.testing.assert_allclose(ts.data["box_offset"], data["box_offset"][k] * ANGSTROM, rtol=1e-15, atol=0)
        np.testing.assert_array_equal(ts.data["orientation"], data["orientation"][k])
        np.testing.assert_allclose(ts.data["angular_velocity"], data["angular_velocity"][k] / PS, rtol=1e-15, atol=0)
    np.testing.assert_allclose(times, np.asarray(data["time"]) * PS, rtol=1e-15, atol=0)
    # random access and MDAnalysis' own analysis on our data
    u.trajectory[2]
    assert u.trajectory.ts.frame == 2 and u.trajectory.time == pytest.approx(data["time"][2] * PS, rel=1e-15)
    com = (data["mass"][:, None] * data["position"][2]).sum(axis=0) / data["mass"].sum()
    np.testing.assert_allclose(u.atoms.center_of_mass(), com * ANGSTROM, rtol=1e-6, atol=0)
    u.trajectory.close()


def test_universe_of_a_missing_trajectory_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="trajectory not found"):
        tg_mda.universe(tmp_path / "nothing")
