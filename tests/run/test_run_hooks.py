"""User code in preset-driven runs: observables stored in H5MD, callbacks that steer and stop,
the code recorded in the run directory, and what happens when it fails."""

import json
import os
import textwrap

import numpy as np
import pytest

from taichigran.cli import main
from taichigran.config import load_preset
from taichigran.errors import InputError
from taichigran.io.checkpoint import load_checkpoint
from taichigran.io.h5md import TrajectoryReader
from taichigran.run.runner import Run

from support.tiny_run import tiny_toml

# the tiny run of tests/run/test_run.py (its compiled engine is in the offline cache)
PRESET = tiny_toml({"shaking.duration": 3e-3, "output.frame_interval": 5e-4, "output.observable_interval": 2e-4,
                    "output.msd_waiting_times": [0.0, 1e-3], "output.msd_per_particle_lags": [5e-4]})

CODE = textwrap.dedent('''
    import math
    import numpy as np
    import taichi as ti

    def top(ctx, fraction=1.0):
        s = ctx.state
        return float(np.quantile(s["position"][:, 2] - s["container_offset"], fraction))

    def mean_velocity(ctx):
        return ctx.state["velocity"].mean(axis=0)

    def fails_late(ctx, after):
        if ctx.step > after:
            raise RuntimeError("the detector is saturated")
        return 0.0

    def nan_late(ctx, after):
        return math.nan if ctx.step > after else 1.0

    def stop_at(ctx, t):
        if ctx.time >= t:
            ctx.log(f"stopping at {ctx.time}")
            ctx.stop(f"t >= {t}")

    @ti.func
    def blows_up(i, x, v, omega, radius, mass, t, p):
        f = ti.Vector([0.0, 0.0, 0.0])
        if t > p.after:
            f[2] = ti.sqrt(-1.0 - t)  # NaN
        return f, ti.Vector([0.0, 0.0, 0.0])
''')


def write_preset(tmp_path, hooks: str):
    (tmp_path / "code.py").write_text(CODE)
    path = tmp_path / "hooked.toml"
    path.write_text(PRESET + textwrap.dedent(hooks))
    return str(path)


def test_a_user_observable_in_h5md_equals_numpy_on_the_stored_frames(tmp_path):
    """top (every 5e-4 s = the frame interval) and an array observable (every 1e-3 s) are stored
    under /observables/NAME with step, time, value and unit; at every frame step, top equals the
    same numpy expression on the stored frame, bitwise."""
    preset = write_preset(tmp_path, """
        [hooks.top]
        observable = "code.py:top"
        every = 5e-4
        unit = "m"
        params = {fraction = 0.9}
        [hooks.mean_v]
        observable = "code.py:mean_velocity"
        every = 1e-3
        unit = "m s-1"
    """)
    out = tmp_path / "run"
    assert main(["run", preset, "--out", str(out), "--quiet"]) == 0
    with TrajectoryReader(out) as tr:
        assert sorted(tr.user_observable_names) == ["mean_v", "top"]
        top, mean_v = tr.observable("top"), tr.observable("mean_v")
        assert top.unit == "m" and mean_v.unit == "m s-1"
        assert list(top.step) == list(range(0, 3001, 500)) and list(mean_v.step) == [0, 1000, 2000, 3000]
        assert mean_v.value.shape == (4, 3)
        np.testing.assert_allclose(top.time, top.step * 1e-6, rtol=1e-12)
        assert list(tr.frame_steps) == list(top.step)
        for k in range(tr.n_frames):
            f = tr.frame(k)
            assert top.value[k] == float(np.quantile(f.position[:, 2] - f.box_offset[2], 0.9))
        assert set(tr.observables()) >= {"step", "time", "packing_fraction_centers"}
        assert "top" not in tr.observables()
        code = tr.code()
    code = {c["name"]: c for c in code}
    assert sorted(code) == ["hooks.mean_v", "hooks.top"]
    manifest = json.loads((out / "hooks" / "manifest.json").read_text())
    assert [m["name"] for m in manifest] == ["hooks.top", "hooks.mean_v"]
    assert (out / "hooks" / "code.py").read_text() == CODE
    assert manifest[0]["sha256"] == code["hooks.top"]["sha256"] and manifest[0]["copy"] == os.path.join("hooks", "code.py")
    assert main(["analyze", str(out), "--figures", "observables"]) == 0
    assert (out / "analysis" / "observables.png").exists()


def test_a_callback_stops_the_run_cleanly(tmp_path):
    preset = write_preset(tmp_path, """
        [hooks.stop]
        callback = "code.py:stop_at"
        every = 1e-4
        params = {t = 1.2e-3}
    """)
    result = Run.create(load_preset(preset), tmp_path / "run", quiet=True).execute()
    assert result.status == "done" and result.step == 1200 and "t >= 0.0012" in result.message
    ck = load_checkpoint(tmp_path / "run" / "checkpoint.h5")
    assert ck.run["complete"] and ck.run["shake_step"] == 1200 and "hooks.stop" in ck.run["code_sha256"]
    with TrajectoryReader(tmp_path / "run") as tr:
        assert tr.frame_steps[-1] == 1200 and tr.observables()["step"][-1] == 1200
    assert "stopping at 0.0012" in (tmp_path / "run" / "log.txt").read_text()


