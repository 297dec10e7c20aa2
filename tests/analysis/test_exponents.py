"""Power-law fits, the MSD at a fixed lag, the Lindemann line."""

import numpy as np
import pytest

from taichigran.analysis import LocalExponent, PowerLawFit, Regimes, lindemann_msd, msd_at_lag


def test_fit_in_a_window_with_uncertainty():
    rng = np.random.default_rng(3)
    lags = np.logspace(-3, 1, 41)
    msd = 2e-12 * lags**0.4 * np.exp(0.05 * rng.standard_normal(lags.size))
    fit = PowerLawFit(window=(0.5, None)).compute(lags, msd)
    assert fit.n_points == np.sum(lags >= 0.5)
    # the standard error covers the truth and is of the expected size sigma/sqrt(Sxx)
    x = np.log(lags[lags >= 0.5])
    expected_err = 0.05 / np.sqrt(np.sum((x - x.mean()) ** 2))
    assert fit.alpha_error == pytest.approx(expected_err, rel=0.5)
    assert abs(fit.alpha - 0.4) < 3 * fit.alpha_error
    # too few points: NaN
    assert np.isnan(PowerLawFit(window=(20, None)).compute(lags, msd).alpha)


def test_msd_at_a_fixed_lag_and_the_lindemann_line():
    lags = np.logspace(-3, 0, 31)
    msd = 3e-12 * lags**1.5
    assert msd_at_lag(lags, msd, 0.1) == pytest.approx(3e-12 * 0.1**1.5, rel=1e-9)
    assert msd_at_lag(lags, msd, 0.123) == pytest.approx(3e-12 * 0.123**1.5, rel=1e-9)  # log-log exact for a power law
    assert np.isnan(msd_at_lag(lags, msd, 5.0))
    assert lindemann_msd(140e-6) == pytest.approx((14e-6) ** 2)


def test_local_exponent_of_a_crossover_and_the_regimes():
    lags = np.logspace(-6, 1, 71)
    cage, diff, v = 1e-12, 1e-12, 0.02
    b = (v * lags) ** 2
    msd = b / (1 + b / cage) + 6 * diff * lags
    alpha = LocalExponent().compute(lags, msd).alpha
    assert alpha[0] == pytest.approx(2.0, abs=0.02)
    assert alpha[-1] == pytest.approx(1.0, abs=0.05)
    reg = Regimes().compute(lags, msd)
    assert reg.ballistic_range[0] == lags[0]
    assert reg.diffusive_range[1] == lags[-1]
    lo, hi = reg.caged_range
    assert lo < reg.plateau_lag < hi
    assert reg.plateau == pytest.approx(cage, rel=0.5)
    assert set(reg.as_dict()) == {"ballistic", "caged", "diffusive", "plateau_msd", "plateau_lag"}
