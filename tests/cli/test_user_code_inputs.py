"""User code named outside [hooks]: a motion class (``shaking.kind = "file.py:Class"``) and a
gravity function (``gravity.function = "file.py:g"``) are listed by ``taichigran info`` and
recorded in RUN/hooks with their sha256, and a resume with a changed motion file is refused; and
``--set hooks.NAME.params.KEY=VALUE`` overrides a hook parameter (an unknown hook or key: exit 2,
one line)."""

import hashlib
import json
import textwrap

import pytest

from taichigran.cli import main
from taichigran.config import load_preset
from taichigran.run.runner import Run

from support.tiny_run import tiny_toml

PRESET = tiny_toml({"output.frame_interval": 5e-4, "output.observable_interval": 5e-4,
                    "output.msd_waiting_times": [0.0], "output.msd_per_particle_lags": [5e-4]})

MOTION = textwrap.dedent('''
    import math

    import taichi as ti

    from taichigran.engine.container import ContainerMotion
    from taichigran.model import shaking


    @ti.data_oriented
    class Sine(ContainerMotion):
        """The paper's sinusoid, written as a user would."""

        def __init__(self):
            self.p = ti.field(ti.f64, shape=2)

        def set(self, amplitude, frequency, phase):
            super().set(amplitude, frequency, phase)
            self.p[0], self.p[1] = amplitude, 2.0 * math.pi * frequency

        @ti.func
        def offset(self, t):
            return self.p[0] * ti.sin(self.p[1] * t)

        @ti.func
        def velocity(self, t):
            return self.p[0] * self.p[1] * ti.cos(self.p[1] * t)

        def offset_py(self, t):
            return shaking.offset(self.amplitude, self.frequency, 0.0, t)

        def velocity_py(self, t):
            return shaking.velocity(self.amplitude, self.frequency, 0.0, t)
''')

GRAVITY = textwrap.dedent('''
    import taichi as ti


    @ti.func
    def earth(t):
        return ti.Vector([0.0, 0.0, -9.81], ti.f64)
''')

DRAG = textwrap.dedent('''
    import taichi as ti


    @ti.func
    def drag(i, x, v, omega, radius, mass, t, p):
        return -mass * p.gamma * v, ti.Vector([0.0, 0.0, 0.0])
''')


def _sha(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_motion_class_and_a_gravity_function_are_listed_recorded_and_checked_on_resume(tmp_path, capsys):
    (tmp_path / "motion.py").write_text(MOTION)
    (tmp_path / "gravity.py").write_text(GRAVITY)
    preset = tmp_path / "coded.toml"
    preset.write_text(PRESET + textwrap.dedent("""
        [shaking]
        kind = "motion.py:Sine"
        duration = 2e-3
        [gravity]
        schedule = "function"
        function = "gravity.py:earth"
    """))
    motion_sha, gravity_sha = _sha(tmp_path / "motion.py"), _sha(tmp_path / "gravity.py")
    assert main(["info", str(preset)]) == 0
    hooks = [line for line in capsys.readouterr().out.splitlines() if line.startswith("# hook")]
    assert len(hooks) == 2
    assert "shaking.kind: kind" in hooks[0] and str(tmp_path / "motion.py") in hooks[0] and motion_sha in hooks[0]
    assert "gravity.function: function" in hooks[1] and str(tmp_path / "gravity.py") in hooks[1] and gravity_sha in hooks[1]

    out = tmp_path / "run"
    assert Run.create(load_preset(preset), out, quiet=True).execute(stop_at_step=1000).status == "interrupted"
    manifest = {m["name"]: m for m in json.loads((out / "hooks" / "manifest.json").read_text())}
    assert sorted(manifest) == ["gravity.function", "shaking.kind"]
    for name, file, sha in (("shaking.kind", "motion.py", motion_sha), ("gravity.function", "gravity.py", gravity_sha)):
        assert manifest[name]["sha256"] == sha and manifest[name]["file"] == str(tmp_path / file)
        assert (out / manifest[name]["copy"]).read_bytes() == (tmp_path / file).read_bytes()

    (tmp_path / "motion.py").write_text(MOTION + "\n# edited\n")
    capsys.readouterr()
    assert main(["resume", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "shaking.kind" in err[0] and "changed since the run started" in err[0]
    (tmp_path / "motion.py").write_text(MOTION)  # restored: the resume goes on
    assert main(["resume", str(out), "--quiet", "--no-analyze"]) == 0


def _drag_preset(tmp_path):
    (tmp_path / "drag.py").write_text(DRAG)
    preset = tmp_path / "drag.toml"
    preset.write_text(PRESET + textwrap.dedent("""
        [shaking]
        duration = 5e-4
        [hooks.drag]
        force = "drag.py:drag"
        params = {gamma = 20.0}
    """))
    return preset


def test_set_overrides_a_hook_parameter(tmp_path):
    preset = _drag_preset(tmp_path)
    out = tmp_path / "run"
    assert main(["run", str(preset), "--set", "hooks.drag.params.gamma=5", "--out", str(out), "--quiet"]) == 0
    stored = load_preset(out / "config.toml")
    assert stored.hooks["drag"].params == {"gamma": 5.0}
    assert load_preset(preset).hooks["drag"].params == {"gamma": 20.0}  # the preset's own is untouched


@pytest.mark.parametrize("key,message", [
    ("hooks.wind.params.gamma=5", "the preset has no hook 'wind' (its hooks: drag)"),
    ("hooks.drag.params.beta=5", "the force hook hooks.drag has no parameter 'beta' (its params: gamma)"),
    ("hooks.drag.gamma=5", "must have the form hooks.NAME.params.KEY"),
    ("hooks.drag.params.gamma=fast", "parameter gamma must be a number"),
])
def test_set_of_an_unknown_hook_or_parameter_exits_2_with_one_line(tmp_path, capsys, key, message):
    preset = _drag_preset(tmp_path)
    out = tmp_path / "run"
    assert main(["run", str(preset), "--set", key, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not out.exists()
