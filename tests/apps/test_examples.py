"""Every example in apps/examples runs as its header says (a preset with ``taichigran run``, a
script with python) and writes what it promises."""

import os
import subprocess
import sys

import numpy as np
import pytest

from taichigran.io.h5md import TrajectoryReader

EXAMPLES_DIR = os.path.join(os.path.dirname(__file__), "..", "..", "apps", "examples")


def check_drag(out, log):
    """The drag hook was compiled in and recorded; the bed is shaken to the end."""
    assert "done: 20000 shaking steps" in log
    assert (out / "hooks" / "drag.py").exists()
    with TrajectoryReader(out) as tr:
        assert [c["name"] for c in tr.code()] == ["hooks.drag"]
        assert tr.n_frames == 5


def check_observable(out, log):
    with TrajectoryReader(out) as tr:
        top, highest = tr.observable("bed_top"), tr.observable("highest_top")
        bed = tr.frame(-1)
    assert top.unit == "m" and len(top.step) == 21
    expected = np.quantile(bed.position[:, 2] + tr.radius - bed.box_offset[2], 0.95)
    assert top.value[-1] == pytest.approx(expected, rel=1e-12)
    # the kernel's maximum over the engine's rows (spatial order) is the numpy one over the ids'
    assert highest.unit == "m" and list(highest.step) == list(top.step) and highest.step[-1] == bed.step
    assert highest.value[-1] == np.max(bed.position[:, 2] + tr.radius) - bed.box_offset[2]
    assert np.all(highest.value > top.value)


def check_motion(moves=False, rests=False):
    """The run has finite packing fractions; the container moved (more than 10 um) and, for
    taps, rested between the taps (an offset exactly 0)."""
    def check(out, log):
        with TrajectoryReader(out) as tr:
            assert tr.n_frames > 10
            offset = tr.observable("container_offset")
            phi = tr.observable("packing_fraction_centers")
        assert np.all(np.isfinite(phi.value))
        if moves:
            assert np.abs(offset.value).max() > 1e-5
        if rests:
            assert np.any(offset.value == 0.0)
    return check


#: preset example -> the check of its run directory and log.txt
PRESETS = {
    "drag.toml": check_drag,
    "observable.toml": check_observable,
    "taps.toml": check_motion(moves=True, rests=True),
    "two_frequency.toml": check_motion(moves=True),
    "microgravity.toml": check_motion(),
    "parabolic_flight.toml": check_motion(),
}

#: Python example -> (arguments, a line its log.txt (given an output directory) or stdout must contain)
SCRIPTS = {
    "steering.py": (True, "steering: amplitude halved"),
    "custom_motion.py": (False, "container y offset"),
}


@pytest.mark.parametrize("example", sorted(PRESETS))
def test_a_preset_example_runs(example, tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "taichigran", "run", os.path.join(EXAMPLES_DIR, example), "--out", str(out),
           "--quiet", "--no-analyze"]
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    PRESETS[example](out, (out / "log.txt").read_text())


@pytest.mark.parametrize("example", sorted(SCRIPTS))
def test_a_python_example_runs(example, tmp_path):
    takes_out, expected = SCRIPTS[example]
    out = tmp_path / "run"
    cmd = [sys.executable, os.path.join(EXAMPLES_DIR, example)] + ([str(out)] if takes_out else [])
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    text = (out / "log.txt").read_text() if takes_out else proc.stdout
    assert expected in text
    if example == "steering.py":
        assert "stopped at shaking step 15000" in text
