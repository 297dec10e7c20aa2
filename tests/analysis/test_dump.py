"""``taichigran analyze DUMP``: a LAMMPS dump exported from a run is analysed as the run is, on the
times of its ``ITEM: TIME`` or, for a dump without them, on the steps times ``--dt``."""

import json

import h5py
import pytest

from taichigran.cli import main

WAITING_TIMES = "0,0.02,0.04"  # the waiting times of conftest.write_run


def frames_only_run(make_run):
    """A run whose packing fractions and MSD the analysis computes from its frames (as for a dump)."""
    run = make_run("run", with_msd=False)
    with h5py.File(f"{run}/trajectory.h5", "a") as f:
        for d in ("centers", "surfaces", "bulk", "core"):
            del f[f"observables/packing_fraction_{d}"]
    return run


def summary_of(folder):
    with open(folder / "summary.json") as fh:
        return json.load(fh)["groups"][0]


def without_times(dump, out):
    """``dump`` without its ITEM: TIME lines (as LAMMPS writes a dump by default)."""
    lines = dump.read_text().splitlines(keepends=True)
    keep = [line for k, line in enumerate(lines) if line != "ITEM: TIME\n" and (k == 0 or lines[k - 1] != "ITEM: TIME\n")]
    out.write_text("".join(keep))
    return out


@pytest.mark.parametrize("times", ["from the dump", "--dt"])
@pytest.mark.parametrize("motion", [[], ["--amplitude", "2e-5", "--frequency", "100"]], ids=["box", "given"])
def test_dump_analysis_agrees_with_the_run(make_run, tmp_path, capsys, motion, times):
    run = frames_only_run(make_run)
    dump = tmp_path / "run.lammpstrj"
    assert main(["export", run, "--format", "lammps-dump", "--out", str(dump)]) == 0
    assert main(["analyze", run, "--figures", "phi,msd", "--out", str(tmp_path / "of_run")]) == 0
    if times == "--dt":
        dump = without_times(dump, tmp_path / "plain.lammpstrj")
    dt = ["--dt", "1e-6"] if times == "--dt" else []
    assert main(["analyze", str(dump), *dt, "--waiting-times", WAITING_TIMES, "--figures", "phi,msd",
                 "--out", str(tmp_path / "of_dump"), *motion]) == 0
    ours, theirs = summary_of(tmp_path / "of_run"), summary_of(tmp_path / "of_dump")
    for d in ("centers", "surfaces", "bulk"):
        assert theirs["final_phi"][d]["mean"] == pytest.approx(ours["final_phi"][d]["mean"], rel=1e-9)
    assert [m["waiting_time"] for m in theirs["msd_at_lag"]] == [m["waiting_time"] for m in ours["msd_at_lag"]]
    for a, b in zip(ours["msd_at_lag"], theirs["msd_at_lag"]):
        assert b["lag"] == pytest.approx(a["lag"]) and b["mean"] == pytest.approx(a["mean"], rel=1e-6)
    assert (tmp_path / "of_dump" / "fig1_packing_fraction.png").is_file()
    assert (tmp_path / "of_dump" / "fig2_msd.png").is_file()


def test_times_from_the_dump_and_from_dt_are_the_same(make_run, tmp_path):
    from taichigran.analysis.dump import DumpRun

    run = frames_only_run(make_run)
    dump = tmp_path / "run.dump"
    assert main(["export", run, "--format", "lammps-dump", "--out", str(dump)]) == 0
    own = DumpRun(dump).frame_times()
    stepped = DumpRun(without_times(dump, tmp_path / "plain.dump"), dt=1e-6).frame_times()
    assert len(own) > 3 and own[0] == 0.0
    assert own == pytest.approx(stepped, rel=1e-12, abs=0)


def test_a_dump_without_times_needs_dt_and_dump_options_need_a_dump(make_run, tmp_path, capsys):
    run = frames_only_run(make_run)
    exported = tmp_path / "run.dump"
    assert main(["export", run, "--format", "lammps-dump", "--out", str(exported)]) == 0
    dump = without_times(exported, tmp_path / "plain.dump")
    capsys.readouterr()
    assert main(["analyze", str(dump)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--dt" in err and "has no ITEM: TIME" in err and "LAMMPS dump" in err
    assert main(["analyze", str(dump), "--dt", "1e-6", "--amplitude", "2e-5"]) == 2
    assert "--frequency" in capsys.readouterr().err
    assert main(["analyze", str(dump), "--dt", "1e-6", "--box", "0,1,0,1"]) == 2
    assert "--box expects 6 numbers" in capsys.readouterr().err
    assert main(["analyze", run, "--dt", "1e-6"]) == 2
    assert "only for LAMMPS dumps" in capsys.readouterr().err
