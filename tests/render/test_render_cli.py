"""``taichigran render`` end to end on a synthetic run directory: PNG, PNG sequences, a 3-frame
video read back, the back-end fallback without Vulkan, and one-line errors (exit 2)."""

import os

import numpy as np
import pytest
from PIL import Image

from taichigran.cli import main
from taichigran.cli.common import frame_indices
from taichigran.errors import InputError
from taichigran.render.backends import get_renderer
from taichigran.render.frames import Trajectory

from support.render_fixtures import write_trajectory


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    directory, _ = write_trajectory(str(tmp_path_factory.mktemp("run") / "run"), n_frames=3)
    return directory


def test_trajectory_frames(run_dir):
    with Trajectory(run_dir) as traj:
        assert len(traj) == 3
        f = traj[-1]
        assert f.time == pytest.approx(2e-3) and f.packing_fraction == pytest.approx(0.57)
        assert np.allclose(f.box.upper - f.box.lower, 1e-3)
        assert f.box.lower[2] == pytest.approx(2e-5 * np.sin(2 * np.pi * 100 * 2e-3))
        n = len(traj)
        assert frame_indices("all", n, "--frame") == [0, 1, 2] and frame_indices("-1", n, "--frame") == [2]
        assert frame_indices("0:3:2", n, "--frame") == [0, 2]
        with pytest.raises(InputError, match="out of range"):
            frame_indices("3", n, "--frame")


def test_png_of_last_frame(run_dir, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "last.png"
    rc = main(["render", run_dir, "--frame", "last", "--out", str(out), "--size", "320x200", "--color", "coordination"])
    assert rc == 0
    image = np.asarray(Image.open(out))
    assert image.shape[:2] == (200, 320)
    err = capsys.readouterr().err
    assert err.count("back-end") == 1  # says once which back-end rendered
    # spheres are drawn: a good share of the 3-D view is not background (the 64 spheres have
    # no neighbour within 1.02 (r_i + r_j): coordination 0, the dark end of the colour map)
    rgb = image[:, :, :3].astype(int)
    dark = rgb.max(axis=-1) < 128
    assert dark[:, :250].mean() > 0.05
    assert not (tmp_path / "imgui.ini").exists()  # GGUI's ini file stays out of the working directory


def test_png_sequence_and_defaults(run_dir, tmp_path):
    pattern = str(tmp_path / "f_{index}.png")
    assert main(["render", run_dir, "--frame", "all", "--out", pattern, "--size", "160x100", "--backend", "raster",
                 "--quiet", "--cut", "x=0.5e-3", "--camera", "front"]) == 0
    assert sorted(os.listdir(tmp_path)) == ["f_0.png", "f_1.png", "f_2.png"]
    assert main(["render", run_dir, "--size", "160x100", "--backend", "raster"]) == 0
    assert os.path.exists(os.path.join(run_dir, "render", "frame_00002.png"))


def test_video_has_three_frames(run_dir, tmp_path):
    import imageio.v2 as imageio

    video = tmp_path / "compaction.mp4"
    assert main(["render", run_dir, "--video", str(video), "--fps", "5", "--size", "160x96", "--color", "speed",
                 "--backend", "raster", "--quiet"]) == 0
    reader = imageio.get_reader(str(video), "ffmpeg")
    frames = [frame for frame in reader]
    reader.close()
    assert len(frames) == 3
    assert frames[0].shape == (96, 160, 3)


@pytest.mark.parametrize("argv, message", [
    (["--frame", "9"], "out of range"),
    (["--cut", "q=1"], "bad cut"),
    (["--size", "10x10"], "bad size"),
    (["--size", "big"], "bad size"),
    (["--camera", "diagonal"], "unknown camera"),
    (["--range", "3,1"], "--range"),
    (["--video", "out.xyz"], "unsupported video format"),
    (["--video", "out.mp4", "--size", "161x100"], "even"),
    (["--out", "image.jpg"], ".png"),
    (["--color", "temperature"], "invalid choice"),
])
def test_bad_input_one_line_exit_2(run_dir, tmp_path, capsys, argv, message, monkeypatch):
    monkeypatch.chdir(tmp_path)
    try:
        rc = main(["render", run_dir, "--backend", "raster"] + argv)
    except SystemExit as exc:  # argparse's own errors (the CLI's parser: one line, exit 2)
        rc = exc.code
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err


def test_missing_run_dir(tmp_path, capsys):
    assert main(["render", str(tmp_path / "nowhere")]) == 2
    assert "not found" in capsys.readouterr().err


def test_auto_falls_back_to_raster_without_vulkan(tmp_path, monkeypatch):
    monkeypatch.setenv("VK_ICD_FILENAMES", str(tmp_path / "no-such-driver.json"))
    monkeypatch.setenv("VK_DRIVER_FILES", str(tmp_path / "no-such-driver.json"))
    monkeypatch.delenv("TAICHIGRAN_CACHE")  # the user's cache: under XDG_CACHE_HOME
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    renderer = get_renderer("auto")
    assert renderer.name == "raster" and renderer.fallback_reason
    assert os.path.exists(tmp_path / "cache" / "taichigran" / "vulkan-probe.json")  # the answer is cached
    with pytest.raises(InputError, match="Vulkan"):
        get_renderer("ggui")
