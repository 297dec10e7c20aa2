"""``taichigran sweep`` end to end on a tiny bed (60 spheres, dt 1e-6 s, settled only
roughly: a few seconds per member)
with a local Dask cluster: members bitwise equal to the same runs made one by one, failures kept
to their member, a dependent member started from its source's result, ensembles grouped right,
a finished sweep re-run doing no work, killed members and workers resumed from checkpoints."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

pytest.importorskip("distributed")

from taichigran.analysis.report import analyze  # noqa: E402
from taichigran.io.h5md import TrajectoryReader  # noqa: E402
from taichigran.sweep.analysis import expand_run_dirs, member_dirs  # noqa: E402

from support.hdf5 import h5_tree  # noqa: E402
from support.tiny_run import tiny_toml  # noqa: E402

TINY = tiny_toml({"shaking.amplitude": 3e-5, "shaking.duration": 0.005, "settle.ke_threshold": 1.0,
                  "output.frame_interval": 0.001, "output.observable_interval": 0.0005,
                  "output.msd_waiting_times": [0.0, 0.001], "output.msd_per_particle_lags": [0.001]},
                 without=("run.threads",))

GOOD = """
[sweep]
description = "tiny test sweep"
[[family]]
name = "bed"
base = "tiny.toml"
seeds = 2
vary = { "shaking.amplitude" = [2e-5, 3e-5] }
[[family]]
name = "on"
base = "tiny.toml"
seeds = [1]
set = { "shaking.amplitude" = 1e-5 }
from = { family = "bed", where = { "shaking.amplitude" = 3e-5 } }
"""

BAD = """
[[family]]
name = "neg"
base = "tiny.toml"
set = { "shaking.amplitude" = -1.0 }
[[family]]
name = "unstable"
base = "tiny.toml"
set = { "run.dt" = 1e-4 }
"""

BED = [(a, s) for a in (2e-5, 3e-5) for s in (1, 2)]


def sweep_cmd(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "taichigran", "sweep", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def run_cmd(preset, out, *sets):
    cmd = [sys.executable, "-m", "taichigran", "run", str(preset), "--out", str(out), "--no-analyze", "--quiet"]
    for s in sets:
        cmd += ["--set", s]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def assert_same_trajectory(a, b):
    ta, tb = h5_tree(a), h5_tree(b)
    assert ta.keys() == tb.keys()
    for k in ta:
        assert ta[k].shape == tb[k].shape, k
        assert np.array_equal(ta[k], tb[k], equal_nan=ta[k].dtype.kind == "f"), k


def status(directory) -> dict:
    try:
        return json.loads((directory / "status.json").read_text())
    except (OSError, ValueError):
        return {}


@pytest.fixture(scope="module")
def sweep_a(tmp_path_factory):
    """The 2 amplitudes x 2 seeds, one dependent member and two bad ones, on 2 local workers."""
    root = tmp_path_factory.mktemp("sweep")
    (root / "tiny.toml").write_text(TINY)
    (root / "good.toml").write_text(GOOD)
    (root / "all.toml").write_text(GOOD + BAD)
    out = root / "out"
    proc = sweep_cmd(root / "all.toml", "--out", out, "--workers", 2, "--threads-per-run", 1)
    return root, out, proc


def test_members_are_bitwise_the_runs_made_one_by_one(sweep_a):
    root, out, _ = sweep_a
    for pair in (BED[:2], BED[2:]):
        procs = {(a, s): run_cmd(root / "tiny.toml", root / f"solo_{a:g}_{s}", f"shaking.amplitude={a!r}",
                                 f"run.seed={s}", "run.threads=1") for a, s in pair}
        for p in procs.values():
            assert p.wait(timeout=300) == 0, p.stdout.read()
    for a, s in BED:
        member = out / f"bed_amplitude-{a:g}_seed-{s}"
        assert status(member)["state"] == "done"
        assert_same_trajectory(root / f"solo_{a:g}_{s}" / "trajectory.h5", member / "trajectory.h5")
    # the four differ from each other: seeds and amplitudes reached the runs
    first = h5_tree(out / "bed_amplitude-2e-05_seed-1" / "trajectory.h5")
    for a, s in BED[1:]:
        other = h5_tree(out / f"bed_amplitude-{a:g}_seed-{s}" / "trajectory.h5")
        assert not np.array_equal(first["particles/all/position/value"], other["particles/all/position/value"])


def test_a_bad_member_fails_alone_with_its_error_and_log(sweep_a):
    _, out, proc = sweep_a
    assert proc.returncode == 1, proc.stderr
    err = proc.stderr
    assert "5 of 7 members done" in err
    lines = [line.strip() for line in err.splitlines()]
    neg = next(line for line in lines if line.startswith("neg_seed-1:"))
    assert "shaking.amplitude must be >= 0" in neg and f"(log: {out / 'neg_seed-1' / 'member.log'})" in neg
    unstable = next(line for line in lines if line.startswith("unstable_seed-1:"))
    assert "run.dt = 0.0001 s is unstable" in unstable
    log = (out / "unstable_seed-1" / "member.log").read_text()
    assert "Traceback" not in log and "taichigran: error:" in log
    assert status(out / "unstable_seed-1")["exit_code"] == 2
    shown = subprocess.run([sys.executable, "-m", "taichigran", "sweep", "--status", str(out)], capture_output=True,
                           text=True, timeout=60)
    assert shown.returncode == 0
    assert "7 members: 5 done, 0 running, 2 failed, 0 queued" in " ".join(shown.stdout.split())


def test_a_dependent_member_starts_from_its_source_result(sweep_a):
    _, out, _ = sweep_a
    member, source = out / "on_seed-1", out / "bed_amplitude-3e-05_seed-1"
    assert status(member)["state"] == "done"
    assert f'from = "{source}"' in (member / "member.toml").read_text()
    assert f"of {source}/trajectory.h5" in (member / "log.txt").read_text()
    assert "settle:" not in (member / "log.txt").read_text()
    with TrajectoryReader(source) as src, TrajectoryReader(member) as dep:
        last, first = src.frame(src.n_frames - 1), dep.frame(0)
        assert np.array_equal(first.position[:, :2], last.position[:, :2])
        assert np.allclose(first.position[:, 2], last.position[:, 2] - last.box_offset[2], rtol=0, atol=1e-15)
        assert np.array_equal(dep.radius, src.radius)
    # it started after its source ended
    assert status(member)["updated"] > status(source)["updated"]


def test_members_group_into_ensembles_by_parameters(sweep_a, tmp_path):
    _, out, _ = sweep_a
    dirs = expand_run_dirs([out])
    assert sorted(os.path.basename(d) for d in dirs) == sorted(
        [f"bed_amplitude-{a:g}_seed-{s}" for a, s in BED] + ["on_seed-1"])
    summary = analyze(dirs, out_dir=tmp_path / "analysis", figures="phi")
    assert (tmp_path / "analysis" / "summary.json").exists()
    groups = {(g["parameters"]["amplitude"], g["parameters"]["dense_start"]): g for g in summary["groups"]}
    assert set(groups) == {(2e-5, False), (3e-5, False), (1e-5, True)}
    for a in (2e-5, 3e-5):
        g = groups[(a, False)]
        assert g["n_runs"] == 2 and sorted(g["seeds"]) == [1, 2]
        assert sorted(os.path.basename(r) for r in g["runs"]) == [f"bed_amplitude-{a:g}_seed-{s}" for s in (1, 2)]
    assert groups[(1e-5, True)]["n_runs"] == 1
    assert "phi" in summary["figures"]["written"]


def test_rerunning_a_finished_sweep_does_no_work(sweep_a):
    root, out, _ = sweep_a
    names = [f"bed_amplitude-{a:g}_seed-{s}" for a, s in BED] + ["on_seed-1"]
    before = {n: [(out / n / f).stat().st_mtime_ns for f in ("trajectory.h5", "status.json", "member.toml")]
              for n in names}
    again = sweep_cmd(root / "good.toml", "--out", out, "--workers", 2, "--threads-per-run", 1, timeout=120)
    assert again.returncode == 0, again.stderr
    assert "5 done before, 0 invalid, 0 to run" in again.stderr
    assert "cluster" not in again.stderr
    after = {n: [(out / n / f).stat().st_mtime_ns for f in ("trajectory.h5", "status.json", "member.toml")]
             for n in names}
    assert after == before
    assert member_dirs(out) == [str(out / n) for n in names]


def _ppid(pid: int) -> int:
    with open(f"/proc/{pid}/stat") as fh:
        return int(fh.read().rsplit(")", 1)[1].split()[1])


def _wait_for(predicate, timeout, proc):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        if proc.poll() is not None:
            pytest.fail(f"the sweep ended early ({proc.returncode}): {proc.stderr.read()}")
        time.sleep(0.05)
    pytest.fail("timed out waiting for the member")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs /proc and prctl")
def test_killed_member_and_killed_worker_resume_from_checkpoints_to_the_same_result(tmp_path):
    (tmp_path / "tiny.toml").write_text(TINY)
    # 0.15 s of shaking (150,000 steps of 60 spheres, ~15 s): the resumed process must still be
    # shaking when the poll (status.json, written every second) sees it
    long = ('"shaking.duration" = 0.15', '"output.checkpoint_every" = 0.3')
    (tmp_path / "kill.toml").write_text(f"[[family]]\nname = \"k\"\nbase = \"tiny.toml\"\nseeds = [1]\n"
                                        f"[family.set]\n{long[0]}\n{long[1]}\n")
    reference = run_cmd(tmp_path / "tiny.toml", tmp_path / "ref", "shaking.duration=0.15",
                        "output.checkpoint_every=0.3", "run.threads=1")
    out = tmp_path / "out"
    member = out / "k_seed-1"
    proc = subprocess.Popen([sys.executable, "-m", "taichigran", "sweep", str(tmp_path / "kill.toml"), "--out", str(out),
                             "--workers", "1", "--threads-per-run", "1"], stderr=subprocess.PIPE, text=True)
    try:
        # 1. kill the member process (as the OOM killer would) once it has checkpointed a part of its shaking
        def shaking_with_checkpoint(after=0, pid=None):
            st = status(member)
            if st.get("phase") == "shake" and st.get("state") == "running" and st.get("pid") != pid \
                    and st.get("completed", 0) > after and (member / "checkpoint.h5").exists():
                return st
            return None

        st = _wait_for(lambda: shaking_with_checkpoint(after=10000), 300, proc)
        os.kill(st["pid"], signal.SIGKILL)
        # 2. once a new process has resumed it, kill its Dask worker: the member stops with a checkpoint
        #    and Dask runs the task on the restarted worker
        st2 = _wait_for(lambda: shaking_with_checkpoint(after=st["completed"], pid=st["pid"]), 300, proc)
        os.kill(_ppid(st2["pid"]), signal.SIGKILL)
        assert proc.wait(timeout=300) == 0, proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert reference.wait(timeout=300) == 0, reference.stdout.read()
    assert status(member)["state"] == "done"
    log = (member / "member.log").read_text()
    assert "killed by SIGKILL" in log and log.count("attempt ") >= 3
    assert (member / "log.txt").read_text().count("resuming at shaking step") >= 2
    assert_same_trajectory(tmp_path / "ref" / "trajectory.h5", member / "trajectory.h5")
