"""LAMMPS dump files (taichigran.io.dump): exact round trips, rows sorted by id, broken files
refused, and the frame of a simulation state."""

import numpy as np
import pytest

from taichigran.errors import InputError
from taichigran.io.dump import DUMP_COLUMNS, frame_from_state, read_dump, write_dump

from support.small_box import small_box
from support.text_frames import random_frames


def test_dump_round_trip_is_exact(tmp_path):
    frames = random_frames()
    path = tmp_path / "t.dump"
    write_dump(path, frames[:2])
    write_dump(path, frames[2:], append=True)
    back = read_dump(path)
    assert [f["step"] for f in back] == [0, 1000, 2000]
    for f, b in zip(frames, back):
        assert b["n"] == 25 and b["time"] == f["time"]
        assert b["columns"] == list(DUMP_COLUMNS)
        np.testing.assert_array_equal(b["id"], np.arange(1, 26))
        np.testing.assert_array_equal(b["type"], np.ones(25))
        np.testing.assert_array_equal(b["box"], f["box"])
        for key in ("position", "radius", "velocity", "angular_velocity"):
            np.testing.assert_array_equal(b[key], f[key])
        np.testing.assert_array_equal(b["x"], f["position"][:, 0])


def test_read_dump_sorts_rows_by_id(tmp_path):
    f = random_frames(count=1)[0]
    perm = np.random.default_rng(0).permutation(25)
    shuffled = {k: (v[perm] if isinstance(v, np.ndarray) and v.ndim and len(v) == 25 else v) for k, v in f.items()}
    shuffled["id"] = perm + 1
    path = tmp_path / "s.dump"
    write_dump(path, [shuffled])
    b = read_dump(path)[0]
    np.testing.assert_array_equal(b["id"], np.arange(1, 26))
    np.testing.assert_array_equal(b["position"], f["position"])
    np.testing.assert_array_equal(b["angular_velocity"], f["angular_velocity"])


def test_read_dump_rejects_broken_files(tmp_path):
    path = tmp_path / "t.dump"
    write_dump(path, random_frames(count=1))
    text = path.read_text().splitlines()
    (tmp_path / "cut.dump").write_text("\n".join(text[:-3]) + "\n")
    with pytest.raises(InputError, match="truncated"):
        read_dump(tmp_path / "cut.dump")
    text[12] = text[12] + " 1.0"
    (tmp_path / "bad.dump").write_text("\n".join(text) + "\n")
    with pytest.raises(InputError, match="values for 12 columns"):
        read_dump(tmp_path / "bad.dump")
    with pytest.raises(InputError, match="cannot read"):
        read_dump(tmp_path / "missing.dump")


def test_frame_from_state_is_the_container_at_its_offset(tmp_path):
    cfg, state = small_box()
    state = dict(state, step=7, shaking_time=7e-7, container_offset=2.5e-6)
    frame = frame_from_state(state, cfg.box.size)
    L = cfg.box.size
    np.testing.assert_array_equal(frame["box"], [[0, L[0]], [0, L[1]], [2.5e-6, L[2] + 2.5e-6]])
    write_dump(tmp_path / "f.dump", [frame])
    back = read_dump(tmp_path / "f.dump")[0]
    assert back["step"] == 7 and back["time"] == 7e-7
    np.testing.assert_array_equal(back["angular_velocity"], state["angular_velocity"])
