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
