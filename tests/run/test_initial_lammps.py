"""initial.from a LAMMPS file: a bed sedimented by LAMMPS itself (write_data, and a dump of its
fall) starts a run; ids are taken in id order whatever the row order; a box that is not box.size
or a file without diameters is a one-line error (exit 2)."""

import math
import subprocess
import sys

import numpy as np
import pytest

from taichigran.config import Config
from taichigran.errors import InputError
from taichigran.io import lammps as lmp_io
from taichigran.io.dump import read_dump, write_dump
from taichigran.io.h5md import TrajectoryReader
from taichigran.io.lammps.run import _import_lammps
from taichigran.run.initial import load_initial_state
from taichigran.run.runner import Run

from support.tiny_run import tiny_config, tiny_toml

needs_lammps = pytest.mark.skipif(not lmp_io.lammps_available(), reason=lmp_io.INSTALL_HINT)

L = 8e-4  # [m] the container's edge
# the LAMMPS bed's diameters, 126..154 um, are the uniform distribution d = 140 um +- 10 %
TINY = {"particles.polydispersity": 0.1, "shaking.duration": 2e-4, "output.frame_interval": 1e-4, "output.observable_interval": 1e-4,
        "output.msd_waiting_times": [0.0], "output.msd_per_particle_lags": [1e-4]}
LEFT_AT_DEFAULT = ("settle.max_time", "output.checkpoint_every")  # of support.tiny_run: this file's runs use the defaults
TOML = tiny_toml(TINY, without=LEFT_AT_DEFAULT)


def tiny(**over) -> Config:
    return tiny_config({**TINY, **over}, without=LEFT_AT_DEFAULT)


