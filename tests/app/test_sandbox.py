"""The sandbox under a virtual display: it opens, answers its keys (screenshot, pause, colour
mode, quit), keeps imgui.ini out of the working directory; without a display it says so."""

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

        def press(key, expect):
            subprocess.run(["xdotool", "key", key], env=env, check=True, timeout=10)
            return _wait_for(q, expect, 20, seen)

        press("c", "colour: speed")
        press("space", "paused")
        line = press("p", "screenshot saved to")
        press("space", "resumed")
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
    assert not (tmp_path / "imgui.ini").exists()


def test_sandbox_without_display_points_to_render(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run([sys.executable, "-m", "taichigran.cli", "sandbox", PRESET], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and "no display" in err[0] and "taichigran render" in err[0]
