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


def test_mdanalysis_opens_the_dump_export_with_its_own_reader(tmp_path, capsys):
    """``taichigran export --format lammps-dump-mdanalysis`` writes trajectory.lammpsdump, which
    MDAnalysis opens by its extension with its own LAMMPSDUMP reader (it cannot parse ITEM:
    TIME, so the file has none): positions relative to the container's corner, velocities,
    the box, ids and steps in MDAnalysis' units, times = step * dt with the dt printed."""
    from taichigran.cli import main
    from taichigran.io.dump import read_dump

    data = shaken_trajectory(tmp_path / "trajectory.h5")
    assert main(["export", str(tmp_path), "--format", "lammps-dump-mdanalysis", "--quiet"]) == 0
    out = tmp_path / "trajectory.lammpsdump"
    hint = capsys.readouterr().out.strip().splitlines()[-1]
    dt_ps = data["cfg"].run.dt * PS
    assert hint == f"open it with MDAnalysis.Universe({str(out)!r}, dt={dt_ps:.12g})  (dt in ps; Angstrom, ps)"
    assert "ITEM: TIME" not in out.read_text().splitlines()
    u = mda.Universe(str(out), dt=dt_ps)
    assert type(u.trajectory).__name__ == "DumpReader" and u.trajectory.n_frames == 4
    n = len(data["radius"])
    np.testing.assert_array_equal(u.atoms.ids, np.arange(1, n + 1))
    for ts in u.trajectory:
        k = ts.frame
        container = data["position"][k] - data["box_offset"][k]  # MDAnalysis subtracts the box's lower corner
        np.testing.assert_allclose(ts.positions, container * ANGSTROM, rtol=2e-7, atol=1e-7 * 8e-4 * ANGSTROM)
        np.testing.assert_allclose(ts.velocities, data["velocity"][k] * ANGSTROM / PS, **FLOAT32)
        np.testing.assert_allclose(ts.dimensions[:3], data["box_edges"][k] * ANGSTROM, **FLOAT32)
        assert ts.data["step"] == data["step"][k]
        assert ts.time == pytest.approx(data["time"][k] * PS, rel=1e-12)
    u.trajectory.close()
    # our own reader reads it back: no time, the radius and angular velocity in the same units
    frames = read_dump(out)
    assert all("time" not in f for f in frames)
    np.testing.assert_allclose(frames[2]["radius"], data["radius"] * ANGSTROM, rtol=1e-15)
    np.testing.assert_allclose(frames[2]["angular_velocity"], data["angular_velocity"][2] / PS, rtol=1e-15)
