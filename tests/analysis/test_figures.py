"""The figure functions draw from their typed entries and write PNG and PDF."""

import os

import numpy as np

from taichigran.analysis import figures as fg
from taichigran.analysis.figure_style import positive, waiting_time_colors


def _written(paths, stem):
    assert [os.path.basename(p) for p in paths] == [os.path.basename(stem) + ".png", os.path.basename(stem) + ".pdf"]
    assert all(os.path.getsize(p) > 5000 for p in paths)


def test_every_figure_draws_from_typed_entries(tmp_path):
    t = np.linspace(0, 1, 50)
    lags = np.logspace(-5, -1, 30)
    tws = np.array([0.0, 0.1, 0.3])
    msd = np.stack([(0.01 * lags) ** 2 / (1 + (0.01 * lags) ** 2 / c) for c in (1e-10, 5e-11, 2e-11)])
    phi = fg.PhiEntry(label="A", index=0, time=t, mean={"centers": 0.58 + 0.02 * t, "bulk": 0.6 + 0 * t},
                      error={"centers": 1e-3 + 0 * t}, n_runs=2)
    _written(fg.figure_packing_fraction([phi], str(tmp_path / "phi")), tmp_path / "phi")
    prof = fg.ProfileEntry(label="t = 0", height=np.linspace(0, 1e-3, 20), fraction=np.full(20, 0.6), diameter=1.4e-4,
                           plateau=(1e-4, 8e-4, 0.6), color="k")
    _written(fg.figure_profile([prof], str(tmp_path / "prof")), tmp_path / "prof")
    entry = fg.MSDEntry(label="A", index=0, lags=lags, waiting_times=tws, lab=msd, container=0.9 * msd)
    _written(fg.figure_msd([entry], str(tmp_path / "msd"), lindemann=(0.1 * 1.4e-4) ** 2), tmp_path / "msd")
    rot = fg.MSDRMSDEntry(label="A", kind="frictional", lags=lags, waiting_times=tws, msd=msd, rmsd=1e-2 * msd)
    inset = fg.PhiInset(time=t, phi=0.58 + 0.02 * t, kind="frictional", marker_times=tws, marker_phi=0.58 + 0.02 * tws)
    _written(fg.figure_msd_rmsd([rot], str(tmp_path / "rmsd"), inset=[inset]), tmp_path / "rmsd")
    points = [fg.ParameterPoint(phi=0.58 + 0.01 * k, msd=1e-10 / (k + 1), msd_error=None, alpha=0.5 / (k + 1),
                                alpha_error=0.01, gamma=0.6, frictional=False, ensemble=0, waiting_time=0.1 * k,
                                window=(0.5, None)) for k in range(3)]
    _written(fg.figure_parameter(points, str(tmp_path / "par"), 0.1, "fit", None), tmp_path / "par")
    g1 = fg.G1Entry(label="A", index=0, lags=lags, waiting_times=tws, g1={"translational": np.exp(-msd / 1e-11)})
    _written(fg.figure_dws([g1], str(tmp_path / "dws"), "backscattering"), tmp_path / "dws")


def test_style_helpers():
    x, y = positive([1.0, 2.0, -1.0, 3.0], [1.0, np.nan, 2.0, 0.0])
    np.testing.assert_array_equal(x, [1.0])
    np.testing.assert_array_equal(y, [1.0])
    light, dark = waiting_time_colors(2)
    assert sum(light[:3]) > sum(dark[:3])  # early light, late dark
