"""The taichigran command: bad input (exit 2, one line, nothing overwritten), run/resume/export,
presets/info, SIGINT (exit 130, checkpoint, readable file, resume == uninterrupted)."""

import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from taichigran.cli import main
from taichigran.io.h5md import TrajectoryReader, open_readonly

from support.tiny_run import write_tiny


def snapshot(folder):
    """{relative path: bytes} of everything under folder."""
    out = {}
    for root, _, files in os.walk(folder):
        for f in files:
            p = os.path.join(root, f)
            out[os.path.relpath(p, folder)] = open(p, "rb").read()
    return out


@pytest.fixture
def old_run(tmp_path):
    """An existing run directory with files that must survive every rejected command."""
    d = tmp_path / "old"
    d.mkdir()
    (d / "config.toml").write_text("# an earlier run\n")
    (d / "trajectory.h5").write_bytes(b"precious frames")
    (d / "notes.txt").write_text("keep me")
    return d


def run_cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


BAD_SETS = [
    (["--set", "particles.cont=5"], "did you mean 'count'"),
    (["--set", "particles.count=many"], "particles.count must be an integer"),
    (["--set", "particles.diameter=-1e-4"], "particles.diameter must be positive"),
    (["--set", "particles.density=0"], "particles.density must be positive"),
    (["--set", "run.dt=1e-4"], "unstable"),
    (["--set", "particles.count=100000"], "do not fit"),
    (["--set", "shaking.duration=-1"], "shaking.duration must be >= 0"),
    (["--set", "output.msd_waiting_times=[5.0]"], "beyond shaking.duration"),
    (["--set", "run.arch=abacus"], "run.arch must be one of"),
    (["--set", "run.arch=vulkan"], "the engine computes in f64, which Taichi's vulkan backend does not compile"),
    (["--set", "nosuchsection.key=1"], "unknown config section"),
]


@pytest.mark.parametrize("extra,message", BAD_SETS, ids=[b[0][1].split("=")[0] for b in BAD_SETS])
def test_bad_values_exit_2_with_one_line_and_touch_nothing(tmp_path, capsys, old_run, extra, message):
    preset = write_tiny(tmp_path)
    before = snapshot(old_run)
    code, out, err = run_cli(capsys, "run", preset, "--out", old_run, "--overwrite", "--quiet", *extra)
    assert code == 2
    assert message in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert snapshot(old_run) == before


def test_unstable_dt_names_the_limit(tmp_path, capsys):
    code, _, err = run_cli(capsys, "run", write_tiny(tmp_path), "--out", tmp_path / "r", "--set", "run.dt=2e-5")
    assert code == 2 and "needs dt <" in err and not (tmp_path / "r").exists()


def test_malformed_toml_and_missing_preset(tmp_path, capsys, old_run):
    bad = tmp_path / "bad.toml"
    bad.write_text("[particles\ncount = 3\n")
    before = snapshot(old_run)
    code, _, err = run_cli(capsys, "run", bad, "--out", old_run, "--overwrite")
    assert code == 2 and "malformed TOML" in err and len(err.strip().splitlines()) == 1
    code, _, err = run_cli(capsys, "run", tmp_path / "nope.toml", "--out", old_run, "--overwrite")
    assert code == 2 and "preset not found" in err
    assert snapshot(old_run) == before


def test_existing_output_dir_needs_overwrite(tmp_path, capsys, old_run):
    before = snapshot(old_run)
    code, _, err = run_cli(capsys, "run", write_tiny(tmp_path), "--out", old_run)
    assert code == 2 and "already exists" in err and "--overwrite" in err
    assert snapshot(old_run) == before


def test_unwritable_output_dir(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    code, _, err = run_cli(capsys, "run", write_tiny(tmp_path), "--out", blocker / "run")
    assert code == 2 and "not a directory" in err
    code, _, err = run_cli(capsys, "run", write_tiny(tmp_path), "--out", blocker)
    assert code == 2 and "not a directory" in err
    assert blocker.read_text() == "x"


def test_corrupt_files_in_resume_export_and_initial_from(tmp_path, capsys, old_run):
    run_dir = tmp_path / "broken"
    run_dir.mkdir()
    write_tiny(run_dir, duration=1e-3, name="config.toml")
    (run_dir / "checkpoint.h5").write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 64)  # truncated HDF5
    (run_dir / "trajectory.h5").write_bytes(b"garbage")
    code, _, err = run_cli(capsys, "resume", run_dir)
    assert code == 2 and "checkpoint" in err and len(err.strip().splitlines()) == 1
    code, _, err = run_cli(capsys, "export", run_dir, "--format", "xyz")
    assert code == 2 and "not a readable HDF5 file" in err
    before = snapshot(old_run)
    code, _, err = run_cli(capsys, "run", write_tiny(tmp_path), "--out", old_run, "--overwrite",
                           "--set", f"initial.from={run_dir / 'trajectory.h5'}")
    assert code == 2 and "initial.from" in err and "corrupt or truncated" in err
    code, _, err = run_cli(capsys, "run", write_tiny(tmp_path), "--out", old_run, "--overwrite",
                           "--set", f"initial.from={tmp_path / 'nowhere'}")
    assert code == 2 and "no such run directory" in err
    assert snapshot(old_run) == before
    code, _, err = run_cli(capsys, "resume", tmp_path / "nowhere")
    assert code == 2 and "not found" in err


