"""The sandbox's hooks window (taichigran.sandbox.hook_panel): a slider drives a force hook's
parameter through the Lab (logged), the record's observables show their latest values."""

import contextlib
import textwrap

from taichigran.config import load_preset
from taichigran.sandbox.hook_panel import draw_hooks, force_sliders, slider_range
from taichigran.sandbox.lab import Lab

CODE = textwrap.dedent('''
    import taichi as ti

    @ti.func
    def push(i, x, v, omega, radius, mass, t, p):
        return ti.Vector([mass * p.ax, 0.0, 0.0]), ti.Vector([0.0, 0.0, 0.0])

    def mean_vx(ctx):
        return float(ctx.state["velocity"][:, 0].mean())
''')


class FakeGui:
    """Records the widgets; its sliders return the value set in ``slider_values``."""

    def __init__(self):
        self.slider_values, self.texts = {}, []

    @contextlib.contextmanager
    def sub_window(self, name, x, y, w, h):
        yield self

    def slider_float(self, label, value, lo, hi):
        self.last_range = (lo, hi)
        return self.slider_values.get(label, value)

    def text(self, text, color=None):
        self.texts.append(text)


def test_a_slider_drives_a_force_parameter_and_the_records_observables_show(tmp_path):
    (tmp_path / "code.py").write_text(CODE)
    (tmp_path / "p.toml").write_text(textwrap.dedent("""
        [particles]
        count = 20
        [box]
        size = [6e-4, 6e-4, 6e-4]
        [run]
        dt = 1e-6
        threads = 1
        [shaking]
        duration = 2e-3
        [output]
        observable_interval = 1e-4
        msd_waiting_times = []
        msd_per_particle_lags = []
        [hooks.push]
        force = "code.py:push"
        params = {ax = 2.0}
        [hooks.vx]
        observable = "code.py:mean_vx"
        every = 1e-4
    """))
    lab = Lab(load_preset(tmp_path / "p.toml"), out=str(tmp_path / "out"), log=lambda text: None)
    assert force_sliders(lab.hooks) == [("hooks.push", "ax", (0.0, 8.0))] and slider_range(-1.0) == (-4.0, 0.0)
    try:
        lab.reset()
        while lab.phase == "settling":
            lab.advance(5000)
        lab.advance(300)
        gui = FakeGui()
        gui.slider_values["push.ax"] = 6.0
        draw_hooks(gui, lab)
        assert lab.sim.force_parameters("hooks.push") == {"ax": 6.0}
        assert lab.settings.hooks["push"].params == {"ax": 6.0}  # saved with the settings
        assert "hooks.push: ax 2 -> 6" in lab.changes[-1].text
        assert any(t.startswith("vx = ") for t in gui.texts)  # the record's latest value
    finally:
        lab.close()
