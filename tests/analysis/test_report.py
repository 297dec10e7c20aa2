"""``analyze``: figures, summary.json, the CLI and its exit codes, on synthetic run directories."""

import json
import os

import pytest

from taichigran.analysis.report import FIGURE_FILES, analyze
from taichigran.cli import main as cli_main

GROUP_KEYS = {"label", "runs", "n_runs", "parameters", "final_phi", "msd_at_lag", "exponent", "exponent_last_decade",
              "rotation", "phi_regimes", "plateau_msd", "regimes", "msd_rmsd_ratio", "dws", "msd_source"}




def test_ensemble_and_frictional_runs_write_every_figure_and_the_summary(make_run, tmp_path):
    runs = [make_run(f"fl{s}", seed=s, with_frames=(s == 1)) for s in (1, 2)]
    runs.append(make_run("fr1", xmu=0.1, seed=3))
    out = tmp_path / "analysis"
    summary = analyze(runs, out_dir=out)
    assert set(summary["figures"]["written"]) == {"phi", "profile", "msd", "rmsd", "parameter", "fields", "dws"}
    assert summary["figures"]["skipped"] == {}
    for name, paths in summary["figures"]["written"].items():
        assert [os.path.basename(p) for p in paths] == [FIGURE_FILES[name] + ".png", FIGURE_FILES[name] + ".pdf"]
        for p in paths:
            assert os.path.getsize(p) > 5000
    import matplotlib.image

    img = matplotlib.image.imread(summary["figures"]["written"]["msd"][0])
    assert img.shape[0] > 500 and img.shape[1] > 1000
    with open(out / "summary.json") as fh:
        on_disk = json.load(fh)
    assert on_disk == summary
    groups = {g["label"]: g for g in summary["groups"]}
    assert len(groups) == 2
    # and one summary.json per ensemble, with that ensemble alone
    per = sorted((out / "ensembles").glob("*/summary.json"))
    assert len(per) == 2
    for path, group in zip(per, summary["groups"]):
        with open(path) as fh:
            one = json.load(fh)
        assert one["groups"] == [group] and one["runs"] == group["runs"] and one["n_runs"] == group["n_runs"]
    ens = next(g for g in summary["groups"] if g["n_runs"] == 2)
    fric = next(g for g in summary["groups"] if g["parameters"]["xmu"] == 0.1)
    for g in (ens, fric):
        assert GROUP_KEYS <= set(g)
    # the ensemble's final phi has an uncertainty over the two seeds
    fin = ens["final_phi"]["centers"]
    assert fin["n_runs"] == 2 and fin["error"] is not None and 0.58 < fin["mean"] < 0.61
    assert ens["seeds"] == [1, 2]
    # exponents with uncertainties, the plateau, MSD/rMSD only with friction
    # (0.5 s is beyond these 0.11 s runs: the paper-window exponent is null, the last decade has its own key)
    assert all(e["alpha"] is None and "fewer than 3" in e["reason"] for e in ens["exponent"])
    assert all(e["alpha"] is not None and e["alpha_error"] is not None for e in ens["exponent_last_decade"])
    assert ens["plateau_msd"]["mean"] > 0
    assert ens["msd_rmsd_ratio"] is None
    ratio = fric["msd_rmsd_ratio"]["at_lag"][0]["mean"]
    # the synthetic rMSD is 1e-4 (1 + lag / 1 ms) of the container-frame MSD: at the paper's lag 0.1 s
    assert ratio == pytest.approx(1e4 / (1 + 0.1 / 1e-3), rel=1e-3)  # (log-log interpolation between lags)
    assert fric["dws"]["decay_time"]["rotational"] > fric["dws"]["decay_time"]["translational"]
    assert len(fric["dws"]["decay_time_per_waiting_time"]["translational"]) == 3
    assert summary["parameters"]["dws"]["geometry"] == "backscattering"
    assert any("fit window" in n for n in summary["notes"])  # 0.5 s is beyond these short runs


