"""The experiment CSV files: the format, its errors, and the ratios simulation / experiment."""

import numpy as np
import pytest

from taichigran.analysis.experiment import ratios_at_experiment_lags, read_experiment_csv
from taichigran.errors import InputError


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_reads_the_documented_format(tmp_path):
    p = _write(tmp_path, "phi.csv", "# measured by DWS\nt_s,phi,sigma\n10,0.601,0.001\n\n1,0.59,0.002\n")
    c = read_experiment_csv(p, "phi")
    np.testing.assert_array_equal(c.x, [1.0, 10.0])  # sorted by time; extra column ignored
    np.testing.assert_array_equal(c.y, [0.59, 0.601])
    m = read_experiment_csv(_write(tmp_path, "msd.csv", "msd_m2,lag_s\n1e-12,0.01\n4e-12,0.1\n"), "msd")
    np.testing.assert_array_equal(m.x, [0.01, 0.1])


@pytest.mark.parametrize("text, message", [
    ("", "empty"),
    ("time,phi\n1,0.6\n", "lacks the column 't_s'"),
    ("t_s,phi\n1,zero\n", "line 2: expected numbers"),
    ("t_s,phi\n1\n", "line 2: expected numbers"),
    ("t_s,phi\n1,nan\n", "line 2: t_s and phi must be finite"),
    ("t_s,phi\n1,1.6\n", "phi must lie in"),
    ("t_s,phi\n", "no data rows"),
])
def test_malformed_phi_files_are_one_line_errors(tmp_path, text, message):
    with pytest.raises(InputError, match=message) as err:
        read_experiment_csv(_write(tmp_path, "bad.csv", text), "phi")
    assert "\n" not in str(err.value) and "--experiment-phi" in str(err.value)


def test_malformed_msd_files_and_missing_files(tmp_path):
    with pytest.raises(InputError, match="line 3: lag_s and msd_m2 must be positive"):
        read_experiment_csv(_write(tmp_path, "m.csv", "lag_s,msd_m2\n0.1,1e-12\n0,1e-12\n"), "msd")
    with pytest.raises(InputError, match="no such file"):
        read_experiment_csv(tmp_path / "none.csv", "msd")


def test_ratios_at_the_experiment_lags(tmp_path):
    exp = read_experiment_csv(_write(tmp_path, "m.csv", "lag_s,msd_m2\n1e-3,1e-14\n1e-2,1e-13\n10,1e-12\n"), "msd")
    lags = np.logspace(-4, 0, 41)
    msd = np.stack([1e-8 * lags, 2e-8 * lags])  # ~dt: exact under log-log interpolation
    rmsd = 1e-4 * msd
    out = ratios_at_experiment_lags(exp, lags, [0.0, 1.0], msd, rmsd)
    assert out[0]["msd_sim_over_exp"][:2] == pytest.approx([1e-8 * 1e-3 / 1e-14, 1e-8 * 1e-2 / 1e-13], rel=1e-9)
    assert out[1]["msd_sim_over_exp"][0] == pytest.approx(2e-8 * 1e-3 / 1e-14, rel=1e-9)
    assert out[0]["rmsd_over_exp"][1] == pytest.approx(1e-4 * 1e-8 * 1e-2 / 1e-13, rel=1e-9)
    assert out[0]["msd_sim_over_exp"][2] is None  # 10 s: beyond the simulated lags
    assert ratios_at_experiment_lags(exp, lags, [0.0], msd[:1])[0]["rmsd_over_exp"] is None
