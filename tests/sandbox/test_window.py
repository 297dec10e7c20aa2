"""The sandbox's window under a virtual display, driven with keys and clicks (xdotool): a tap, a
pick, a video, a screenshot with its state, a right-click removal, an intruder, and "save as
run" twice (half-way, and once the record is complete: the sandbox's own continuation); the
first, resumed headless, is bitwise the second, dataset by dataset. The console changes a
parameter of the running simulation. Without a display the command says so."""

import json
import os
import queue
import shutil
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from support.hdf5 import h5_tree

TINY = ["--set", "particles.count=60", "--set", "box.size=[0.0008, 0.0008, 0.0008]", "--set", "run.threads=1",
        "--set", "shaking.duration=0.02", "--set", "output.frame_interval=0.0005",
        "--set", "output.observable_interval=0.0002", "--set", "output.msd_waiting_times=[0.0, 0.001]",
        "--set", "output.msd_per_particle_lags=[0.0005]", "--set", "output.analyze=false"]
SIZE = (800, 500)


def _lines(stream, q):
    for line in iter(stream.readline, ""):
        q.put(line.rstrip("\n"))
    q.put(None)


class Sandbox:
    """A ``taichigran sandbox`` process on the virtual display, its output read line by line."""

    def __init__(self, display, tmp_path, *extra, stdin=None):
        self.env = dict(os.environ, DISPLAY=display)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "taichigran.cli", "sandbox", "quick", *TINY, "--size", f"{SIZE[0]}x{SIZE[1]}",
             "--out", str(tmp_path / "out"), *extra],
            cwd=tmp_path, env=self.env, stdin=stdin, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            bufsize=1)
        self.q, self.seen = queue.Queue(), []
        threading.Thread(target=_lines, args=(self.proc.stdout, self.q), daemon=True).start()
        self.window = None

    def wait_for(self, text, timeout=120):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = self.q.get(timeout=max(0.05, end - time.monotonic()))
            except queue.Empty:
                break
            if line is None:
                break
            self.seen.append(line)
            if text in line:
                return line
        raise AssertionError(f"no line with {text!r} within {timeout} s; output so far:\n" + "\n".join(self.seen[-40:]))

    def focus(self):
        self.wait_for("sandbox open", 180)
        out = subprocess.run(["xdotool", "search", "--sync", "--name", "taichigran sandbox"], env=self.env,
                             capture_output=True, text=True, timeout=30).stdout.split()
        self.window = out[0]
        subprocess.run(["xdotool", "windowfocus", "--sync", self.window], env=self.env, check=True, timeout=30)

    def key(self, key, expect, timeout=120):
        subprocess.run(["xdotool", "key", "--window", self.window, key], env=self.env, check=True, timeout=10)
        return self.wait_for(expect, timeout)

    def click(self, x, y, button=1, expect="", timeout=120):
        subprocess.run(["xdotool", "mousemove", "--window", self.window, str(int(x)), str(int(y)), "click",
                        str(button)], env=self.env, check=True, timeout=10)
        return self.wait_for(expect, timeout)

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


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


def _bed_pixel(state_line=None):
    """Where the middle of the settled bed appears in the window (the window's own camera)."""
    from taichigran.sandbox import view
    from taichigran.sandbox.window import PANEL_WIDTH, PLOTS_WIDTH

    box = np.array([8e-4, 8e-4, 8e-4])
    camera = view.view_camera("iso", np.zeros(3), box, SIZE[0], SIZE[1], PANEL_WIDTH, 1.0 - PLOTS_WIDTH)
    (x, y), = camera.project([[4e-4, 4e-4, 1.0e-4]], *SIZE)[0]
    return x, y