def test_python_callbacks_steer_the_simulation(tmp_path):
    """A callback at 1e-3 s switches pair friction on and halves the amplitude: the engine has
    both from then on, and the stored container offset follows the new amplitude."""
    cfg = load_preset(write_preset(tmp_path, ""))

    def steer(ctx):
        ctx.sim.set_friction(xmu=0.1)
        ctx.sim.set_shaking(amplitude=0.5 * ctx.sim.cfg.shaking.amplitude)

    run = Run.create(cfg, tmp_path / "run", quiet=True)
    run.add_callback("steer", steer, at=[1e-3])
    assert run.execute().status == "done"
    assert run.sim.cfg.contact.xmu == 0.1 and run.sim.cfg.shaking.amplitude == 0.5 * cfg.shaking.amplitude
    with TrajectoryReader(tmp_path / "run") as tr:
        w = tr.observable("container_offset")
    late = w.time > 1e-3
    expected = 0.5 * cfg.shaking.amplitude * np.sin(2 * np.pi * cfg.shaking.frequency * w.time[late])
    np.testing.assert_allclose(w.value[late], expected, rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("hook, message", [
    ('observable = "code.py:fails_late"\nparams = {after = 1500}',
     "hooks.bad raised RuntimeError at shaking step 1600: the detector is saturated"),
    ('observable = "code.py:nan_late"\nparams = {after = 1500}', "hooks.bad returned NaN or inf at shaking step 1600"),
    ('callback = "code.py:fails_late"\nevery = 2e-4\nparams = {after = 1500}',
     "hooks.bad raised RuntimeError at shaking step 1600"),
])
def test_a_failing_hook_exits_3_naming_it_and_the_step_and_keeps_the_data(tmp_path, capsys, hook, message):
    preset = write_preset(tmp_path, f"[hooks.bad]\n{hook}\n" + ("every = 2e-4\n" if "observable" in hook else ""))
    out = tmp_path / "run"
    assert main(["run", preset, "--out", str(out), "--quiet", "--set", "output.checkpoint_every=1e-9"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    with TrajectoryReader(out) as tr:  # everything up to the failure is there and reads back
        assert list(tr.frame_steps) == [0, 500, 1000, 1500]
        tr.verify()
        assert tr.frame(-1).position.shape == (60, 3)
    ck = load_checkpoint(out / "checkpoint.h5")
    assert 0 < ck.run["shake_step"] <= 1600 and not ck.run["complete"]


def test_a_force_hook_producing_nan_exits_3_naming_the_hooks_and_the_step(tmp_path, capsys):
    preset = write_preset(tmp_path, '[hooks.boom]\nforce = "code.py:blows_up"\nparams = {after = 1.5e-3}\n')
    out = tmp_path / "run"
    assert main(["run", preset, "--out", str(out), "--quiet"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "hooks.boom" in err[0] and "became NaN at step" in err[0], err
    with TrajectoryReader(out) as tr:
        assert list(tr.frame_steps) == [0, 500, 1000, 1500]
        tr.verify()


def test_bad_hooks_exit_2_before_anything_is_written(tmp_path, capsys):
    preset = write_preset(tmp_path, '[hooks.drag]\nforce = "code.py:top"\n')
    out = tmp_path / "run"
    assert main(["run", preset, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "hooks.drag" in err[0] and "must be a @ti.func" in err[0]
    assert not out.exists()
    assert main(["info", preset]) == 2


def test_resume_refuses_a_changed_hook_file_unless_allowed(tmp_path, capsys):
    preset = write_preset(tmp_path, '[hooks.top]\nobservable = "code.py:top"\nunit = "m"\n')
    out = tmp_path / "run"
    assert Run.create(load_preset(preset), out, quiet=True).execute(stop_at_step=1000).status == "interrupted"
    (tmp_path / "code.py").write_text(CODE + "\n# edited\n")
    assert main(["resume", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "hooks.top" in err[0] and "changed since the run started" in err[0]
    assert main(["resume", str(out), "--quiet", "--allow-changed-hooks", "--no-analyze"]) == 0
    with TrajectoryReader(out) as tr:
        assert list(tr.observable("top").step) == list(range(0, 3001, 200))


def test_a_python_observable_added_again_after_a_resume_goes_on_bitwise(tmp_path):
    """Run.add_observable on a resumed run: the record goes on where the interruption left it,
    equal to an uninterrupted run's; one the run did not record is refused, and one not added
    again is named in the log."""
    cfg = load_preset(write_preset(tmp_path, ""))

    def mean_height(ctx):
        s = ctx.state
        return float(np.mean(s["position"][:, 2] - s["container_offset"]))

    whole = Run.create(cfg, tmp_path / "whole", quiet=True)
    whole.add_observable("mean_height", mean_height, unit="m", every=4e-4)
    assert whole.execute().status == "done"
    for name in ("part", "dropped"):
        part = Run.create(cfg, tmp_path / name, quiet=True)
        part.add_observable("mean_height", mean_height, unit="m", every=4e-4)
        assert part.execute(stop_at_step=1300).status == "interrupted"
    resumed = Run.resume(tmp_path / "part", quiet=True)
    with pytest.raises(InputError, match="did not record this observable"):
        resumed.add_observable("top", mean_height, unit="m")
    resumed.add_observable("mean_height", mean_height, unit="m", every=4e-4)
    assert resumed.execute().status == "done"
    with TrajectoryReader(tmp_path / "whole") as a, TrajectoryReader(tmp_path / "part") as b:
        wa, wb = a.observable("mean_height"), b.observable("mean_height")
        assert list(wa.step) == sorted(set(range(0, 3001, 400)) | {3000})  # every 4e-4 s, and the end
        assert list(wb.step) == list(wa.step) and np.array_equal(wb.value, wa.value)
    dropped = Run.resume(tmp_path / "dropped", quiet=True)
    assert dropped.execute().status == "done"
    assert "observable mean_height is not recorded after the resume" in (tmp_path / "dropped" / "log.txt").read_text()
