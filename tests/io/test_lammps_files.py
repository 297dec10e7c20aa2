"""LAMMPS data files and input scripts (taichigran.io.lammps): masses as LAMMPS computes them,
LAMMPS itself reading our data file and writing a dump that read_dump gives back exactly, the
input script run standalone, and LAMMPS loaded without LD_LIBRARY_PATH."""

import importlib.util
import os
import subprocess
import sys

import numpy as np
import pytest

from taichigran.errors import InputError
from taichigran.io import lammps as lmp_io
from taichigran.io.dump import read_dump
from taichigran.io.lammps.data import _sphere_density
from taichigran.io.lammps.run import _import_lammps

from support.small_box import small_box  # noqa: E402

needs_lammps = pytest.mark.skipif(not lmp_io.lammps_available(), reason=lmp_io.INSTALL_HINT)


def test_data_file_masses_as_lammps_computes_them():
    """The density written makes density * (4 pi / 3 r^3), LAMMPS' formula, the given mass: to the
    bit where such a double exists (almost always), else to one ulp."""
    cfg, state = small_box(n=200)
    rng = np.random.default_rng(1)
    mass = state["mass"] * (1 + 1e-3 * rng.uniform(-1, 1, size=len(state["mass"])))
    density = _sphere_density(state["radius"], mass)
    r = state["radius"]
    got = density * (4.0 * np.pi / 3.0 * r * r * r)
    assert np.count_nonzero(got == mass) >= 190
    np.testing.assert_allclose(got, mass, rtol=2.3e-16, atol=0)


@needs_lammps
def test_lammps_reads_our_data_file_and_we_read_its_dump(tmp_path):
    cfg, state = small_box()
    out = lmp_io.run_lammps(state, cfg, 40, workdir=tmp_path, dump_every=20)
    frames = read_dump(tmp_path / "traj.dump")
    # LAMMPS' step counter includes the wiggle clock shift (phase 0: 25000 steps)
    k0 = lmp_io.wiggle_clock_shift(cfg)
    assert [f["step"] for f in frames] == [k0, k0 + 20, k0 + 40]
    first, last = frames[0], frames[-1]
    # what LAMMPS read from our data file is the state, bit for bit (radius from the diameter)
    np.testing.assert_array_equal(first["position"], state["position"])
    np.testing.assert_array_equal(first["velocity"], state["velocity"])
    np.testing.assert_array_equal(first["angular_velocity"], state["angular_velocity"])
    np.testing.assert_array_equal(first["radius"], state["radius"])
    np.testing.assert_array_equal(first["box"], lmp_io.box_bounds(state, cfg))
    # and its dump of the last step is what the library call returned
    for key in ("position", "velocity", "angular_velocity"):
        np.testing.assert_array_equal(last[key], out[key])
    assert not np.array_equal(last["position"], first["position"])
    # the input script and data file stay for the user to rerun
    assert (tmp_path / "in.taichigran").read_text().count("wall/gran hooke/history") == 6
    assert (tmp_path / "state.data").exists()


