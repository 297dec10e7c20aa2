"""The export formats opened by the tools people have: OVITO's importer reads the LAMMPS dump, the
extended XYZ and the GSD export of a shaken trajectory with every field (ids, positions, radii,
velocities, angular velocities, orientations) and the moving container; gsd.hoomd reads the GSD
fields as HOOMD defines them."""

import numpy as np
import pytest

from taichigran.errors import InputError
from taichigran.io.dump import DUMP_COLUMNS, ORIENTATION_COLUMNS, read_dump
from taichigran.io.export import FORMATS, export_trajectory
from taichigran.io.h5md import TrajectoryReader
from taichigran.io.xyz import read_xyz

from support.optional import require
from support.quaternions import quat_mul, rotation_matrix
from support.trajectories import shaken_trajectory

FLOAT32 = dict(rtol=2e-7, atol=0)  # OVITO keeps radii and orientations as float32
FLOAT64 = dict(rtol=4.5e-16, atol=0)  # OVITO's text parser rounds to within two ulps


@pytest.fixture
def traj(tmp_path):
    data = shaken_trajectory(tmp_path / "trajectory.h5")
    return tmp_path / "trajectory.h5", data


def _export(path, fmt, out):
    with TrajectoryReader(path) as tr:
        return export_trajectory(tr, range(tr.n_frames), str(out), fmt)


def _ovito_frames(path):
    ovito_io = require("ovito.io")
    pipeline = ovito_io.import_file(str(path))
    return [pipeline.compute(k) for k in range(pipeline.source.num_frames)]


@pytest.mark.parametrize("fmt", ["lammps-dump", "xyz"])
def test_ovito_reads_every_field_and_the_shaken_cell(traj, tmp_path, fmt):
    path, data = traj
    out = tmp_path / ("t" + FORMATS[fmt])
    assert _export(path, fmt, out) == 4
    frames = _ovito_frames(out)
    assert len(frames) == 4
    n = len(data["radius"])
    for k, d in enumerate(frames):
        p = d.particles
        np.testing.assert_array_equal(np.asarray(p["Particle Identifier"]), np.arange(1, n + 1))
        np.testing.assert_allclose(np.asarray(p["Position"]), data["position"][k], **FLOAT64)
        np.testing.assert_allclose(np.asarray(p["Velocity"]), data["velocity"][k], **FLOAT64)
        np.testing.assert_allclose(np.asarray(p["Angular Velocity"]), data["angular_velocity"][k], **FLOAT64)
        np.testing.assert_allclose(np.asarray(p["Radius"]), data["radius"], **FLOAT32)
        # OVITO's quaternions are (x, y, z, w)
        np.testing.assert_allclose(np.asarray(p["Orientation"]), data["orientation"][k][:, [1, 2, 3, 0]],
                                   rtol=0, atol=1e-7)
        cell = np.asarray(d.cell[...])
        np.testing.assert_array_equal(np.diag(cell[:, :3]), data["box_edges"][k])
        np.testing.assert_allclose(cell[:, 3], data["box_offset"][k], rtol=1e-15, atol=0)
        assert d.attributes["Timestep"] == data["step"][k]
        assert d.attributes["Time"] == data["time"][k]
    # the cell follows the container: w(t) of four frames, not all equal
    assert len({float(np.asarray(d.cell[...])[2, 3]) for d in frames}) == 4


def test_dump_and_xyz_orientations_read_back_exactly(traj, tmp_path):
    path, data = traj
    for fmt, read in (("lammps-dump", read_dump), ("xyz", read_xyz)):
        out = tmp_path / ("t" + FORMATS[fmt])
        _export(path, fmt, out)
        back = read(out)
        for k, b in enumerate(back):
            np.testing.assert_array_equal(b["orientation"], data["orientation"][k])
            np.testing.assert_array_equal(b["position"], data["position"][k])
    dump_columns = read_dump(tmp_path / "t.dump")[0]["columns"]
    assert dump_columns == list(DUMP_COLUMNS) + list(ORIENTATION_COLUMNS)


