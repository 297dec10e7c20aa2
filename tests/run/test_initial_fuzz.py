"""``initial.from`` sources, fuzzed (issue 36): truncated, zeroed, bit-flipped and foreign files.

The sources are a taichigran trajectory, a checkpoint, a LAMMPS data file and a LAMMPS dump of
the same 30 spheres (written with the project's writers, no run needed), damaged at drawn
offsets, or edited line by line (a token replaced by NaN, a word, a huge number; a line dropped
or repeated; the atom style changed), and foreign files: empty, text, random bytes, a folder.
Reading any of them as ``initial.from`` either gives a state the engine can take (every value
finite, radii positive, every sphere inside the box) or one InputError line; never a traceback.
``taichigran run`` turns that line into exit 2 before the run writes anything
(tests/cli/test_run_fuzz.py runs a few).

In the suite a fixed, derandomized set of examples; the longer fuzz:
``TAICHIGRAN_FUZZ_EXAMPLES=2000 python3 -m pytest -q -n 0 -p no:randomly tests/run/test_initial_fuzz.py``
(docs/testing.md).
"""

import math
import os
import shutil
import tempfile

import numpy as np
import pytest
from hypothesis import event, example, given
from hypothesis import strategies as st

from taichigran.errors import InputError
from taichigran.io.checkpoint import Checkpoint, save_checkpoint
from taichigran.io.dump import container_box, frame_from_state, write_dump
from taichigran.io.lammps.data import write_data
from taichigran.run.initial import load_initial_state

from support.fuzz import fuzz_settings
from support.trajectories import shaken_trajectory

KINDS = ("trajectory.h5", "checkpoint.h5", "data.lammps", "dump.lammpstrj")


@pytest.fixture(scope="module")
def sources():
    """{name: path} of the four intact sources, and the config that reads each of them."""
    folder = tempfile.mkdtemp(prefix="initial-fuzz-")
    data = shaken_trajectory(os.path.join(folder, "trajectory.h5"), n=30)
    cfg = data["cfg"].replace({"particles.diameter": 1e-4, "particles.polydispersity": 0.2})  # its radii: 40-60 um
    last = {k: data[k][-1] for k in ("position", "velocity", "angular_velocity", "orientation")}
    offset = data["box_offset"][-1]
    state = dict(last, radius=data["radius"], mass=data["mass"], container_offset_vector=offset,
                 container_velocity_vector=np.zeros(3), shaking_time=float(data["time"][-1]))
    save_checkpoint(os.path.join(folder, "checkpoint.h5"),
                    Checkpoint(engine={}, state=state, run={}, config_toml=cfg.to_toml()))
    inside = dict(state, position=last["position"] - offset)  # the LAMMPS box is the container at rest
    density = float(data["mass"][0] / (4 / 3 * math.pi * data["radius"][0] ** 3))
    uniform = dict(inside, mass=4 / 3 * math.pi * data["radius"] ** 3 * density)
    write_data(os.path.join(folder, "data.lammps"), uniform, cfg, box=container_box(cfg.box.size))
    write_dump(os.path.join(folder, "dump.lammpstrj"), [frame_from_state(inside, cfg.box.size)])
    cfgs = {"trajectory.h5": cfg, "checkpoint.h5": cfg, "dump.lammpstrj": cfg,
            "data.lammps": cfg.replace({"particles.density": density})}
    yield {k: os.path.join(folder, k) for k in KINDS}, cfgs
    shutil.rmtree(folder, ignore_errors=True)


def read_as_initial(path, cfg):
    """The state of ``path`` as ``initial.from`` of ``cfg``, checked to be one the engine can take;
    or the InputError line."""
    try:
        state = load_initial_state(cfg.replace({"initial.from": path}))
    except InputError as exc:
        assert "\n" not in str(exc), str(exc)
        return str(exc)
    n = cfg.particles.count
    for name in ("position", "velocity", "angular_velocity", "orientation", "radius"):
        value = getattr(state, name)
        assert value.shape[0] == n and np.all(np.isfinite(value)), name
    assert np.all(state.radius > 0)
    assert np.all((state.position >= 0) & (state.position <= np.asarray(cfg.box.size)))
    return None


def test_the_intact_sources_are_read(sources):
    paths, cfgs = sources
    for kind in KINDS:
        assert read_as_initial(paths[kind], cfgs[kind]) is None, kind


