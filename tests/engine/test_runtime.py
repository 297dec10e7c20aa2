"""Taichi initialization (taichigran.engine.runtime): the quick compilation gives the same run."""

import os
import subprocess
import sys

import h5py
import numpy as np

from support.tiny_run import write_tiny


def run(folder, out, quick):
    env = dict(os.environ, TAICHIGRAN_QUICK_COMPILE="1" if quick else "0")
    cmd = [sys.executable, "-m", "taichigran", "run", str(folder / "tiny.toml"), "--out", str(out), "--quiet",
           "--no-analyze"]
    proc = subprocess.run(cmd, cwd=folder, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return (out / "log.txt").read_text()


def particle_data(path):
    out = {}
    with h5py.File(path, "r") as f:
        f["particles"].visititems(lambda name, obj: out.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None)
    return out


def test_quick_compilation_gives_bitwise_the_same_trajectory(tmp_path):
    write_tiny(tmp_path)
    log_full = run(tmp_path, tmp_path / "full", quick=False)
    log_quick = run(tmp_path, tmp_path / "quick", quick=True)
    assert "TAICHIGRAN_QUICK_COMPILE is set" in log_quick and "TAICHIGRAN_QUICK_COMPILE" not in log_full
    full, quick = particle_data(tmp_path / "full" / "trajectory.h5"), particle_data(tmp_path / "quick" / "trajectory.h5")
    assert full.keys() == quick.keys() and "all/position/value" in full
    for name in full:
        assert np.array_equal(full[name], quick[name]), name