def test_gsd_as_hoomd_defines_it(traj, tmp_path):
    hoomd = require("gsd.hoomd")
    path, data = traj
    out = tmp_path / "t.gsd"
    assert _export(path, "gsd", out) == 4
    n = len(data["radius"])
    inertia = 0.4 * data["mass"] * data["radius"] ** 2
    with hoomd.open(str(out), mode="r") as f:
        assert len(f) == 4
        for k, g in enumerate(f):
            edges, offset = data["box_edges"][k], data["box_offset"][k]
            center = offset + edges / 2
            assert g.configuration.step == data["step"][k]
            np.testing.assert_array_equal(g.configuration.box, [*edges.astype(np.float32), 0, 0, 0])
            np.testing.assert_allclose(g.log["taichigran/box_center"], center, rtol=2.3e-16, atol=0)
            assert g.log["taichigran/time"][0] == data["time"][k]
            p = g.particles
            assert p.N == n and p.types == ["sphere"] and not p.typeid.any()
            # GSD boxes are centred on the origin; float32 positions relative to the centre
            np.testing.assert_allclose(p.position, data["position"][k] - center, rtol=0, atol=1e-7 * edges.max())
            assert np.all(np.abs(p.position) <= edges / 2)
            np.testing.assert_allclose(p.diameter, 2 * data["radius"], **FLOAT32)
            np.testing.assert_allclose(p.velocity, data["velocity"][k], rtol=1e-6, atol=0)
            np.testing.assert_allclose(p.orientation, data["orientation"][k], rtol=0, atol=1e-7)
            np.testing.assert_allclose(p.mass, data["mass"], **FLOAT32)
            np.testing.assert_allclose(p.moment_inertia, np.repeat(inertia[:, None], 3, axis=1), rtol=1e-6, atol=0)
            # HOOMD: body-frame angular momentum s = (conj(q) p / 2).v, omega_lab = R(q) s / I
            q = p.orientation.astype(float)
            conj = q * [1, -1, -1, -1]
            s = 0.5 * quat_mul(conj, p.angmom.astype(float))
            assert np.abs(s[:, 0]).max() <= 1e-6 * np.abs(s[:, 1:]).max()
            omega = np.einsum("nij,nj->ni", rotation_matrix(q), s[:, 1:]) / p.moment_inertia
            np.testing.assert_allclose(omega, data["angular_velocity"][k], rtol=0,
                                       atol=3e-6 * np.abs(data["angular_velocity"][k]).max())


def test_ovito_reads_the_gsd_export(traj, tmp_path):
    path, data = traj
    out = tmp_path / "t.gsd"
    _export(path, "gsd", out)
    frames = _ovito_frames(out)
    assert len(frames) == 4
    for k, d in enumerate(frames):
        edges, offset = data["box_edges"][k], data["box_offset"][k]
        center = np.asarray(d.attributes["taichigran/box_center"])
        np.testing.assert_allclose(center, offset + edges / 2, rtol=2.3e-16, atol=0)
        assert d.attributes["Timestep"] == data["step"][k]
        p = d.particles
        np.testing.assert_allclose(np.asarray(p["Position"]) + center, data["position"][k], rtol=0,
                                   atol=1e-7 * edges.max())
        np.testing.assert_allclose(np.asarray(p["Radius"]), data["radius"], **FLOAT32)
        np.testing.assert_allclose(np.asarray(p["Velocity"]), data["velocity"][k], rtol=1e-6, atol=0)
        np.testing.assert_allclose(np.asarray(p["Orientation"]), data["orientation"][k][:, [1, 2, 3, 0]],
                                   rtol=0, atol=1e-7)
        cell = np.asarray(d.cell[...])
        np.testing.assert_allclose(np.diag(cell[:, :3]), edges, rtol=1e-7, atol=0)
        np.testing.assert_allclose(cell[:, 3], -edges / 2, rtol=1e-7, atol=0)


def test_export_refuses_unknown_formats_and_unwritable_places(traj, tmp_path):
    path, _ = traj
    with pytest.raises(InputError, match="unknown export format 'pdb'"):
        _export(path, "pdb", tmp_path / "t.pdb")
    with pytest.raises(InputError, match="not a writable directory"):
        _export(path, "xyz", tmp_path / "nowhere" / "t.xyz")
