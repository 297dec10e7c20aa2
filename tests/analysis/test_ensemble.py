"""Ensemble means and bands: the standard error shrinks as 1/sqrt(runs)."""

import numpy as np
import pytest

from taichigran.analysis import EnsembleAverage, common_time_grid


def test_band_shrinks_as_one_over_sqrt_runs():
    rng = np.random.default_rng(7)
    truth = np.linspace(0.58, 0.60, 500)
    sigma = 0.003
    runs = (4, 16, 64)
    var = []
    for r in runs:
        curves = truth + sigma * rng.standard_normal((r, truth.size))
        avg = EnsembleAverage().compute(curves)
        # the mean is within a few standard errors of the truth
        assert np.mean(np.abs(avg.mean - truth) / avg.error) < 1.2
        var.append(np.mean(np.asarray(avg.error) ** 2))
        assert var[-1] * r == pytest.approx(sigma**2, rel=0.1)
    slope = np.polyfit(np.log(runs), np.log(var), 1)[0]
    assert slope == pytest.approx(-1.0, abs=0.05)


def test_bootstrap_agrees_with_the_standard_error_and_nans_are_skipped():
    rng = np.random.default_rng(8)
    curves = 1.0 + 0.1 * rng.standard_normal((20, 300))
    se = EnsembleAverage().compute(curves)
    bs = EnsembleAverage(error="bootstrap", n_bootstrap=400, seed=1).compute(curves)
    # bootstrap estimates s sqrt((R-1)/R) / sqrt(R)
    ratio = np.mean(bs.error) / np.mean(se.error)
    assert ratio == pytest.approx(np.sqrt(19 / 20), rel=0.05)
    curves[:5, -1] = np.nan
    avg = EnsembleAverage().compute(curves)
    assert avg.n_runs[-1] == 15 and np.isfinite(avg.mean[-1])
    one = EnsembleAverage().compute(curves[:1])
    assert np.all(np.isnan(one.error))


def test_common_time_grid_interpolates_onto_the_overlap():
    t1 = np.linspace(0, 1, 11)
    t2 = np.linspace(0.05, 1.2, 24)
    grid, values = common_time_grid([(t1, 2 * t1), (t2, 2 * t2)])
    assert grid[0] == pytest.approx(0.1) and grid[-1] == pytest.approx(1.0)
    np.testing.assert_allclose(values, np.stack([2 * grid, 2 * grid]), rtol=1e-12)
