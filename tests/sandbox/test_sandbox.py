"""The sandbox under a virtual display: it opens, answers its keys (screenshot, pause, colour
mode, quit) and its presets window, draws its live plots, keeps imgui.ini out of the working
directory; without a display it says so. Headless: the plot buffers hold phi and the kinetic
energy of each update, and picking a preset rebuilds the simulation from it."""

import contextlib
import os
import queue
import shutil
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

PRESET = os.path.join(os.path.dirname(__file__), "..", "..", "presets", "quick.toml")
SMALL = ["--set", "particles.count=120", "--set", "box.size=[0.0012, 0.0012, 0.0012]"]


def _lines(stream, q):
    for line in iter(stream.readline, ""):
        q.put(line.rstrip("\n"))
    q.put(None)


def _wait_for(q, text, timeout, seen):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            line = q.get(timeout=max(0.05, end - time.monotonic()))
        except queue.Empty:
            break
        if line is None:
            break
        seen.append(line)
        if text in line:
            return line
    raise AssertionError(f"no line with {text!r} within {timeout} s; output so far:\n" + "\n".join(seen[-30:]))


@pytest.fixture
def xvfb_display():
    if not (shutil.which("Xvfb") and shutil.which("xdotool")):
        message = "needs Xvfb and xdotool (apt-get install xvfb xdotool)"
        if os.environ.get("TAICHIGRAN_REQUIRE_GGUI") == "1":
            pytest.fail(message)
        pytest.skip(message)
    from taichigran.render.ggui import vulkan_available

    ok, reason = vulkan_available("cpu")
    if not ok:
        if os.environ.get("TAICHIGRAN_REQUIRE_GGUI") == "1":
            pytest.fail(f"no Vulkan device ({reason})")
        pytest.skip(f"no Vulkan device ({reason})")
    read, write = os.pipe()
    server = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
                              pass_fds=(write,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write)
    with os.fdopen(read) as fh:
        number = fh.readline().strip()
    yield f":{number}"
    server.terminate()
    server.wait(timeout=10)


def test_sandbox_opens_and_answers_keys(xvfb_display, tmp_path):
    env = dict(os.environ, DISPLAY=xvfb_display)
    shots = tmp_path / "shots"
    proc = subprocess.Popen(
        [sys.executable, "-m", "taichigran.cli", "sandbox", PRESET, *SMALL, "--size", "640x400",
         "--screenshots", str(shots), "--frames", "20000"],
        cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1,
    )
    q, seen = queue.Queue(), []
    threading.Thread(target=_lines, args=(proc.stdout, q), daemon=True).start()
    try:
        _wait_for(q, "sandbox open", 90, seen)
        window = subprocess.run(["xdotool", "search", "--sync", "--name", "taichigran sandbox"], env=env,
                                capture_output=True, text=True, timeout=20).stdout.split()[0]
        subprocess.run(["xdotool", "windowfocus", "--sync", window], env=env, check=True, timeout=20)

        def press(key, expect, timeout=20):
            subprocess.run(["xdotool", "key", key], env=env, check=True, timeout=10)
            return _wait_for(q, expect, timeout, seen)

        press("c", "colour: speed", timeout=120)  # the first key waits for the first frame: the kernels compile
        press("space", "paused")
        line = press("p", "screenshot saved to")
        press("space", "resumed")
        press("space", "paused")  # no steps after the rebuild: the new box's kernels need not compile here
        # the presets window (top right, one button per bundled preset, quick the last): a click rebuilds
        from taichigran.app.sandbox import PRESETS_WIDTH
        from taichigran.config import bundled_presets

        names = list(bundled_presets())
        x, y = int((1 - PRESETS_WIDTH) * 640) + 30, 35 + 23 * names.index("quick")
        subprocess.run(["xdotool", "mousemove", "--window", window, str(x), str(y), "click", "1"], env=env,
                       check=True, timeout=10)
        assert "preset quick: 1500 spheres in a 1.69 x 1.69 x 1.69 mm box" in _wait_for(q, "preset quick", 120, seen)
        press("Escape", "sandbox closed")
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    path = line.split("screenshot saved to ", 1)[1]
    from PIL import Image

    image = np.asarray(Image.open(path))
    assert image.shape[:2] == (400, 640)
    assert len(np.unique(image.reshape(-1, image.shape[-1]), axis=0)) > 20  # spheres, box and panel, not blank
    # the live plots in the lower left: white background, the phi (red, blue) and energy (green) curves
    from taichigran.app.plots import BULK_COLOR, CENTERS_COLOR, ENERGY_COLOR
    from taichigran.app.sandbox import PANEL_WIDTH

    corner = image[int(0.63 * 400):, int(0.02 * 640):int((PANEL_WIDTH - 0.02) * 640), :3].astype(int)
    for color in (CENTERS_COLOR, BULK_COLOR, ENERGY_COLOR, (1.0, 1.0, 1.0)):
        near = np.abs(corner - np.round(255 * np.asarray(color))).max(axis=-1) <= 40
        assert near.sum() >= 20, color
    assert not (tmp_path / "imgui.ini").exists()