def damage(data: bytes, how: str, at: float, size: int, byte: int) -> bytes:
    """``data`` truncated at the fraction ``at``, a block of ``size`` bytes zeroed or filled, a byte
    flipped, or garbage appended."""
    data = bytearray(data)
    i = min(len(data) - 1, int(at * len(data)))
    if how == "truncate":
        del data[i:]
    elif how == "zero":
        data[i:i + size] = bytes(len(data[i:i + size]))
    elif how == "fill":
        data[i:i + size] = bytes([byte]) * len(data[i:i + size])
    elif how == "flip":
        data[i] ^= byte or 1
    else:
        data += bytes([byte]) * size
    return bytes(data)


@fuzz_settings(suite=60)
@given(st.sampled_from(KINDS), st.sampled_from(["truncate", "zero", "fill", "flip", "append"]),
       st.one_of(st.floats(0, 1), st.floats(0, 0.02)), st.integers(1, 5000), st.integers(0, 255))
@example("trajectory.h5", "truncate", 0.5, 1, 0)
@example("checkpoint.h5", "truncate", 0.9, 1, 0)
@example("trajectory.h5", "zero", 0.0, 512, 0)
def test_a_damaged_source_is_read_or_refused_in_one_line(sources, kind, how, at, size, byte):
    paths, cfgs = sources
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, kind)
        with open(paths[kind], "rb") as fh:
            original = fh.read()
        with open(path, "wb") as fh:
            fh.write(damage(original, how, at, size, byte))
        event("read" if read_as_initial(path, cfgs[kind]) is None else "refused")


TOKENS = ["nan", "inf", "-inf", "abc", "1e308", "-1e308", "0", "-1", "", "1 2", "99999999999", "#", "Atoms",
          "ITEM:", "1e-300"]


@fuzz_settings(suite=60)
@given(st.sampled_from(["data.lammps", "dump.lammpstrj"]),
       st.lists(st.tuples(st.sampled_from(["token", "drop", "repeat", "insert"]), st.floats(0, 1),
                          st.integers(0, 12), st.sampled_from(TOKENS)), min_size=1, max_size=3))
@example("data.lammps", [("token", 0.5, 4, "nan")])
@example("dump.lammpstrj", [("token", 0.6, 2, "nan")])
@example("dump.lammpstrj", [("token", 0.6, 5, "-1")])
@example("data.lammps", [("token", 0.0, 0, "")])
@example("dump.lammpstrj", [("token", 1.0, 4, "1e308")])
def test_an_edited_lammps_file_is_read_or_refused_in_one_line(sources, kind, edits):
    paths, cfgs = sources
    with open(paths[kind]) as fh:
        lines = fh.read().splitlines()
    for op, at, column, token in edits:
        i = min(len(lines) - 1, int(at * len(lines)))
        if op == "token":
            words = lines[i].split() or [""]
            words[column % len(words)] = token
            lines[i] = " ".join(words)
        elif op == "drop":
            del lines[i]
        elif op == "repeat":
            lines.insert(i, lines[i])
        else:
            lines.insert(i, token)
        if not lines:
            lines = [""]
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, kind)
        with open(path, "w") as fh:
            fh.write("\n".join(lines) + "\n")
        event("read" if read_as_initial(path, cfgs[kind]) is None else "refused")


@pytest.mark.parametrize("content, message", [
    (b"", "is an empty file"),
    (b"just some text\nof two lines\n", "is not a readable HDF5 file (no HDF5 signature"),
    (bytes(range(256)) * 8, "nor a LAMMPS data or dump file"),
    (b"\x89HDF\r\n\x1a\n" + bytes(64), "is not a readable HDF5 file, corrupt or truncated"),
])
def test_foreign_files_are_refused_in_one_line(sources, tmp_path, content, message):
    paths, cfgs = sources
    path = tmp_path / "source"
    path.write_bytes(content)
    assert message in read_as_initial(str(path), cfgs["trajectory.h5"])


def test_a_data_file_of_another_atom_style_is_refused_in_one_line(sources, tmp_path):
    paths, cfgs = sources
    text = open(paths["data.lammps"]).read()
    atomic = text.replace("Atoms # sphere", "Atoms # atomic")
    for i, line in enumerate(lines := atomic.splitlines()):  # atomic: id type x y z
        words = line.split()
        if len(words) == 7 and words[0].isdigit():
            lines[i] = " ".join(words[:2] + words[4:])
    path = tmp_path / "atomic.data"
    path.write_text("\n".join(lines) + "\n")
    assert "sphere" in read_as_initial(str(path), cfgs["data.lammps"])


def test_a_folder_without_a_run_is_refused(sources, tmp_path):
    paths, cfgs = sources
    assert "holds neither trajectory.h5 nor checkpoint.h5" in read_as_initial(str(tmp_path), cfgs["trajectory.h5"])