@needs_lammps
def test_lammps_masses_from_our_data_file_and_a_dump_with_units_and_time(tmp_path):
    cfg, state = small_box()
    lmp_io.write_data(tmp_path / "s.data", state, cfg)
    lmp_cls = _import_lammps()
    lmp = lmp_cls(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    dump = tmp_path / "units.dump"
    try:
        lmp.commands_list([
            "units si", "atom_style sphere", "atom_modify map array", "boundary f f f", "comm_modify vel yes",
            f"read_data {tmp_path / 's.data'}",
            "pair_style gran/hooke/history 33.81 4.52 1.01e4 9.08e3 0.1 1", "pair_coeff * *",
            "fix integrate all nve/sphere", "timestep 1e-7",
            f"dump d all custom 1 {dump} id type x y z radius vx vy vz omegax omegay omegaz fx fy fz",
            "dump_modify d format float %.17g units yes time yes",  # unsorted rows
            "run 0",
        ])
        n = len(state["mass"])
        ids = np.asarray(lmp.numpy.extract_atom("id"))[:n] - 1
        rmass = np.asarray(lmp.numpy.extract_atom("rmass"))[:n]
        np.testing.assert_allclose(rmass, state["mass"][ids], rtol=2.3e-16, atol=0)
        assert np.count_nonzero(rmass == state["mass"][ids]) >= n - 3
        np.testing.assert_array_equal(np.asarray(lmp.numpy.extract_atom("radius"))[:n], state["radius"][ids])
        force = np.empty((n, 3))
        force[ids] = np.asarray(lmp.numpy.extract_atom("f"))[:n]
    finally:
        lmp.close()
    (frame,) = read_dump(dump)
    assert frame["step"] == 0 and frame["time"] == 0.0
    np.testing.assert_array_equal(frame["position"], state["position"])
    np.testing.assert_array_equal(frame["angular_velocity"], state["angular_velocity"])
    np.testing.assert_array_equal(frame["force"], force)
    assert np.abs(force).max() > 0


@needs_lammps
def test_exported_input_script_runs_standalone(tmp_path):
    """The in.taichigran + state.data pair that run_lammps leaves behind, run as a plain LAMMPS
    input (``lmp -in in.taichigran``), gives the same trajectory."""
    cfg, state = small_box()
    out = lmp_io.run_lammps(state, cfg, 100, workdir=tmp_path)
    lmp = _import_lammps()(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    try:
        lmp.file(str(tmp_path / "in.taichigran"))
        assert lmp.get_thermo("step") == lmp_io.wiggle_clock_shift(cfg) + 100
        n = len(state["radius"])
        ids = np.asarray(lmp.numpy.extract_atom("id"))[:n] - 1
        x = np.empty((n, 3))
        x[ids] = np.asarray(lmp.numpy.extract_atom("x"))[:n]
    finally:
        lmp.close()
    assert np.abs(x - out["position"]).max() / cfg.box.size[0] < 1e-13


def test_missing_lammps_gives_install_hint():
    code = (
        "import sys; sys.modules['lammps'] = None\n"
        "from taichigran.io import lammps as L\n"
        "from taichigran.errors import InputError\n"
        "assert not L.lammps_available()\n"
        "try:\n    L.run_lammps({}, None, 1)\nexcept InputError as e:\n    print(e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "pip install lammps mpich" in out.stdout


def test_write_data_checks_shapes(tmp_path):
    cfg, state = small_box()
    bad = dict(state, radius=state["radius"][:-1])
    with pytest.raises(InputError, match="radius"):
        lmp_io.write_data(tmp_path / "x.data", bad, cfg)


@pytest.mark.skipif(importlib.util.find_spec("lammps") is None, reason=lmp_io.INSTALL_HINT)
def test_lammps_loads_without_ld_library_path():
    """The mpich wheel's libmpi lies outside the loader's search path; the loader finds it."""
    env = {k: v for k, v in os.environ.items() if k != "LD_LIBRARY_PATH"}
    code = (
        "from taichigran.io import lammps as L\n"
        "from taichigran.io.lammps.run import _mpich_library\n"
        "assert _mpich_library() is not None\n"
        "print(L.lammps_available(), L.lammps_version())\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert out.returncode == 0, out.stderr
    available, version = out.stdout.split()
    assert available == "True" and int(version) >= 20230208


@pytest.mark.parametrize("override", [
    {"shaking.kind": "taps", "shaking.tap_duration": 1e-3, "shaking.tap_period": 1e-2},
    {"shaking.kind": "horizontal"},
    {"gravity.schedule": "piecewise", "gravity.times": [0.0, 0.01], "gravity.values": [9.81, 0.0]},
])
def test_no_lammps_input_for_physics_it_does_not_have(override):
    from taichigran.config import Config

    with pytest.raises(InputError, match="sinusoidal shaking along z, a constant g"):
        lmp_io.input_script(Config().replace(override), "bed.data", 10)
