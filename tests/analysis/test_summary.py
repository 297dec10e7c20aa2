"""Per-ensemble statistics on analytic MSD curves."""

import numpy as np
import pytest

from taichigran.analysis.dws import DWS
from taichigran.analysis.ensemble import EnsembleAverage
from taichigran.analysis.grouping import Ensemble, LoadedRun, RunParameters
from taichigran.analysis.summary import LAST_DECADE, last_decade, lags_in_window, stat, summarize
from taichigran.model.msd import MSDResults


class _Data:
    directory = "/runs/x"


def _run(label, msd, seed):
    return LoadedRun(data=_Data(), label=label, params=RunParameters(amplitude=2e-5, gamma=0.6, xmu=0.0, seed=seed),
                     key=("k",), diameter=1.4e-4, msd=msd)


def _ballistic(v, lags, tws, duration):
    curve = np.tile((v * lags) ** 2, (len(tws), 1))
    curve[tws[:, None] + lags[None, :] > duration] = np.nan
    return MSDResults(waiting_times=tws, lags=lags, packing_fraction=np.array([0.58, 0.59]),
                      means={"translational": curve, "translational_container": curve.copy()})


def test_ballistic_ensemble_has_exponent_2_and_msd_v2_lag2():
    lags, tws = np.logspace(-5, -1, 25), np.array([0.0, 0.05])
    runs = [_run(f"r{s}", _ballistic(v, lags, tws, 0.1), s) for s, v in ((1, 0.01), (2, 0.02))]
    notes = []
    lag = 0.01
    res = summarize(0, Ensemble(runs), EnsembleAverage(), lag, (None, None), DWS(wavelength=532e-9), notes)
    g = res.summary
    assert g["msd_frame"] == "container" and g["seeds"] == [1, 2] and g["msd_source"] == "on-the-fly"
    at = g["msd_at_lag"][0]
    assert at["mean"] == pytest.approx(0.5 * (0.01**2 + 0.02**2) * lag**2, rel=1e-6)
    assert at["n_runs"] == 2 and at["error"] > 0 and at["lag"] == lag
    assert all(e["alpha"] == pytest.approx(2.0, abs=1e-9) for e in g["exponent"])
    assert all(e["alpha"] == pytest.approx(2.0, abs=1e-9) and e["label"] == LAST_DECADE for e in g["exponent_last_decade"])
    np.testing.assert_allclose(res.msd.translational, 0.5 * (runs[0].msd.translational + runs[1].msd.translational))
    assert g["msd_rmsd_ratio"] is None and any("frictionless" in n for n in notes)
    assert set(res.g1.g1) == {"translational"} and res.g1.g1["translational"].shape == (2, 25)


def test_the_fixed_lag_is_the_requested_one_and_null_where_a_waiting_time_does_not_reach_it():
    """Runs of 0.1 s: t_w = 0 reaches the lag 0.1 s, t_w = 0.05 s does not (its longest lag is
    0.05 s): that entry is null with its reason, never the value at a shorter lag."""
    lags, tws = np.logspace(-5, -1, 25), np.array([0.0, 0.05])
    notes = []
    g = summarize(0, Ensemble([_run("r", _ballistic(0.01, lags, tws, 0.1), 1)]), EnsembleAverage(), 0.1, (None, None),
                  DWS(wavelength=532e-9), notes).summary
    first, second = g["msd_at_lag"]
    assert first["lag"] == 0.1 and first["mean"] == pytest.approx((0.01 * 0.1) ** 2, rel=1e-9)
    assert second["lag"] == 0.1 and second["mean"] is None and second["n_runs"] == 0
    top = lags[lags <= 0.05 + 1e-12][-1]
    assert second["reason"] == f"the lag 0.1 s is not reached at t_w = 0.05 s (longest lag {top:.3g} s)"
    assert any("not reached" in n for n in notes)