def test_one_frictionless_run_skips_the_rotational_figure_with_a_reason(make_run, tmp_path):
    run = make_run("single", with_frames=False)
    summary = analyze(run, figures="phi,rmsd,fields")
    assert summary["out_dir"] == os.path.join(os.path.abspath(run), "analysis")
    assert set(summary["figures"]["written"]) == {"phi"}
    assert "frictionless" in summary["figures"]["skipped"]["rmsd"]
    assert "frames" in summary["figures"]["skipped"]["fields"]
    assert "frames" in summary["figures"]["skipped"]["profile"]
    g = summary["groups"][0]
    assert g["n_runs"] == 1 and g["final_phi"]["centers"]["error"] is None


def test_frames_only_run_computes_the_msd_from_frames(make_run):
    run = make_run("frames_only", with_msd=False, xmu=0.1, frames=16)
    summary = analyze(run, figures=["msd", "dws"])
    g = summary["groups"][0]
    assert g["msd_source"] == "frames"
    assert set(summary["figures"]["written"]) == {"msd", "dws"}
    assert g["msd_rmsd_ratio"] is not None


def test_cli_writes_and_bad_input_exits_2_with_one_line(make_run, tmp_path, capsys):
    run = make_run("cli")
    assert cli_main(["analyze", run, "--out", str(tmp_path / "o"), "--figures", "phi"]) == 0
    assert (tmp_path / "o" / "summary.json").exists()
    capsys.readouterr()

    def exit_code(argv):
        code = cli_main(argv)
        err = capsys.readouterr().err
        return code, err

    code, err = exit_code(["analyze", str(tmp_path / "nowhere")])
    assert code == 2 and err.count("\n") == 1 and "not found" in err
    bad = tmp_path / "corrupt"
    bad.mkdir()
    (bad / "trajectory.h5").write_bytes(b"this is not an HDF5 file" * 10)
    code, err = exit_code(["analyze", str(bad)])
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    code, err = exit_code(["analyze", run, "--figures", "phi,nonsense"])
    assert code == 2 and "nonsense" in err and err.count("\n") == 1
    empty = tmp_path / "empty"
    empty.mkdir()
    code, err = exit_code(["analyze", str(empty)])
    assert code == 2 and "trajectory.h5" in err


def test_the_taichigran_command_dispatches_analyze(make_run, tmp_path, capsys):
    cli = pytest.importorskip("taichigran.cli")
    run = make_run("via_cli")
    assert cli.main(["analyze", run, "--out", str(tmp_path / "c"), "--figures", "phi"]) == 0
    assert cli.main(["analyze", str(tmp_path / "missing")]) == 2
    assert capsys.readouterr().err.strip().count("\n") == 0


def test_a_one_layer_bed_reports_nan_phi_with_a_reason_and_no_warning(make_run, tmp_path):
    import warnings

    import h5py

    run = make_run("one_layer", with_msd=False)
    with h5py.File(os.path.join(run, "trajectory.h5"), "a") as f:
        for d in ("centers", "surfaces", "bulk", "core"):
            del f[f"observables/packing_fraction_{d}"]
        pos = f["particles/all/position/value"]
        flat = pos[...]
        flat[..., 2] = 70e-6 + f["particles/all/box/offset/value"][...][:, None, 2]  # every centre at z = R above the floor
        pos[...] = flat
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        summary = analyze(run, out_dir=tmp_path / "out", figures=["phi"])
    centers = summary["groups"][0]["final_phi"]["centers"]
    assert centers["mean"] is None and "one-layer" in centers["undefined"]
    assert summary["groups"][0]["final_phi"]["surfaces"]["mean"] > 0
    assert any("packing fraction (centers) undefined" in n for n in summary["notes"])
    assert "phi" in summary["figures"]["written"]
    with open(tmp_path / "out" / "summary.json") as fh:
        assert json.load(fh)["groups"][0]["final_phi"]["centers"]["undefined"] == centers["undefined"]