def test_run_export_and_h5md_units(tmp_path, capsys):
    from taichigran.io.dump import read_dump
    from taichigran.io.xyz import read_xyz

    out = tmp_path / "run"
    code, _, err = run_cli(capsys, "run", write_tiny(tmp_path), "--out", out, "--quiet", "--set", "output.analyze=true")
    assert code == 0, err
    assert {"config.toml", "log.txt", "trajectory.h5", "checkpoint.h5"} <= set(os.listdir(out))
    assert (out / "analysis" / "summary.json").exists()  # run ends with taichigran analyze
    with h5py.File(out / "trajectory.h5", "r") as f:
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert f["particles/all/position/value"].attrs["unit"] == "m"
        assert f["particles/all/velocity/value"].attrs["unit"] == "m s-1"
        assert f["particles/all/angular_velocity/value"].attrs["unit"] == "s-1"
        assert f["observables/kinetic_energy_translational/value"].attrs["unit"] == "J"
        assert f["observables/msd/translational"].attrs["unit"] == "m+2"
    code, stdout, _ = run_cli(capsys, "export", out, "--format", "lammps-dump")
    assert code == 0 and "exported 5 frame(s)" in stdout
    code, _, _ = run_cli(capsys, "export", out / "trajectory.h5", "--format", "xyz", "--out", tmp_path / "t.xyz",
                         "--frames=-2:")
    assert code == 0
    dump, xyz = read_dump(out / "trajectory.dump"), read_xyz(tmp_path / "t.xyz")
    with TrajectoryReader(out) as tr:
        assert len(dump) == tr.n_frames and len(xyz) == 2
        last = tr.frame(-1)
        np.testing.assert_array_equal(dump[-1]["position"], last.position)
        np.testing.assert_array_equal(dump[-1]["velocity"], last.velocity)
        np.testing.assert_array_equal(dump[-1]["radius"], tr.radius)
        assert dump[-1]["step"] == last.step
        np.testing.assert_allclose(np.asarray(dump[-1]["box"])[2], [last.box_offset[2], last.box_offset[2] + 8e-4])
        np.testing.assert_array_equal(xyz[-1]["position"], last.position)
    code, _, err = run_cli(capsys, "export", out, "--format", "xyz", "--frames", "99")
    assert code == 2 and "out of range" in err


def test_blow_up_exits_3_with_one_line(tmp_path, capsys):
    """A simulation that leaves its valid domain: gravity of 1e9 m/s^2 from a user function (the
    checks before the run cannot see into it; a gravity.g that large is refused there, exit 2)."""
    (tmp_path / "strong.py").write_text("import taichi as ti\n\n\n@ti.func\ndef g(t):\n"
                                        "    return ti.Vector([0.0, 0.0, -1e9])\n")
    code, _, err = run_cli(capsys, "run", write_tiny(tmp_path), "--out", tmp_path / "r", "--quiet",
                           "--set", 'gravity.schedule="function"', "--set", 'gravity.function="strong.py:g"')
    assert code == 3
    line = err.strip().splitlines()[-1]
    assert line.startswith("taichigran: simulation failed") and "particle" in line and "step" in line
    assert "Traceback" not in err
    assert "simulation failed" in (tmp_path / "r" / "log.txt").read_text()


