"""Every example in apps/examples runs as its header says and writes what it promises."""

import os
import subprocess
import sys

import numpy as np
import pytest

from taichigran.cli import main
from taichigran.io.h5md import TrajectoryReader

EXAMPLES = os.path.join(os.path.dirname(__file__), "..", "..", "apps", "examples")

#: the preset examples (``taichigran run apps/examples/NAME``)
PRESETS = ["taps.toml", "two_frequency.toml", "microgravity.toml", "parabolic_flight.toml"]
#: the Python examples (``python apps/examples/NAME``) and a line their output must contain
SCRIPTS = [("custom_motion.py", "container y offset")]


@pytest.mark.parametrize("name", PRESETS)
def test_a_preset_example_runs_and_writes_its_observables(tmp_path, capsys, name):
    out = tmp_path / "run"
    code = main(["run", os.path.join(EXAMPLES, name), "--out", str(out), "--quiet"])
    assert code == 0, capsys.readouterr().err
    with TrajectoryReader(str(out / "trajectory.h5")) as tr:
        assert tr.n_frames > 10
        offset = tr.observable("container_offset")
        phi = tr.observable("packing_fraction_centers")
    assert np.all(np.isfinite(phi.value))
    if name in ("taps.toml", "two_frequency.toml"):
        assert np.abs(offset.value).max() > 1e-5  # the container moved
    if name == "taps.toml":
        assert np.any(offset.value == 0.0)  # and rested between the taps


@pytest.mark.parametrize("name,expected", SCRIPTS)
def test_a_python_example_runs(name, expected):
    p = subprocess.run([sys.executable, os.path.join(EXAMPLES, name)], capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr[-2000:]
    assert expected in p.stdout