def test_the_window_answers_keys_and_clicks_and_hands_its_record_to_a_run(xvfb_display, tmp_path):
    sb = Sandbox(xvfb_display, tmp_path)
    out = tmp_path / "out"
    try:
        sb.focus()
        sb.wait_for("shaking started", 300)  # settled: the record begins
        sb.key("t", "tap: A = 30 um", timeout=300)  # another engine: compiles
        x, y = _bed_pixel()
        picked = sb.click(x, y, expect="picked sphere")
        assert "coordination" in picked and "spin" in picked
        sb.key("v", "recording video to")
        time.sleep(3)
        video = sb.key("v", "video saved to")
        shot = sb.key("p", "screenshot saved to")
        removed = sb.click(x, y, button=3, expect="removed", timeout=300)
        assert "spheres within 0.28 mm" in removed
        sb.wait_for("the record began again")
        sb.key("i", "intruder: diameter 3 d", timeout=300)
        sb.wait_for("the record began again", 300)
        first = sb.key("w", "saved as run")
        assert "(complete)" not in first
        sb.wait_for("the record is complete", 600)
        second = sb.key("w", "saved as run")
        assert "at shaking step 20000 (complete)" in second
        sb.key("Escape", "sandbox closed")
        assert sb.proc.wait(timeout=60) == 0
    finally:
        sb.close()
    # the video and the screenshot with its state
    import imageio.v2 as imageio

    path = video.split("video saved to ", 1)[1].split(" (")[0]
    frames = [f for f in imageio.get_reader(path)]
    assert len(frames) >= 2 and frames[0].shape[:2] == (SIZE[1], SIZE[0])
    png = shot.split("screenshot saved to ", 1)[1]
    from PIL import Image

    image = np.asarray(Image.open(png))[:, :, :3]
    plots = image[:, int(0.75 * SIZE[0]):]
    assert len(np.unique(plots.reshape(-1, 3), axis=0)) > 20  # axes, ticks, labels and curves
    spheres = image[:, int(0.3 * SIZE[0]):int(0.65 * SIZE[0])]
    assert len(np.unique(spheres.reshape(-1, 3), axis=0)) > 50
    state = json.loads(open(os.path.splitext(png)[0] + ".json").read())
    assert state["n"] == 60 and state["shaking_time"] > 0 and "[shaking]" in state["settings_toml"]
    # save as run half-way, resumed headless == the sandbox's own continuation to the end
    half = first.split("saved as run ", 1)[1].split(" at shaking step")[0]
    whole = second.split("saved as run ", 1)[1].split(" at shaking step")[0]
    resumed = subprocess.run([sys.executable, "-m", "taichigran.cli", "resume", half, "--quiet"], cwd=tmp_path,
                             capture_output=True, text=True, timeout=900)
    assert resumed.returncode == 0, resumed.stderr
    ours, theirs = h5_tree(os.path.join(whole, "trajectory.h5")), h5_tree(os.path.join(half, "trajectory.h5"))
    assert ours.keys() == theirs.keys()
    for name in ours:
        assert np.array_equal(ours[name], theirs[name], equal_nan=True), name
    log = open(os.path.join(whole, "sandbox_log.txt")).read()
    for what in ("tap:", "removed", "intruder", "saved as run"):
        assert what in log
    assert (out / "sandbox_log.txt").exists() and not (tmp_path / "imgui.ini").exists()


def test_the_console_changes_a_parameter_of_the_running_simulation(xvfb_display, tmp_path):
    sb = Sandbox(xvfb_display, tmp_path, "--console", stdin=subprocess.PIPE)
    try:
        sb.focus()
        sb.wait_for("Ctrl-D leaves the shell")
        sb.proc.stdin.write("sim.set_shaking(frequency=55.0)\n")
        sb.proc.stdin.write("print('frequency now', sim.motion.parameters()['frequency'], cfg.shaking.frequency)\n")
        sb.proc.stdin.flush()
        sb.wait_for("console: shaking.frequency 100.0 -> 55.0", 300)  # entered in the sandbox log
        assert "frequency now 55.0 55.0" in sb.wait_for("frequency now", 60)
        sb.proc.stdin.close()  # Ctrl-D: the shell closes, the window goes on
        sb.wait_for("console closed; the window goes on")
        sb.key("Escape", "sandbox closed")
        assert sb.proc.wait(timeout=60) == 0
    finally:
        sb.close()
    assert "console: shaking.frequency" in (tmp_path / "out" / "sandbox_log.txt").read_text()


def test_the_sandbox_without_a_display_points_to_render(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run([sys.executable, "-m", "taichigran.cli", "sandbox", "quick"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and "no display" in err[0] and "taichigran render" in err[0]