def test_presets_and_info(capsys):
    from taichigran.config import presets_dir
    from taichigran.config import is_sweep_file

    code, out, _ = run_cli(capsys, "presets")
    assert code == 0
    names = sorted(f[:-5] for f in os.listdir(presets_dir())
                   if f.endswith(".toml") and not is_sweep_file(os.path.join(presets_dir(), f)))
    assert {"quick", "paper-frictionless-A1", "paper-frictionless-A2", "paper-frictionless-A3",
            "paper-friction", "paper-friction-from-dense"} <= set(names)
    for name in names:
        assert name in out
    assert "20,000" in out and "1,500" in out
    code, out, _ = run_cli(capsys, "info", "quick")
    assert code == 0
    assert "[particles]" in out and "stability limit" in out and "steps" in out and "memory" in out
    code, out, _ = run_cli(capsys, "info", "paper-friction", "--set", "run.dt=5e-7")
    assert code == 2 and "UNSTABLE" in out


def test_light_commands_skip_taichi(tmp_path):
    code = ("import sys; from taichigran.cli import main; "
            "rc = [main(['presets']), main(['info', 'quick'])]; "
            "assert 'taichi' not in sys.modules, 'taichi imported'; sys.exit(max(rc))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr


def _frames_on_disk(path):
    try:
        with open_readonly(path) as f:
            return f["particles/all/position/step"].shape[0]
    except (OSError, KeyError):
        return 0


def _wait_for(predicate, timeout):
    end = time.time() + timeout
    while time.time() < end:
        if predicate():
            return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_interrupt_or_kill_then_resume_matches_uninterrupted(tmp_path, capsys, sig):
    """SIGINT: checkpoint, exit 130. SIGKILL (a crash): the periodic checkpoint and the flushed
    trajectory survive (and a resume while the run is alive is refused). Either way ``resume`` ends
    bitwise where an uninterrupted run ends."""
    preset = write_tiny(tmp_path, duration=0.04, checkpoint_every=0.0 if sig == signal.SIGINT else 0.05)
    ref = tmp_path / "ref"
    assert main(["run", str(preset), "--out", str(ref), "--quiet"]) == 0
    capsys.readouterr()
    out = tmp_path / "run"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "taichigran.cli", "run", str(preset), "--out", str(out), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    try:
        assert _wait_for(lambda: _frames_on_disk(out / "trajectory.h5") >= 4, 120), "shaking never got going"
        if sig == signal.SIGKILL:  # while it runs, the directory is locked against a second writer
            assert main(["resume", str(out), "--quiet"]) == 2
            assert "in use by another taichigran process" in capsys.readouterr().err
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    from taichigran.io.checkpoint import load_checkpoint

    ck = load_checkpoint(out / "checkpoint.h5")
    assert 0 < ck.run["shake_step"] < 40000 and not ck.run["complete"]
    with TrajectoryReader(out) as tr:  # readable; holds at least what the checkpoint counts
        assert tr.n_frames >= ck.writers["frames"]
    if sig == signal.SIGINT:
        assert proc.returncode == 130, err.decode()
        assert b"taichigran resume" in err
        assert "SIGINT: checkpoint written" in (out / "log.txt").read_text()
        with TrajectoryReader(out) as tr:
            assert tr.n_frames == ck.writers["frames"]
    else:
        assert proc.returncode == -signal.SIGKILL
    assert main(["resume", str(out), "--quiet"]) == 0
    if sig == signal.SIGKILL:
        assert "was left open by a writer that was killed: rebuilt" in (out / "log.txt").read_text()
    with h5py.File(ref / "trajectory.h5") as a, h5py.File(out / "trajectory.h5") as b:
        for name in ("position", "velocity", "angular_velocity", "orientation"):
            assert np.array_equal(a[f"particles/all/{name}/value"][...], b[f"particles/all/{name}/value"][...])
        assert np.array_equal(a["observables/msd/translational"][...], b["observables/msd/translational"][...],
                              equal_nan=True)


def test_presets_when_every_preset_is_invalid(tmp_path, capsys, monkeypatch):
    """Each invalid preset gets a row saying why; no footer about estimates (there are none)."""
    import taichigran.config.presets

    (tmp_path / "broken.toml").write_text("[particles\n")
    (tmp_path / "unstable.toml").write_text("[run]\ndt = 1.0\n")
    monkeypatch.setattr(taichigran.config.presets, "presets_dir", lambda: str(tmp_path))
    code, out, err = run_cli(capsys, "presets")
    assert code == 0, err
    assert "broken" in out and "unstable" in out and out.count("(invalid:") == 2
    assert "wall-time estimates" not in out


def test_a_command_whose_dependencies_are_missing_says_so_in_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "taichigran.analysis.report", None)  # import raises ImportError
    code, _, err = run_cli(capsys, "analyze", tmp_path)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "not available" in err
    code, out, _ = run_cli(capsys, "presets")  # the other commands still work
    assert code == 0 and "quick" in out