def test_sandbox_without_display_points_to_render(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run([sys.executable, "-m", "taichigran.cli", "sandbox", PRESET], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and "no display" in err[0] and "taichigran render" in err[0]


def _small_sandbox(overrides=None, **kw):
    from taichigran.app.plots import LivePlots
    from taichigran.app.sandbox import Sandbox
    from taichigran.config import load_preset

    cfg = load_preset(PRESET, overrides={"particles.count": 120, "box.size": [0.0012, 0.0012, 0.0012],
                                         **(overrides or {})})
    sandbox = Sandbox(cfg, steps_per_frame=300, log=lambda text: None, name="small",
                      plots=LivePlots(capacity=50, phi_cost_share=0.0), **kw)
    sandbox.reset()
    return sandbox


def test_sandbox_plots_hold_phi_and_kinetic_energy_of_each_update():
    from taichigran.analysis.packing import PackingFraction
    from taichigran.model.box import Box

    sandbox = _small_sandbox()
    sim, expected = sandbox.sim, []
    try:
        for _ in range(6):
            sandbox.advance()
            s = sim.get_state()
            x, r, m = s["position"], s["radius"], s["mass"]
            solid = np.sum(4.0 / 3.0 * np.pi * r**3)
            centers = solid / np.prod(x.max(axis=0) - x.min(axis=0))
            kinetic = np.sum(0.5 * m * np.sum(s["velocity"] ** 2, axis=1)) + np.sum(
                0.5 * 0.4 * m * r**2 * np.sum(s["angular_velocity"] ** 2, axis=1))
            ratio = kinetic / sim.n / (sim.cfg.particle_mass * abs(sim.cfg.gravity.g) * sim.cfg.particles.diameter)
            lower, upper = sim.container_bounds()
            bulk = PackingFraction().compute(x, r, Box(lower, upper)).bulk
            expected.append((sim.time, centers, bulk, np.log10(ratio)))
        t, centers, bulk, energy = map(np.array, zip(*expected))
        plots = sandbox.plots
        assert len(plots.phi) == len(plots.energy) == 6
        np.testing.assert_allclose(plots.phi.time, t, rtol=1e-12)
        np.testing.assert_allclose(plots.energy.time, t, rtol=1e-12)
        np.testing.assert_allclose(plots.phi.values("centers"), centers, rtol=1e-9)
        np.testing.assert_allclose(plots.phi.values("bulk"), bulk, rtol=1e-9)
        np.testing.assert_allclose(plots.energy.values("log10_ratio"), energy, rtol=1e-6, atol=1e-9)
        assert np.all(np.diff(t) > 0) and np.all((bulk > 0) & (bulk < 0.74))  # a bed being inserted: loose
        legend = "\n".join(plots.legend())
        assert f"{centers[-1]:.4f}" in legend and f"{bulk[-1]:.4f}" in legend and f"{energy[-1]:.2f}" in legend
    finally:
        sandbox.sim.close()


def test_picking_a_preset_rebuilds_the_simulation_from_it():
    from taichigran.config import bundled_presets, load_preset

    sandbox = _small_sandbox()
    try:
        assert "quick" in sandbox.presets and not any(n.startswith("sweep") for n in sandbox.presets)
        sandbox.advance()
        assert sandbox.sim.n == 120 and len(sandbox.plots.energy) == 1
        sandbox.pick_preset("quick")
        quick = load_preset(bundled_presets()["quick"])
        assert sandbox.name == "quick" and sandbox.phase == "settling"
        assert sandbox.sim.n == quick.particles.count == 1500
        np.testing.assert_array_equal(sandbox.sim.box, quick.box.size)
        assert sandbox.cfg0.shaking.amplitude == quick.shaking.amplitude and sandbox.sim.time == 0.0
        assert len(sandbox.plots.phi) == 0 and len(sandbox.plots.energy) == 0  # a new simulation, new curves
        np.testing.assert_allclose(sandbox.camera.target[:2], np.asarray(quick.box.size[:2]) / 2, rtol=0.2)
    finally:
        sandbox.sim.close()


class _PanelGui:
    """Stands in for the GGUI window and its gui: records the sliders drawn; a slider returns the
    value set in ``moves`` (label -> value), else the value it was given as a float32 (as imgui does)."""

    def __init__(self, moves=None):
        self.moves, self.sliders = dict(moves or {}), []

    @contextlib.contextmanager
    def sub_window(self, name, x, y, w, h):
        yield self

    def slider_float(self, label, value, lo, hi):
        self.sliders.append(label)
        return self.moves.get(label, float(np.float32(value)))

    def text(self, text, color=None):
        pass

    def button(self, label):
        return False

    def get_window_shape(self):
        return (1280, 800)


def _draw_panel(sandbox, moves=None):
    gui = _PanelGui(moves)
    sandbox.window = gui
    sandbox.panel(gui, sandbox.frame())
    return gui


TAPS = {"shaking.kind": "taps", "shaking.amplitude": 3e-5, "shaking.tap_duration": 2e-3, "shaking.tap_period": 1e-2}


def test_the_shaking_sliders_are_those_of_the_motion_and_send_only_its_keys():
    taps = _small_sandbox(overrides=TAPS)
    try:
        before = taps.sim.motion.parameters()
        assert "frequency" not in before and taps.gamma is None
        gui = _draw_panel(taps)
        assert "A [um]" in gui.sliders and "f [Hz]" not in gui.sliders  # taps have no frequency slider
        assert taps.sim.motion.parameters() == before  # sliders left alone change nothing, bitwise
        _draw_panel(taps, {"A [um]": 20.0, "f [Hz]": 50.0})
        assert taps.sim.motion.parameters() == {**before, "amplitude": pytest.approx(2e-5, rel=1e-12)}
        taps.set_shaking(amplitude=1e-5, frequency=80.0)  # the frequency is not the motion's: not sent
        assert taps.sim.motion.parameters() == {**before, "amplitude": 1e-5}
        assert taps.sim.cfg.shaking.amplitude == 1e-5
    finally:
        taps.sim.close()
    sine = _small_sandbox()
    try:
        assert "f [Hz]" in _draw_panel(sine).sliders and sine.gamma == pytest.approx(sine.sim.gamma)
        _draw_panel(sine, {"f [Hz]": 55.0})
        assert sine.sim.motion.parameters()["frequency"] == 55.0 and sine.sim.cfg.shaking.frequency == 55.0
        assert sine.gamma == pytest.approx(sine.sim.motion.law.gamma(abs(sine.cfg0.gravity.g)), rel=1e-12)
    finally:
        sine.sim.close()
