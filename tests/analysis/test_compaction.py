"""The regimes I/II/III of phi(t) on synthetic compaction curves."""

import numpy as np
import pytest

from taichigran.analysis.compaction import CompactionRegimes
from taichigran.errors import InputError


def _piecewise(t, t1=0.3, t2=3.0, s1=0.02, s2=0.004):
    """phi rising by s1 per decade of t up to t1, s2 per decade to t2, flat after."""
    x, x1, x2 = np.log10(t), np.log10(t1), np.log10(t2)
    return 0.58 + s1 * (np.minimum(x, x1) - x[0]) + s2 * np.clip(x - x1, 0, x2 - x1)


def test_boundaries_of_a_three_regime_curve():
    t = np.logspace(-2, 1.5, 200)
    reg = CompactionRegimes().compute(t, _piecewise(t))
    assert reg.densifies
    # the slope falls below s_max/2 at the first break, below s_max/10 at the second
    # (the slope fit spans +-0.2 decades: a boundary is found within that of the break)
    assert reg.boundary_I_II == pytest.approx(0.3, rel=0.15)
    assert reg.boundary_II_III == pytest.approx(3.0, rel=0.15)
    # the same on a linear time grid (recorded observables), from t = 0
    t_lin = np.linspace(0.0, 30.0, 3001)
    lin = CompactionRegimes().compute(t_lin, _piecewise(np.maximum(t_lin, 1e-3)))
    assert lin.boundary_I_II == pytest.approx(0.3, rel=0.15) and lin.boundary_II_III == pytest.approx(3.0, rel=0.15)
    assert reg.regime_at(0.05) == "I" and reg.regime_at(1.0) == "II" and reg.regime_at(20.0) == "III"
    d = reg.as_dict()
    assert d["final_regime"] == "III" and d["max_slope_per_decade"] == pytest.approx(0.02, rel=0.05)


def test_a_curve_still_in_regime_two_and_one_that_never_densifies():
    t = np.logspace(-2, 0.2, 120)  # ends before the second break
    reg = CompactionRegimes().compute(t, _piecewise(t))
    assert reg.boundary_I_II is not None and reg.boundary_II_III is None
    assert reg.as_dict()["final_regime"] == "II"
    flat = CompactionRegimes().compute(t, 0.6 + 1e-4 * np.sin(30 * t))
    assert not flat.densifies and flat.regime_at(0.1) == "III" and flat.boundary_I_II is None


def test_bad_input():
    with pytest.raises(InputError, match="at least 3 points"):
        CompactionRegimes().compute([0.0, 1.0], [0.5, 0.6])
    with pytest.raises(InputError, match="0 < slow < fast < 1"):
        CompactionRegimes(fast=0.1, slow=0.5)


def test_period_means_average_whole_periods_and_keep_the_settled_start():
    from taichigran.analysis.compaction import period_means

    t = np.arange(0, 0.0501, 0.001)  # 1 ms samples, 10 ms period
    y = 0.6 + 0.01 * np.sin(2 * np.pi * 100 * t) + 0.1 * t
    tb, mb = period_means(t, y, 0.01)
    assert tb[0] == 0.0 and mb[0] == y[0]
    np.testing.assert_allclose(tb[1:], [0.01, 0.02, 0.03, 0.04, 0.05])
    # the sine averages out over a whole period: the block (0, 10 ms] holds t = 1..10 ms
    np.testing.assert_allclose(mb[1], np.mean(y[1:11]), rtol=0, atol=1e-15)
    np.testing.assert_allclose(mb[1], 0.6 + 0.1 * np.mean(t[1:11]), atol=1e-12)
    t2, m2 = period_means(t, y, None)
    np.testing.assert_array_equal(t2, t) and np.testing.assert_array_equal(m2, y)


def test_resolution_measures_the_step_of_a_counting_definition():
    """A curve that flips between two levels 0.003 apart from one period to the next (one sphere
    in or out of a small counting region) resolves ~0.003; a smooth one resolves its noise."""
    from taichigran.analysis.compaction import resolution

    rng = np.random.default_rng(0)
    t = np.arange(0, 2.0, 0.01) + 0.01  # one sample per 10 ms period
    stepped = 0.640 + 0.003 * rng.integers(0, 2, len(t))
    smooth = 0.620 + 1e-4 * rng.standard_normal(len(t))
    r_step, r_smooth = resolution(t, stepped, 0.01), resolution(t, smooth, 0.01)
    assert 0.0015 < r_step < 0.006
    assert 5e-5 < r_smooth < 2e-4


def test_the_regimes_use_the_first_definition_that_resolves_the_minimum_gain():
    """core flips by 0.003 from one period to the next (coarser than half the 0.002 minimum gain)
    and shows no trend; bulk is smooth and densifies by 0.004: the regimes are located in bulk, and the summary says why."""
    from taichigran.analysis.summary import PhiCurves, _phi_regimes

    class _P:
        frequency = 100.0

    class _R:
        params = _P()

    rng = np.random.default_rng(3)
    t = np.arange(0, 1.0, 0.001)
    bulk = 0.620 + 0.004 * np.log10(1 + t / 0.01) / np.log10(1 + 1.0 / 0.01) + 2e-5 * rng.standard_normal(len(t))
    core = 0.640 + 0.003 * np.repeat(rng.integers(0, 2, len(t) // 10 + 1), 10)[:len(t)]  # a sphere in or out, per period
    phi = PhiCurves(time=t, mean={"core": core, "bulk": bulk, "centers": bulk + 0.1}, error={}, period=0.01)
    out = _phi_regimes(phi, [_R()])
    assert out["definition"] == "bulk" and out["period_averaged"] is True
    assert out["resolution"]["core"] > 0.001 and out["resolution"]["bulk"] < 1e-4
    assert "resolving half the minimum gain" in out["choice"]
    assert out["densifies"] is True and out["gain"] == pytest.approx(0.004, abs=5e-4)


def test_the_gain_runs_from_the_bed_at_rest_so_a_lift_off_that_recovers_is_no_densification():
    """A settled bed at 0.62 (t = 0) whose first periods read 0.61 (lifted off by the shaking) and
    which returns to 0.62 has gained nothing; the same curve with 0.625 at the end has gained 0.005."""
    t = np.concatenate([[0.0], np.linspace(0.01, 1.0, 100)])
    recover = np.concatenate([[0.62], 0.62 - 0.01 * np.exp(-t[1:] / 0.05)])
    flat = CompactionRegimes().compute(t, recover)
    assert flat.as_dict()["gain"] == pytest.approx(0.0, abs=1e-6) and not flat.densifies
    assert CompactionRegimes().compute(t[1:], recover[1:]).densifies  # from the lifted first point it would
    rise = CompactionRegimes().compute(t, recover + 0.005 * t / t[-1])
    assert rise.as_dict()["gain"] == pytest.approx(0.005, abs=1e-6) and rise.densifies
