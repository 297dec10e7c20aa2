"""Damaged run directories: every command that reads a run's files either succeeds with the output
of the undamaged run or exits 2 with one line on stderr naming the damaged file; never a traceback,
never different data; a resume that refuses leaves every file as it was.

A small run is made once (module fixture); copies of its files are damaged at seeded random
offsets: truncated, a zeroed block (a disk fault), one flipped byte (a bit rot).
"""

import contextlib
import hashlib
import io
import json
import os
import shutil

import numpy as np
import pytest
from PIL import Image

from taichigran.cli import main

from support.hdf5 import h5_tree

PRESET = """
[particles]
count = 200
[box]
size = [0.0012, 0.0012, 0.0012]
[run]
dt = 1e-6
threads = 1
[settle]
max_time = 0.2
[shaking]
duration = 0.003
[output]
frame_interval = 0.0005
observable_interval = 0.00025
msd_waiting_times = [0.0, 0.001]
msd_per_particle_lags = [0.0005]
checkpoint_every = 0.0
analyze = false
"""
STOP_AT = 1500  # the interrupted copy stops here (half way), for resume
SEED = 20261216


def _damage(path, kind, rng):
    """Damage the file ``path`` in place; returns a description."""
    data = bytearray(open(path, "rb").read())
    n = len(data)
    # half of the offsets in the first eighth of the file, where HDF5 keeps most of its metadata
    at = int(rng.integers(0, max(1, n // 8))) if rng.random() < 0.5 else int(rng.integers(0, n))
    if kind == "truncate":
        del data[at:]
    elif kind == "zero":
        size = int(rng.integers(64, 5000))
        data[at:at + size] = bytes(len(data[at:at + size]))
    else:
        data[at] ^= int(rng.integers(1, 256))
    open(path, "wb").write(bytes(data))
    return f"{kind} at {at} of {n}"


def _snapshot(folder):
    return {name: open(os.path.join(folder, name), "rb").read() for name in sorted(os.listdir(folder))
            if os.path.isfile(os.path.join(folder, name))}


def _trajectory_digest(path):
    """SHA-256 of every dataset's values in a trajectory (names in order)."""
    h = hashlib.sha256()
    for name, value in h5_tree(path).items():
        h.update(name.encode() + np.ascontiguousarray(value).tobytes())
    return h.hexdigest()


def _run(argv):
    """main(argv) in this process: (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    return int(code), out.getvalue(), err.getvalue()


def _commands(run_dir, out):
    """(name, argv, output file) of each command that reads a run directory (but resume)."""
    return [
        ("analyze", ["analyze", run_dir, "--out", out / "analysis", "--figures", "phi,msd,rmsd,fields"],
         out / "analysis" / "summary.json"),
        ("render", ["render", run_dir, "--out", out / "last.png", "--size", "96x64", "--backend", "raster", "--quiet"],
         out / "last.png"),
        ("export", ["export", run_dir, "--format", "xyz", "--out", out / "frames.xyz"], out / "frames.xyz"),
        ("info", ["info", run_dir / "config.toml"], None),
    ]


def _result(name, path, stdout, run_dir):
    """What a command produced, with the run's own paths taken out."""
    if name == "analyze":
        return json.loads(open(path).read().replace(str(path.parent), "OUT").replace(str(run_dir), "RUN"))
    if name == "render":
        return np.asarray(Image.open(path)).tobytes()
    if name == "export":
        return open(path, "rb").read()
    return stdout.replace(str(run_dir), "RUN")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """An interrupted run (stopped at STOP_AT), the complete run that resuming an undamaged copy
    of it gives (test_cli checks that this is the uninterrupted run), and the outputs of every
    reading command on the complete run."""
    from taichigran.config import load_preset
    from taichigran.run.runner import Run

    base = tmp_path_factory.mktemp("damage")
    preset = base / "tiny.toml"
    preset.write_text(PRESET)
    interrupted = base / "interrupted" / "run"
    result = Run.create(load_preset(str(preset)), str(interrupted), quiet=True).execute(stop_at_step=STOP_AT)
    assert result.status == "interrupted"
    complete = base / "complete" / "run"
    shutil.copytree(interrupted, complete)
    assert _run(["resume", complete, "--quiet"])[0] == 0
    out = base / "reference-out"
    reference = {}
    for name, argv, path in _commands(complete, out):
        out.mkdir(exist_ok=True)
        code, stdout, err = _run(argv)
        assert code == 0, (name, err)
        reference[name] = _result(name, path, stdout, complete)
    return {"complete": complete, "interrupted": interrupted, "reference": reference,
            "digest": _trajectory_digest(complete / "trajectory.h5")}


READ_CASES = [(f, k, i) for f, copies in (("trajectory.h5", 4), ("config.toml", 2))
              for k in ("truncate", "zero", "flip") for i in range(copies)]
RESUME_CASES = [(f, k, i) for f, copies in (("checkpoint.h5", 3), ("trajectory.h5", 3))
                for k in ("truncate", "zero", "flip") for i in range(copies)]


def _damaged_copy(source, tmp_path, file, kind, seed):
    copy = tmp_path / "copy" / "run"
    shutil.copytree(source, copy)
    what = _damage(copy / file, kind, np.random.default_rng([SEED, seed]))
    return copy, what


def _assert_one_line_naming(code, err, path, context):
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1, (context, code, err)
    assert str(path) in lines[0], (context, err)


@pytest.mark.parametrize("file, kind, index", READ_CASES, ids=[f"{f}-{k}-{i}" for f, k, i in READ_CASES])
def test_reading_commands_on_a_damaged_run(runs, tmp_path, file, kind, index):
    copy, what = _damaged_copy(runs["complete"], tmp_path, file, kind, READ_CASES.index((file, kind, index)))
    out = tmp_path / "out"
    for name, argv, path in _commands(copy, out):
        out.mkdir(exist_ok=True)
        code, stdout, err = _run(argv)
        context = f"{name} on {file} damaged ({what})"
        assert "Traceback" not in err, (context, err)
        if code == 0:
            assert _result(name, path, stdout, copy) == runs["reference"][name], f"{context}: different output"
        else:
            _assert_one_line_naming(code, err, copy / file, context)


@pytest.mark.parametrize("file, kind, index", RESUME_CASES, ids=[f"{f}-{k}-{i}" for f, k, i in RESUME_CASES])
def test_resume_of_a_damaged_run(runs, tmp_path, file, kind, index):
    """Either the resumed trajectory is bitwise the uninterrupted one, or exit 2 and every file is
    left as it was."""
    copy, what = _damaged_copy(runs["interrupted"], tmp_path, file, kind, 100 + RESUME_CASES.index((file, kind, index)))
    before = _snapshot(copy)
    code, _, err = _run(["resume", copy, "--quiet"])
    context = f"resume with {file} damaged ({what})"
    assert "Traceback" not in err, (context, err)
    if code == 0:
        assert _trajectory_digest(copy / "trajectory.h5") == runs["digest"], f"{context}: a different trajectory"
    else:
        _assert_one_line_naming(code, err, copy / file, context)
        assert _snapshot(copy) == before, f"{context}: files changed"
