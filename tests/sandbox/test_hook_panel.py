"""The sandbox's hooks (taichigran.app.hook_panel), without a window: a slider drives a force
hook's parameter in the running simulation; observables and callbacks run on the shaking clock."""

import contextlib
import textwrap

import numpy as np

from taichigran.app.hook_panel import HookPanel, slider_range
from taichigran.config import load_preset
from taichigran.engine import protocol
from taichigran.engine.simulation import Simulation
from taichigran.scripting.hooks import load_hooks

CODE = textwrap.dedent('''
    import taichi as ti

    @ti.func
    def push(i, x, v, omega, radius, mass, t, p):
        return ti.Vector([mass * p.ax, 0.0, 0.0]), ti.Vector([0.0, 0.0, 0.0])

    def mean_vx(ctx):
        return float(ctx.state["velocity"][:, 0].mean())

    def halt(ctx):
        ctx.stop("enough")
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


def test_a_slider_drives_a_force_parameter_and_observables_show(tmp_path):
    (tmp_path / "code.py").write_text(CODE)
    (tmp_path / "p.toml").write_text(textwrap.dedent("""
        [particles]
        count = 2
        [box]
        size = [1e-3, 1e-3, 1e-3]
        [run]
        dt = 1e-6
        [hooks.push]
        force = "code.py:push"
        params = {ax = 2.0}
        [hooks.vx]
        observable = "code.py:mean_vx"
        every = 1e-4
        [hooks.halt]
        callback = "code.py:halt"
        at = [3e-4]
    """))
    cfg = load_preset(tmp_path / "p.toml")
    panel = HookPanel(load_hooks(cfg), log=lambda text: None)
    assert panel.sliders == [("hooks.push", "ax", (0.0, 8.0))] and slider_range(-1.0) == (-4.0, 0.0)
    sim = Simulation(cfg, extra_forces=panel.extra_forces())
    sim.set_state(position=np.array([[3e-4, 5e-4, 5e-4], [7e-4, 5e-4, 5e-4]]))
    protocol.start_shaking(sim)
    sim.step(100)
    panel.after_steps(sim)
    gui = FakeGui()
    gui.slider_values["push.ax"] = 6.0
    panel.draw(gui, sim)
    assert sim.force_parameters("hooks.push") == {"ax": 6.0}
    assert any(t.startswith("vx = ") for t in gui.texts)
    assert panel.latest["vx"] == np.float64(sim.get_state()["velocity"][:, 0].mean())
    v0 = sim.get_state()["velocity"][:, 0].copy()
    sim.step(200)
    dv = sim.get_state()["velocity"][:, 0] - v0
    np.testing.assert_allclose(dv, 6.0 * 200e-6 - 4.0 * 0.5e-6, rtol=1e-9)  # the first half kick: the old ax
    assert panel.stop_reason is None
    panel.after_steps(sim)
    assert panel.stop_reason == "enough"
    sim.close()
