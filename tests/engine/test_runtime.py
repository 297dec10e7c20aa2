"""Taichi initialization (taichigran.engine.runtime): the quick compilation gives the same run."""

import os
import subprocess
import sys

import numpy as np

from support.hdf5 import h5_tree
from support.tiny_run import write_tiny


def run(folder, out, quick, **env_over):
    """The tiny run into out; returns (its log, its stderr)."""
    env = dict(os.environ, TAICHIGRAN_QUICK_COMPILE="1" if quick else "0", **env_over)
    cmd = [sys.executable, "-m", "taichigran", "run", str(folder / "tiny.toml"), "--out", str(out), "--quiet",
           "--no-analyze"]
    proc = subprocess.run(cmd, cwd=folder, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return (out / "log.txt").read_text(), proc.stderr


def test_quick_compilation_gives_bitwise_the_same_trajectory(tmp_path):
    write_tiny(tmp_path)
    log_full, _ = run(tmp_path, tmp_path / "full", quick=False)
    log_quick, _ = run(tmp_path, tmp_path / "quick", quick=True)
    assert "TAICHIGRAN_QUICK_COMPILE is set" in log_quick and "TAICHIGRAN_QUICK_COMPILE" not in log_full
    full, quick = h5_tree(tmp_path / "full" / "trajectory.h5", "particles"), h5_tree(tmp_path / "quick" / "trajectory.h5", "particles")
    assert full.keys() == quick.keys() and "all/position/value" in full
    for name in full:
        assert np.array_equal(full[name], quick[name]), name


def test_a_locked_offline_cache_is_skipped_quietly(tmp_path):
    """Taichi's offline cache held by another run (here a lock file left behind): Taichi skips
    the cache and warns; the run prints none of it (our errors stay one line) and its trajectory
    is bitwise that of a run with a free cache."""
    write_tiny(tmp_path)
    locked, free = tmp_path / "locked-cache", tmp_path / "free-cache"
    locked.mkdir()
    (locked / "ticache.lock").write_text("")
    run(tmp_path, tmp_path / "free", quick=True, TI_OFFLINE_CACHE_FILE_PATH=str(free))
    _, err = run(tmp_path, tmp_path / "locked", quick=True, TI_OFFLINE_CACHE_FILE_PATH=str(locked))
    assert "Lock" not in err and "[W " not in err, err[-2000:]
    a = h5_tree(tmp_path / "free" / "trajectory.h5", "particles")
    b = h5_tree(tmp_path / "locked" / "trajectory.h5", "particles")
    assert a.keys() == b.keys() and "all/position/value" in a
    for name in a:
        assert np.array_equal(a[name], b[name]), name