def test_a_short_ensemble_never_changes_the_numbers_of_a_long_one(make_run, tmp_path):
    """Two ensembles of different lengths analysed together: the long one reports the requested
    lag 0.1 s, exactly as when it is analysed alone; the short one is null there."""
    from taichigran.analysis.report import analyze

    long_run = make_run("long", frames=41, frame_interval=0.01)          # 0.4 s
    short_run = make_run("short", frames=6, frame_interval=0.01, amplitude=3e-5)  # 0.05 s
    both = analyze([long_run, short_run], out_dir=tmp_path / "both", figures=[])
    alone = analyze([long_run], out_dir=tmp_path / "alone", figures=[])
    by_label = {g["label"]: g for g in both["groups"]}
    long_g = next(g for g in both["groups"] if g["runs"][0].endswith("long"))
    short_g = next(g for g in both["groups"] if g["runs"][0].endswith("short"))
    assert len(by_label) == 2 and both["parameters"]["msd_lag"] == 0.1
    for key in ("msd_at_lag", "msd_at_lag_lab", "exponent", "exponent_last_decade"):
        assert long_g[key] == alone["groups"][0][key]
    assert [e["lag"] for e in long_g["msd_at_lag"]] == [0.1, 0.1, 0.1]
    assert all(e["mean"] is not None for e in long_g["msd_at_lag"])
    assert all(e["mean"] is None and "not reached" in e["reason"] for e in short_g["msd_at_lag"])


def test_the_paper_window_exponent_is_null_where_it_cannot_be_fitted_and_the_fallback_has_its_own_key():
    """Lags up to 0.1 s: no lag in dt >= 0.5 s, so the paper-window exponent is null (with its
    reason); the last decade of lags reached, [0.01, 0.1] s, is reported under its own key."""
    lags, tws = np.logspace(-5, -1, 25), np.array([0.0])
    msd = MSDResults(waiting_times=tws, lags=lags, means={"translational": np.tile(1e-6 * lags**0.7, (1, 1))})
    notes = []
    g = summarize(0, Ensemble([_run("r", msd, 1)]), EnsembleAverage(), 0.1, (0.5, None), DWS(wavelength=532e-9),
                  notes).summary
    paper, decade = g["exponent"][0], g["exponent_last_decade"][0]
    assert paper["alpha"] is None and paper["window"] == [0.5, None] and "fewer than 3" in paper["reason"]
    assert decade["label"] == LAST_DECADE and decade["window"] == pytest.approx([0.01, 0.1])
    assert decade["alpha"] == pytest.approx(0.7, abs=1e-9) and decade["n_points"] == 7
    assert g["exponent_lab"] == g["exponent"]  # lab-only run
    assert any("exponent*_last_decade" in n for n in notes)


def test_window_helpers_and_stat():
    lags = np.logspace(-4, -2, 12)
    assert lags_in_window(lags, (1e-3, None)) == 6 and lags_in_window(lags, (0.5, None)) == 0
    assert last_decade(lags) == pytest.approx((1e-3, 1e-2)) and last_decade([]) is None
    assert stat([1.0, None, np.nan], EnsembleAverage()) == {"mean": 1.0, "error": None, "n_runs": 1}
    s = stat([1.0, 3.0], EnsembleAverage())
    assert s["mean"] == 2.0 and s["error"] == pytest.approx(1.0) and s["n_runs"] == 2


def test_each_rotational_form_has_its_exponents_and_ratios():
    """The paper's scalar rMSD ~ dt^2 (a steady spin), the vector form ~ dt^1 (a random walk of
    the rotation vector), a body point's displacement saturating; the MSD ballistic (v dt)^2 with
    the same prefactor as the scalar rMSD in the ballistic range: ballistic ratio 1."""
    lags, tws = np.logspace(-4, 0, 41), np.array([0.0])
    msd = np.tile((0.01 * lags) ** 2, (1, 1))
    scalar = np.tile((0.01 * lags) ** 2, (1, 1))
    vector = np.tile(1e-10 * lags, (1, 1))
    body = np.tile(1e-10 * (1 - np.exp(-lags / 1e-3)), (1, 1))
    runs = [LoadedRun(data=_Data(), label="r", params=RunParameters(amplitude=3e-5, gamma=1.21, xmu=0.1, seed=1),
                      key=("k",), diameter=1.4e-4,
                      msd=MSDResults(waiting_times=tws, lags=lags, means={"translational": msd, "rotational": scalar,
                                                                         "rotational_vector": vector, "body_point": body}))]
    g = summarize(0, Ensemble(runs), EnsembleAverage(), 0.1, (0.1, None), DWS(wavelength=532e-9), []).summary
    rot = g["rotation"]
    assert set(rot) == {"rotational", "rotational_vector", "body_point"}
    assert rot["rotational"]["exponent"][0]["alpha"] == pytest.approx(2.0, abs=1e-9)
    assert rot["rotational_vector"]["exponent"][0]["alpha"] == pytest.approx(1.0, abs=1e-9)
    assert abs(rot["body_point"]["exponent"][0]["alpha"]) < 1e-3
    assert g["exponent_rotational"] == rot["rotational"]["exponent"]
    assert rot["rotational"]["ballistic_ratio"]["median"] == pytest.approx(1.0, rel=1e-9)
    assert rot["rotational_vector"]["msd_ratio_at_lag"][0]["mean"] == pytest.approx((0.01 * 0.1) ** 2 / 1e-11, rel=1e-6)
    assert g["msd_rmsd_ratio"]["at_lag"] == rot["rotational"]["msd_ratio_at_lag"]


