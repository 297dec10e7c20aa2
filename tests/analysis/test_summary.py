"""Per-ensemble statistics on analytic MSD curves."""

import numpy as np
import pytest

from taichigran.analysis.dws import DWS
from taichigran.analysis.ensemble import EnsembleAverage
from taichigran.analysis.grouping import Ensemble, LoadedRun, RunParameters
from taichigran.analysis.summary import fit_window, fixed_lag, stat, summarize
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
    lag = fixed_lag(runs, 0.01, notes)
    assert lag == 0.01 and notes == []
    res = summarize(0, Ensemble(runs), EnsembleAverage(), lag, (None, None), DWS(wavelength=532e-9), notes)
    g = res.summary
    assert g["msd_frame"] == "container" and g["seeds"] == [1, 2] and g["msd_source"] == "on-the-fly"
    at = g["msd_at_lag"][0]
    assert at["mean"] == pytest.approx(0.5 * (0.01**2 + 0.02**2) * lag**2, rel=1e-6)
    assert at["n_runs"] == 2 and at["error"] > 0 and at["phi"] == pytest.approx(0.58)
    assert all(e["alpha"] == pytest.approx(2.0, abs=1e-9) for e in g["exponent"])
    np.testing.assert_allclose(res.msd.translational, 0.5 * (runs[0].msd.translational + runs[1].msd.translational))
    assert g["msd_rmsd_ratio"] is None and any("frictionless" in n for n in notes)
    assert set(res.g1.g1) == {"translational"} and res.g1.g1["translational"].shape == (2, 25)


def test_fixed_lag_falls_back_to_the_shortest_reach():
    lags, tws = np.logspace(-5, -1, 25), np.array([0.0, 0.05])
    notes = []
    assert fixed_lag([_run("r", _ballistic(0.01, lags, tws, 0.1), 1)], 0.1, notes) == pytest.approx(lags[lags <= 0.05][-1])
    assert "not reached" in notes[0]


def test_fit_window_and_stat():
    lags = np.logspace(-4, -2, 12)
    assert fit_window(lags, (1e-3, None)) == ((1e-3, None), None)
    used, note = fit_window(lags, (0.5, None))
    assert used == pytest.approx((1e-3, 1e-2)) and "last decade" in note
    assert stat([1.0, None, np.nan], EnsembleAverage()) == {"mean": 1.0, "error": None, "n_runs": 1}
    s = stat([1.0, 3.0], EnsembleAverage())
    assert s["mean"] == 2.0 and s["error"] == pytest.approx(1.0) and s["n_runs"] == 2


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
