"""The analysis never imports Taichi, and the plot() methods draw headless."""

import subprocess
import sys

import numpy as np


def test_analysis_and_its_readers_do_not_import_taichi(make_run):
    run = make_run("no_taichi", frames=4)
    code = (
        "import sys\n"
        "from taichigran.analysis.report import analyze\n"
        "from taichigran.analysis import frames_from_lammps_dump, RunData\n"
        f"RunData({run!r}).frames()\n"
        f"analyze({run!r}, figures=[])\n"
        "assert 'taichi' not in sys.modules, 'taichi was imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_io_config_and_model_import_neither_taichi_nor_the_analysis():
    code = (
        "import sys\n"
        "import taichigran.config, taichigran.model.msd, taichigran.model.box, taichigran.io.h5md\n"
        "bad = [m for m in sys.modules if m == 'taichi' or m.startswith('taichigran.analysis')]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_plot_methods_draw_on_headless_axes():
    from taichigran.analysis import MSD, DWS, EnsembleAverage, LocalExponent, PackingFraction, VelocityField

    rng = np.random.default_rng(0)
    times = 1e-3 * np.arange(20)
    pos = np.cumsum(rng.normal(0, 1e-6, (20, 30, 3)), axis=0) + 1e-3
    m = MSD(waiting_times=[0.0, 0.005]).compute(times, pos)
    ax = m.plot()
    assert len(ax.lines) == 2 and "MSD" in ax.get_ylabel()
    assert len(LocalExponent().compute(m.lag_times, m.msd[0]).plot().lines) == 1
    assert len(DWS(wavelength=532e-9).compute(m.lag_times, m.msd).plot().lines) == 2
    assert PackingFraction().compute(pos[0], np.full(30, 1e-6)).plot().get_xlabel().startswith("solid")
    f = VelocityField(bins=4).compute(pos, rng.normal(size=pos.shape), rng.normal(size=pos.shape))
    for kind in ("velocity", "angular", "omega_y"):
        assert f.plot(kind=kind).get_xlabel() == "$x$ [mm]"
    assert len(EnsembleAverage().compute(rng.normal(size=(5, 10))).plot(np.arange(10)).lines) == 1
