"""Every example in apps/examples runs as its docstring says (a preset with ``taichigran run``, a
script with python), and writes what it promises."""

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
        top = tr.observable("bed_top")
        bed = tr.frame(-1)
    assert top.unit == "m" and len(top.step) == 21
    expected = np.quantile(bed.position[:, 2] + tr.radius - bed.box_offset[2], 0.95)
    assert top.value[-1] == pytest.approx(expected, rel=1e-12)


def check_steering(out, log):
    assert "steering: amplitude halved" in log and "stopped at shaking step 15000" in log


#: example file -> the check of its run directory and log.txt
EXAMPLES = {
    "drag.toml": check_drag,
    "observable.toml": check_observable,
    "steering.py": check_steering,
}


@pytest.mark.parametrize("example", sorted(EXAMPLES))
def test_example_runs(example, tmp_path):
    path = os.path.join(EXAMPLES_DIR, example)
    out = tmp_path / "run"
    if example.endswith(".toml"):
        cmd = [sys.executable, "-m", "taichigran", "run", path, "--out", str(out), "--quiet", "--no-analyze"]
    else:
        cmd = [sys.executable, path, str(out)]
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    EXAMPLES[example](out, (out / "log.txt").read_text())
