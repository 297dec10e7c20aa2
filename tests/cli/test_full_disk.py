"""A full disk: every command that writes says so in one line naming the file and the cause,
never a traceback or a crash, and loses nothing written before. A run stops with exit 3, naming
its last good checkpoint, the checkpoint's time and the ``resume`` command; a sweep member ends
the same way; the analysis and the exports exit 2 and leave no partial output. Once there is room
again, the resume gives bitwise the datasets of a run that never stopped.

Two ways: a small filesystem (a tmpfs, where this process may mount one: root on Linux; the test
skips elsewhere), and a write failure simulated at HDF5's flush (always)."""

import errno
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest

from taichigran.cli import main
from taichigran.io.h5md.writer import RESERVE_SUFFIX

from support.hdf5 import h5_tree

PRESET = """
[particles]
count = 60
[box]
size = [0.0008, 0.0008, 0.0008]
[run]
dt = 1e-6
threads = 1
[settle]
max_time = 0.2
[shaking]
duration = 0.01
[output]
frame_interval = 0.00025
observable_interval = 0.00025
msd_waiting_times = [0.0]
msd_per_particle_lags = [0.0005]
checkpoint_every = 0.0
analyze = false
"""
# The run above ends with a 91 kB checkpoint.h5 and a 267 kB trajectory.h5; while it writes it
# also holds a 269 kB space reserve, and two checkpoints exist for a moment: on 600 kB it stops
# about half way through its frames.
DISK = "600k"
FULL = "No space left on device"


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The run made without interruption, on an ordinary disk."""
    folder = tmp_path_factory.mktemp("uninterrupted")
    preset = folder / "fd.toml"
    preset.write_text(PRESET)
    assert main(["run", str(preset), "--out", str(folder / "run"), "--quiet"]) == 0
    return preset, folder / "run"


def assert_same_datasets(a, b):
    ta, tb = h5_tree(a), h5_tree(b)
    assert ta.keys() == tb.keys() and len(ta) > 30
    for k in ta:
        assert ta[k].shape == tb[k].shape, k
        assert np.array_equal(ta[k], tb[k], equal_nan=ta[k].dtype.kind == "f"), k


def cli(*args):
    env = dict(os.environ, ENABLE_TAICHI_HEADER_PRINT="False")
    return subprocess.run([sys.executable, "-m", "taichigran", *args], capture_output=True, text=True, env=env,
                          timeout=900)


def one_line(stderr: str) -> str:
    """The error line of a command (a shortened-duration warning may come before it)."""
    assert "Traceback" not in stderr and "Exception ignored" not in stderr, stderr[-3000:]
    lines = [line for line in stderr.splitlines() if line.strip() and "warning:" not in line]
    assert len(lines) == 1, stderr[-3000:]
    return lines[0]


def assert_stopped_run(line: str, run, trajectory_frames_at_least: int = 0):
    """The one line of a run stopped by a full disk, and its files as it left them."""
    from taichigran.io.checkpoint import load_checkpoint
    from taichigran.io.h5md import TrajectoryReader

    ck = load_checkpoint(run / "checkpoint.h5")
    k = int(ck.run["shake_step"])
    assert line.startswith("taichigran: simulation failed at shaking t = ")
    assert f": cannot write {run}/" in line and f"({FULL})" in line
    assert f"the last good checkpoint (shaking step {k}, t = {k * 1e-6:.6g} s) is kept" in line
    assert line.endswith(f"continue with: taichigran resume {run}")
    assert not ck.run["complete"]
    with TrajectoryReader(run) as tr:  # closed valid, holding at least what the checkpoint counts
        assert tr.n_frames >= max(ck.writers["frames"], trajectory_frames_at_least)
    leftovers = [p.name for p in run.iterdir() if p.name.endswith((".tmp", RESERVE_SUFFIX))]
    assert leftovers == []
    assert "stopped at shaking t = " in (run / "log.txt").read_text()


def test_a_full_tmpfs_stops_each_command_in_one_line_and_the_resume_finishes_the_run(tmp_path, uninterrupted):
    preset, reference = uninterrupted
    disk = tmp_path / "disk"
    disk.mkdir()
    if not sys.platform.startswith("linux") or shutil.which("mount") is None:
        pytest.skip("a tmpfs is mounted on Linux only")
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={DISK}", "tmpfs", str(disk)], capture_output=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.decode().strip()}")
    try:
        run = disk / "run"
        proc = cli("run", str(preset), "--out", str(run), "--quiet")
        assert proc.returncode == 3, proc.stderr[-3000:]
        assert_stopped_run(one_line(proc.stderr), run)
        # fill the rest (the run gave its reserve back): the exports and the analysis then fail too
        with pytest.raises(OSError) as full:
            with open(disk / "filler", "wb") as fh:
                while True:
                    fh.write(b"\0" * 4096)
                    fh.flush()
        assert full.value.errno == errno.ENOSPC
        before = {p.name: p.read_bytes() for p in run.iterdir()}
        proc = cli("export", str(run), "--format", "xyz", "--out", str(run / "frames.xyz"), "--quiet")
        assert proc.returncode == 2
        assert one_line(proc.stderr) == f"taichigran export: error: cannot write {run / 'frames.xyz'}: {FULL}"
        proc = cli("analyze", str(run), "--quiet")
        assert proc.returncode == 2
        line = one_line(proc.stderr)
        assert line.startswith(f"taichigran analyze: error: cannot write {run / 'analysis'}/") and line.endswith(f": {FULL}")
        # nothing partial was left, and the run's files are as they were
        analysis = run / "analysis"
        assert not analysis.exists() or all(not p.name.endswith(".tmp") for p in analysis.iterdir())
        assert {p.name: p.read_bytes() for p in run.iterdir() if p.name != "analysis"} == before
        # a resume on the still full disk changes nothing either
        proc = cli("resume", str(run), "--quiet")
        assert proc.returncode in (2, 3) and FULL in one_line(proc.stderr)
        assert {p.name: p.read_bytes() for p in run.iterdir() if p.name != "analysis"} == before
        # room again: the resume finishes the run, bitwise the uninterrupted one
        if os.path.exists(disk / "filler"):
            os.remove(disk / "filler")
        assert subprocess.run(["mount", "-o", "remount,size=20m", str(disk)]).returncode == 0
        proc = cli("resume", str(run), "--quiet")
        assert proc.returncode == 0, proc.stderr[-3000:]
        assert_same_datasets(reference / "trajectory.h5", run / "trajectory.h5")
        assert cli("export", str(run), "--format", "xyz", "--out", str(run / "frames.xyz"), "--quiet").returncode == 0
    finally:
        subprocess.run(["umount", str(disk)])


class FailingFlush:
    """HDF5 reporting a full disk at the flush of trajectory.h5 once it holds ``frames`` frames
    (the frame just written stays in HDF5's cache, as on a real full disk), as h5py raises it."""

    def __init__(self, monkeypatch, frames: int):
        self.frames = frames
        self.failed = 0
        real = h5py.File.flush

        def flush(f):
            if os.path.basename(f.filename) == "trajectory.h5" and f["particles/all/position/step"].shape[0] >= self.frames:
                self.failed += 1
                raise RuntimeError("Unable to synchronously flush file (file write failed: time = Thu Dec 24 "
                                   f"06:42:40 2026\n, filename = '{f.filename}', file descriptor = 5, errno = 28, "
                                   f"error message = '{FULL}', buf = 0x5, total write size = 630, bytes this "
                                   "sub-write = 630, offset = 2727936)")
            return real(f)

        monkeypatch.setattr(h5py.File, "flush", flush)


def test_a_simulated_full_disk_at_a_frame_stops_the_run_and_the_resume_finishes_it(tmp_path, uninterrupted, capsys,
                                                                                  monkeypatch):
    preset, reference = uninterrupted
    run = tmp_path / "run"
    failing = FailingFlush(monkeypatch, frames=17)
    assert main(["run", str(preset), "--out", str(run), "--quiet"]) == 3
    assert failing.failed == 1
    assert_stopped_run(one_line(capsys.readouterr().err), run, trajectory_frames_at_least=17)
    monkeypatch.undo()
    assert main(["resume", str(run), "--quiet"]) == 0
    assert_same_datasets(reference / "trajectory.h5", run / "trajectory.h5")


def test_a_simulated_full_disk_at_a_checkpoint_keeps_the_previous_one(tmp_path, uninterrupted, capsys, monkeypatch):
    """The run's final checkpoint cannot be written: the one before stays, and no temporary file."""
    from taichigran.io import checkpoint as checkpoint_io

    preset, reference = uninterrupted
    run = tmp_path / "run"
    real = checkpoint_io.replace_durably
    calls = []

    def replace(tmp, path):
        calls.append(path)
        if len(calls) == 2:  # the first is the checkpoint at shaking step 0
            raise OSError(errno.ENOSPC, FULL)
        real(tmp, path)

    monkeypatch.setattr(checkpoint_io, "replace_durably", replace)
    assert main(["run", str(preset), "--out", str(run), "--quiet"]) == 3
    line = one_line(capsys.readouterr().err)
    assert f"cannot write {run / 'checkpoint.h5'} ({FULL})" in line
    assert "the last good checkpoint (shaking step 0, t = 0 s) is kept" in line
    assert_stopped_run(line, run)
    monkeypatch.undo()
    assert main(["resume", str(run), "--quiet"]) == 0
    assert_same_datasets(reference / "trajectory.h5", run / "trajectory.h5")


def test_a_sweep_member_on_a_full_disk_fails_in_one_line_with_exit_3(tmp_path, uninterrupted, capsys, monkeypatch):
    from taichigran.sweep import layout
    from taichigran.sweep.member import run_member

    member = tmp_path / "m_seed-1"
    member.mkdir()
    (member / layout.MEMBER_CONFIG).write_text(PRESET)
    FailingFlush(monkeypatch, frames=9)
    assert run_member(str(member)) == 3
    line = one_line(capsys.readouterr().err)
    status = layout.read_status(str(member))
    assert status["state"] == "failed" and status["exit_code"] == 3
    assert status["message"] == line.removeprefix("taichigran: ")
    assert_stopped_run(line, member)


def test_the_analysis_and_the_exports_leave_no_partial_output_on_a_full_disk(tmp_path, uninterrupted, capsys,
                                                                           monkeypatch):
    from matplotlib.figure import Figure

    from taichigran.io import xyz

    _, reference = uninterrupted
    run = tmp_path / "run"
    shutil.copytree(reference, run)
    assert main(["analyze", str(run), "--quiet"]) == 0
    figures = {p.name: p.read_bytes() for p in (run / "analysis").iterdir()}
    assert any(name.endswith(".png") for name in figures)
    real_savefig = Figure.savefig

    def savefig(fig, fname, **kw):  # the disk fills while a figure is written
        real_savefig(fig, fname, **kw)
        raise OSError(errno.ENOSPC, FULL)

    monkeypatch.setattr(Figure, "savefig", savefig)
    capsys.readouterr()
    assert main(["analyze", str(run), "--quiet"]) == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith(f"taichigran analyze: error: cannot write {run / 'analysis'}/")
    assert line.endswith(f".png: {FULL}")
    # every earlier figure is whole, and no temporary file is left
    assert {p.name: p.read_bytes() for p in (run / "analysis").iterdir()} == figures
    monkeypatch.undo()

    out = run / "frames.xyz"
    assert main(["export", str(run), "--format", "xyz", "--out", str(out), "--quiet"]) == 0
    exported = out.read_bytes()
    real_write = xyz.write_xyz

    def write_xyz(path, frames, **kw):
        real_write(path, frames, **kw)
        raise OSError(errno.ENOSPC, FULL)

    monkeypatch.setattr(xyz, "write_xyz", write_xyz)
    capsys.readouterr()
    assert main(["export", str(run), "--format", "xyz", "--out", str(out), "--quiet"]) == 2
    assert one_line(capsys.readouterr().err) == f"taichigran export: error: cannot write {out}: {FULL}"
    assert out.read_bytes() == exported and not os.path.exists(str(out) + ".tmp")