@pytest.fixture(scope="module")
def lammps_bed(tmp_path_factory):
    """60 spheres (d = 126..154 um, 1600 kg/m^3) dropped by LAMMPS into the 0.8 mm box with
    gran/hooke/history walls, 30,000 steps of 1 us: bed.data (write_data) and bed.dump (4 frames)."""
    folder = tmp_path_factory.mktemp("lammps_bed")
    lmp = _import_lammps()(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    try:
        lmp.commands_list([
            "units si", "atom_style sphere", "boundary f f f",
            f"region box block 0 {L} 0 {L} 0 {L}", "create_box 1 box",
            "create_atoms 1 random 60 4711 NULL overlap 1.6e-4 maxtry 1000",
            "variable d atom 1.26e-4+2.8e-5*random(0,1,99)", "set group all diameter v_d",
            "set group all density 1600",
            "pair_style gran/hooke/history 33.81 4.52 1.01e4 9.08e3 0.1 1", "pair_coeff * *",
            "neighbor 2e-5 bin", "comm_modify vel yes", "fix integrate all nve/sphere",
            "fix g all gravity 9.81 vector 0 0 -1",
            *[f"fix {a}w all wall/gran hooke/history 90.55 0 1.97e4 0 0 1 {a}plane 0 {L}" for a in "xyz"],
            "timestep 1e-6",
            f"dump d all custom 10000 {folder / 'bed.dump'} id type x y z radius vx vy vz omegax omegay omegaz",
            "dump_modify d format float %.17g time yes",
            "run 30000",
            f"write_data {folder / 'bed.data'}",
        ])
    finally:
        lmp.close()
    return folder


def _cli(*args):
    out = subprocess.run([sys.executable, "-m", "taichigran", *map(str, args)], capture_output=True, text=True,
                         timeout=300)
    return out.returncode, out.stderr.strip()


@needs_lammps
def test_a_bed_written_by_lammps_starts_a_run(lammps_bed, tmp_path):
    data = lmp_io.read_data(lammps_bed / "bed.data")
    np.testing.assert_array_equal(data["id"], np.arange(1, 61))
    text = (lammps_bed / "bed.data").read_text()
    assert "Atoms # sphere" in text and "Velocities" in text
    cfg = tiny(**{"initial.from": str(lammps_bed / "bed.data")})
    Run.create(cfg, tmp_path / "run", quiet=True).execute()
    with TrajectoryReader(tmp_path / "run") as tr:
        first, last = tr.frame(0), tr.frame(-1)
        np.testing.assert_array_equal(tr.radius, data["radius"])
        np.testing.assert_allclose(tr.mass, data["mass"], rtol=1e-15, atol=0)
    np.testing.assert_array_equal(first.position, data["position"])  # the box is the container
    expect = data["velocity"].copy()
    expect[:, 2] += cfg.shaking.amplitude * 2 * math.pi * cfg.shaking.frequency  # the new container's w'(0)
    np.testing.assert_allclose(first.velocity, expect, rtol=0, atol=1e-18)
    np.testing.assert_array_equal(first.angular_velocity, data["angular_velocity"])
    np.testing.assert_array_equal(first.orientation, np.tile([1.0, 0, 0, 0], (60, 1)))
    assert not np.array_equal(last.position, first.position)
    assert "initial.from: the LAMMPS data file" in (tmp_path / "run" / "log.txt").read_text()


@needs_lammps
def test_a_frame_of_a_lammps_dump(lammps_bed):
    frames = read_dump(lammps_bed / "bed.dump")
    assert [f["step"] for f in frames] == [0, 10000, 20000, 30000]
    last = load_initial_state(tiny(**{"initial.from": str(lammps_bed / "bed.dump")}))
    np.testing.assert_array_equal(last.position, frames[-1]["position"])
    np.testing.assert_array_equal(last.radius, frames[-1]["radius"])
    np.testing.assert_array_equal(last.angular_velocity, frames[-1]["angular_velocity"])
    assert last.description.startswith("frame 3 (step 30000) of the LAMMPS dump")
    # the first frame reaching a packing fraction: the falling spheres' box shrinks
    from taichigran.analysis.packing import packing_fraction_centers

    phis = [packing_fraction_centers(f["position"], f["radius"]) for f in frames]
    k = next(i for i, p in enumerate(phis) if p > phis[0])
    chosen = load_initial_state(tiny(**{"initial.from": str(lammps_bed / "bed.dump"),
                                        "initial.at_packing_fraction": phis[k] - 1e-12}))
    np.testing.assert_array_equal(chosen.position, frames[k]["position"])
    with pytest.raises(InputError, match="never reaches packing fraction 0.74"):
        load_initial_state(tiny(**{"initial.from": str(lammps_bed / "bed.dump"),
                                   "initial.at_packing_fraction": 0.74}))


def _bed(n=60, seed=2):
    """A state in the container, for data files written here (no LAMMPS needed)."""
    rng = np.random.default_rng(seed)
    radius = rng.uniform(6.3e-5, 7.7e-5, n)
    state = dict(position=rng.uniform(8e-5, L - 8e-5, (n, 3)), velocity=rng.normal(0, 1e-2, (n, 3)),
                 angular_velocity=rng.normal(0, 100.0, (n, 3)), radius=radius,
                 mass=1600.0 * 4.0 / 3.0 * math.pi * radius**3)
    return state


def _lines(path, start, count):
    text = path.read_text().splitlines()
    i = text.index(start) + 2
    return text, i, i + count


def test_ids_are_taken_in_id_order_whatever_the_row_order(tmp_path):
    cfg = tiny()
    state = _bed()
    box = [[0.0, L], [0.0, L], [-1e-5, L - 1e-5]]  # a LAMMPS box displaced in z: the container
    lmp_io.write_data(tmp_path / "sorted.data", state, cfg, box=box)
    text, a, b = _lines(tmp_path / "sorted.data", "Atoms # sphere", 60)
    perm = np.random.default_rng(1).permutation(60)
    atoms = [text[a + i] + " 0 0 0 # image flags and a comment" for i in perm]  # with image flags
    text = text[:a] + atoms + text[b:]
    va = text.index("Velocities") + 2
    vel = [text[va + i] for i in np.random.default_rng(2).permutation(60)]
    text = text[:va] + vel + text[va + 60:]
    text.insert(text.index("Atoms # sphere") + 1, "# id type diameter density x y z ix iy iz")
    (tmp_path / "shuffled.data").write_text("\n".join(text) + "\n")
    got = load_initial_state(tiny(**{"initial.from": str(tmp_path / "shuffled.data")}))
    ref = load_initial_state(tiny(**{"initial.from": str(tmp_path / "sorted.data")}))
    expect = state["position"].copy()
    expect[:, 2] += 1e-5
    np.testing.assert_allclose(ref.position, expect, rtol=0, atol=1e-19)
    for key in ("position", "velocity", "angular_velocity", "radius", "orientation"):
        np.testing.assert_array_equal(getattr(got, key), getattr(ref, key))
    np.testing.assert_array_equal(ref.radius, state["radius"])
    np.testing.assert_array_equal(ref.angular_velocity, state["angular_velocity"])


def test_ids_with_gaps_are_renumbered_in_id_order_and_the_log_says_so(tmp_path):
    """A bed after LAMMPS' delete_atoms has ids with gaps: particle i is the i-th smallest id
    (id i + 1 in the exports), and the description the run logs says they were renumbered."""
    cfg = tiny()
    state = _bed()
    lmp_io.write_data(tmp_path / "plain.data", state, cfg, box=[[0.0, L], [0.0, L], [0.0, L]])
    text, a, b = _lines(tmp_path / "plain.data", "Atoms # sphere", 60)
    gapped = 7 + 3 * np.arange(60)  # ids 7, 10, ..., 184
    perm = np.random.default_rng(3).permutation(60)
    text[a:b] = [" ".join([str(gapped[int(t.split()[0]) - 1])] + t.split()[1:]) for t in (text[a + i] for i in perm)]
    va = text.index("Velocities") + 2
    text[va:va + 60] = [" ".join([str(gapped[int(t.split()[0]) - 1])] + t.split()[1:]) for t in text[va:va + 60]]
    (tmp_path / "gapped.data").write_text("\n".join(text) + "\n")
    got = load_initial_state(tiny(**{"initial.from": str(tmp_path / "gapped.data")}))
    ref = load_initial_state(tiny(**{"initial.from": str(tmp_path / "plain.data")}))
    for key in ("position", "velocity", "angular_velocity", "radius"):
        np.testing.assert_array_equal(getattr(got, key), getattr(ref, key))
    assert "atom ids 7..184 are not 1..60: renumbered 1..60 in id order" in got.description
    assert "renumbered" not in ref.description
    # the same for a dump frame, and a dump without ids keeps its row order
    box = np.array([[0.0, L], [0.0, L], [0.0, L]])
    frame = {"step": 0, "box": box, "id": gapped[perm], "position": state["position"][perm],
             "radius": state["radius"][perm]}
    write_dump(tmp_path / "gapped.dump", [frame])
    dumped = load_initial_state(tiny(**{"initial.from": str(tmp_path / "gapped.dump")}))
    np.testing.assert_array_equal(dumped.position, ref.position)
    assert "atom ids 7..184 are not 1..60: renumbered 1..60 in id order" in dumped.description
    rows = "\n".join(" ".join(repr(float(v)) for v in (*x, r)) for x, r in zip(state["position"][perm],
                                                                             state["radius"][perm]))
    (tmp_path / "noid.dump").write_text("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n60\nITEM: BOX BOUNDS ff ff ff\n"
                                        + f"0 {L}\n" * 3 + "ITEM: ATOMS x y z radius\n" + rows + "\n")
    noid = load_initial_state(tiny(**{"initial.from": str(tmp_path / "noid.dump")}))
    np.testing.assert_array_equal(noid.position, state["position"][perm])
    assert "no id column: particles in the file's row order" in noid.description


def test_a_wrong_box_or_missing_diameters_exit_2_in_one_line(tmp_path):
    cfg = tiny()
    state = _bed()
    (tmp_path / "tiny.toml").write_text(TOML)
    lmp_io.write_data(tmp_path / "big.data", state, cfg, box=[[0.0, L], [0.0, L], [0.0, 2 * L]])
    code, err = _cli("run", tmp_path / "tiny.toml", "--out", tmp_path / "a", "--set",
                     f"initial.from={tmp_path / 'big.data'}")
    assert code == 2 and len(err.splitlines()) == 1, err
    assert "big.data" in err and "box.size" in err and "0.0016" in err
    # atom_style atomic: id type x y z, no diameters
    text = (tmp_path / "big.data").read_text().replace("0.0016", "0.0008").splitlines()
    a = text.index("Atoms # sphere")
    text[a] = "Atoms # atomic"
    for i in range(a + 2, a + 62):
        tokens = text[i].split()
        text[i] = " ".join(tokens[:2] + tokens[4:])
    (tmp_path / "atomic.data").write_text("\n".join(text) + "\n")
    code, err = _cli("run", tmp_path / "tiny.toml", "--out", tmp_path / "b", "--set",
                     f"initial.from={tmp_path / 'atomic.data'}")
    assert code == 2 and len(err.splitlines()) == 1, err
    assert "atomic.data" in err and "atom_style atomic" in err and "diameter" in err
    # without the style comment: the column count says it
    text[a] = "Atoms"
    (tmp_path / "bare.data").write_text("\n".join(text) + "\n")
    with pytest.raises(InputError, match=r"bare.data:\d+: 5 values .* lacks diameters"):
        load_initial_state(tiny(**{"initial.from": str(tmp_path / "bare.data")}))
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_a_dump_without_diameters_or_a_wrong_density(tmp_path):
    state = _bed()
    frame = {"step": 0, "box": [[0, L], [0, L], [0, L]], "position": state["position"]}
    write_dump(tmp_path / "nor.dump", [frame])
    with pytest.raises(InputError, match="nor.dump: dump frame 0 has no radius or diameter column"):
        load_initial_state(tiny(**{"initial.from": str(tmp_path / "nor.dump")}))
    lmp_io.write_data(tmp_path / "heavy.data", dict(state, mass=2 * state["mass"]), tiny(),
                      box=[[0, L], [0, L], [0, L]])
    with pytest.raises(InputError, match="heavy.data: atom 1 has density 3200 kg/m.3, particles.density is 1600"):
        load_initial_state(tiny(**{"initial.from": str(tmp_path / "heavy.data")}))