def test_experiment_overlay_on_figs_1_and_3_with_ratios_in_the_summary(make_run, tmp_path, capsys):
    runs = [make_run("fr1", xmu=0.1, seed=1, with_frames=False), make_run("fr2", xmu=0.1, seed=2, with_frames=False)]
    phi_csv, msd_csv = tmp_path / "phi.csv", tmp_path / "msd.csv"
    phi_csv.write_text("t_s,phi\n0.01,0.585\n0.05,0.595\n")
    msd_csv.write_text("lag_s,msd_m2\n1e-4,1e-15\n1e-2,1e-14\n")
    out = tmp_path / "a"
    code = cli_main(["analyze", *runs, "--out", str(out), "--figures", "phi,rmsd",
                     "--experiment-phi", str(phi_csv), "--experiment-msd", str(msd_csv)])
    assert code == 0
    with open(out / "summary.json") as fh:
        s = json.load(fh)
    assert set(s["figures"]["written"]) >= {"phi", "rmsd"}
    assert s["parameters"]["experiment"] == {"phi": str(phi_csv), "msd": str(msd_csv)}
    g = s["groups"][0]
    ex = g["experiment"]
    assert ex["lags"] == [1e-4, 1e-2] and ex["msd_exp"] == [1e-15, 1e-14] and ex["msd_frame"] == "container"
    # the ratios are the ensemble mean curves at the measured lags over the measured MSD
    from taichigran.analysis.exponents import msd_at_lag
    from taichigran.analysis.grouping import load_run

    import numpy as np

    m = [load_run(r).msd for r in runs]
    lags = m[0].lags
    mean_c = np.mean([x.get("translational_container")[0] for x in m], axis=0)
    mean_r = np.mean([x.get("rotational")[0] for x in m], axis=0)
    row = ex["at_waiting_times"][0]
    assert row["msd_sim_over_exp"][1] == pytest.approx(msd_at_lag(lags, mean_c, 1e-2) / 1e-14, rel=1e-9)
    assert row["rmsd_over_exp"][0] == pytest.approx(msd_at_lag(lags, mean_r, 1e-4) / 1e-15, rel=1e-9)
    # new keys of every group: lab-frame metrics, rMSD exponents, regimes of phi(t), phi per t_w
    assert len(g["msd_at_lag_lab"]) == len(g["msd_at_lag"]) and g["exponent_rotational"]
    assert g["phi_regimes"]["definition"] in ("core", "bulk", "centers")
    assert set(g["phi_at_waiting_times"][0]) == {"waiting_time", "centers", "surfaces", "bulk", "core"}


def test_a_malformed_experiment_file_is_a_one_line_exit_2(make_run, tmp_path, capsys):
    run = make_run("fl1", with_frames=False)
    bad = tmp_path / "bad.csv"
    bad.write_text("lag,msd\n0.1,1e-12\n")
    capsys.readouterr()
    assert cli_main(["analyze", run, "--out", str(tmp_path / "a"), "--experiment-msd", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "lacks the column 'lag_s'" in err


def test_the_velocity_field_window_in_time_steps(make_run, tmp_path):
    run = make_run("fr1", xmu=0.1)  # frames every 0.01 s, run.dt = 1e-7 s
    one = analyze([run], out_dir=tmp_path / "a", figures="fields", field_steps=200)
    assert "fields" in one["figures"]["written"] and one["parameters"]["field_steps"] == 200
    assert any("the last 200 steps (2e-05 s) hold one stored frame" in n for n in one["notes"])
    many = analyze([run], out_dir=tmp_path / "b", figures="fields", field_steps=300_000)  # 0.03 s: 4 frames
    assert not any("hold one stored frame" in n for n in many["notes"])
    with pytest.raises(Exception, match="field_steps must be >= 1"):
        analyze([run], out_dir=tmp_path / "c", figures="fields", field_steps=0)