def test_lab_and_container_frames_and_rotational_exponents_are_reported_apart():
    """Container frame: ballistic (alpha 2); lab frame: the container's oscillation added (a
    different MSD at the lag); rMSD ~ dt^1.5 (superdiffusive) -> its own exponent."""
    lags, tws = np.logspace(-4, 0, 41), np.array([0.0, 0.5])
    cont = np.tile((0.01 * lags) ** 2, (2, 1))
    lab = cont + 9e-10 * np.sin(2 * np.pi * 100 * lags) ** 2 + 1e-12  # + the container's (A sin)^2
    rot = np.tile(1e-9 * lags**1.5, (2, 1))
    for c in (cont, lab, rot):
        c[tws[:, None] + lags[None, :] > 1.0 + 1e-12] = np.nan
    runs = []
    for s in (1, 2):
        msd = MSDResults(waiting_times=tws, lags=lags, packing_fraction=np.array([0.58, 0.6]),
                         means={"translational": lab * s, "translational_container": cont * s, "rotational": rot * s})
        runs.append(LoadedRun(data=_Data(), label=f"r{s}", params=RunParameters(amplitude=3e-5, gamma=1.21, xmu=0.1, seed=s),
                              key=("k",), diameter=1.4e-4, msd=msd))
    res = summarize(0, Ensemble(runs), EnsembleAverage(), 0.1, (0.01, None), DWS(wavelength=532e-9), [])
    g = res.summary
    assert g["msd_frame"] == "container"
    assert g["exponent"][0]["alpha"] == pytest.approx(2.0, abs=1e-9)
    assert g["msd_at_lag"][0]["mean"] == pytest.approx(1.5 * (0.01 * 0.1) ** 2, rel=1e-6)
    lab_at = np.exp(np.interp(np.log(0.1), np.log(lags), np.log(lab[0])))
    assert g["msd_at_lag_lab"][0]["mean"] == pytest.approx(1.5 * lab_at, rel=1e-9)
    from taichigran.analysis.exponents import PowerLawFit

    expect = PowerLawFit((0.01, None), min_points=3).compute(lags, lab[0]).alpha
    assert g["exponent_lab"][0]["alpha"] == pytest.approx(expect, rel=1e-9) and abs(expect - 2.0) > 1e-4
    assert [e["alpha"] for e in g["exponent_rotational"]] == pytest.approx([1.5, 1.5], abs=1e-9)


def test_a_frictionless_lab_only_run_reports_the_lab_frame_under_both_keys():
    lags, tws = np.logspace(-5, -1, 25), np.array([0.0])
    curve = np.tile((0.01 * lags) ** 2, (1, 1))
    runs = [_run("r1", MSDResults(waiting_times=tws, lags=lags, packing_fraction=np.array([0.58]),
                                  means={"translational": curve}), 1)]
    g = summarize(0, Ensemble(runs), EnsembleAverage(), 0.01, (None, None), DWS(wavelength=532e-9), []).summary
    assert g["msd_frame"] == "lab" and g["msd_at_lag_lab"] == g["msd_at_lag"] and g["exponent_rotational"] is None
    assert g["rotation"] is None
