"""TrajectoryWriter / TrajectoryReader on synthetic data: layout, units, round trip, damage."""

import os
import subprocess
import sys
import textwrap

import h5py
import numpy as np
import pytest

from taichigran.config import Config
from taichigran.errors import InputError
from taichigran.io.h5md import MSD_QUANTITIES, OBSERVABLE_UNITS, TrajectoryReader, TrajectoryWriter

N = 7


def _frame(rng, k):
    q = rng.normal(size=(N, 4))
    return dict(
        position=rng.uniform(0, 1e-3, (N, 3)), velocity=rng.normal(size=(N, 3)),
        angular_velocity=rng.normal(size=(N, 3)), orientation=q / np.linalg.norm(q, axis=1, keepdims=True),
        box_edges=np.array([1e-3, 1e-3, 1e-3]), box_offset=np.array([0.0, 0.0, 1e-5 * k]),
    )


def _obs(k):
    return {name: float(k + i) for i, name in enumerate(OBSERVABLE_UNITS)}


LAYOUT = {"waiting_times": [0.0, 0.5], "lags": [1e-6, 1e-5, 1e-4], "lag_steps": [1, 10, 100],
          "per_particle_lags": [1e-5], "body_point_radius": 0.0}


def _write(path, rng, frames=3):
    cfg = Config().replace({"particles.count": N, "box.size": [1e-3, 1e-3, 1e-3]})
    data = [_frame(rng, k) for k in range(frames)]
    with TrajectoryWriter(path, radius=np.full(N, 7e-5), mass=np.full(N, 2.3e-9), config=cfg,
                          msd_layout=LAYOUT, author="tester") as w:
        for k, fr in enumerate(data):
            w.write_frame(10 * k, 1e-6 * k, **fr)
            w.write_observables(10 * k, 1e-6 * k, _obs(k))
        means = {q: np.arange(6.0).reshape(2, 3) + i for i, q in enumerate(MSD_QUANTITIES)}
        w.write_msd(means, packing_fraction=np.array([0.58, 0.6]),
                    per_particle={"translational": [(1, 0, np.arange(N, dtype=float))]})
    return cfg, data


def test_layout_follows_h5md_11_and_units_module(tmp_path, rng):
    path = tmp_path / "t.h5"
    _write(path, rng)
    with h5py.File(path, "r") as f:
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert f["h5md/author"].attrs["name"] == b"tester"
        assert f["h5md/creator"].attrs["name"] == b"taichigran"
        units = f["h5md/modules/units"]
        assert list(units.attrs["version"]) == [1, 0] and units.attrs["system"] == "SI"
        box = f["particles/all/box"]
        assert box.attrs["dimension"] == 3
        assert [b.decode() for b in box.attrs["boundary"]] == ["none"] * 3
        p = f["particles/all"]
        expected = {"position": ("m", (3, N, 3)), "velocity": ("m s-1", (3, N, 3)),
                    "angular_velocity": ("s-1", (3, N, 3)), "orientation": (None, (3, N, 4)),
                    "box/edges": ("m", (3, 3)), "box/offset": ("m", (3, 3))}
        for name, (unit, shape) in expected.items():
            g = p[name]
            assert g["value"].shape == shape
            assert g["value"].attrs.get("unit") == unit
            assert g["time"].attrs["unit"] == "s"
            assert g["step"].dtype == np.int64
            # one frame clock: step/time hard-linked to position's (H5MD requires it for the box)
            assert g["step"].id == p["position/step"].id and g["time"].id == p["position/time"].id
            assert g["value"].chunks is not None and g["value"].compression == "gzip"
            assert g["value"].maxshape[0] is None
        assert p["radius"].attrs["unit"] == "m" and p["mass"].attrs["unit"] == "kg"
        assert list(p["id"][...]) == list(range(N))
        for name, unit in OBSERVABLE_UNITS.items():
            assert f["observables"][name]["value"].attrs.get("unit") == unit
        msd = f["observables/msd"]
        for q in MSD_QUANTITIES:
            assert msd[q].attrs["unit"] == "m+2" and msd[q].shape == (2, 3)
            assert msd["per_particle"][q].shape == (2, 1, N)
        assert msd["lags"].attrs["unit"] == "s"
        par = f["parameters"]
        assert "config_toml" in par.attrs
        assert par["particles"].attrs["count"] == N


def test_round_trip(tmp_path, rng):
    path = tmp_path / "t.h5"
    cfg, data = _write(path, rng)
    with TrajectoryReader(path) as tr:
        assert tr.n_frames == 3 and tr.n_particles == N
        assert list(tr.frame_steps) == [0, 10, 20]
        np.testing.assert_array_equal(tr.frame_times, [0.0, 1e-6, 2e-6])
        for k, fr in enumerate(data):
            got = tr.frame(k)
            for key in ("position", "velocity", "angular_velocity", "orientation", "box_edges", "box_offset"):
                np.testing.assert_array_equal(getattr(got, key), fr[key])
        np.testing.assert_array_equal(tr.read("position", [2, 0]), np.stack([data[2]["position"], data[0]["position"]]))
        assert tr.read("position").shape == (3, N, 3)
        obs = tr.observables()
        assert list(obs["step"]) == [0, 10, 20]
        np.testing.assert_array_equal(obs["coordination_number"], [7.0, 8.0, 9.0])
        s = tr.observable("container_offset")
        assert s.unit == "m"
        msd = tr.msd()
        np.testing.assert_array_equal(msd.waiting_times, [0.0, 0.5])
        np.testing.assert_array_equal(msd.translational, np.arange(6.0).reshape(2, 3))
        np.testing.assert_array_equal(msd.means["body_point"], np.arange(6.0).reshape(2, 3) + 4)
        np.testing.assert_array_equal(msd.per_particle["translational"][1, 0], np.arange(N))
        assert np.all(np.isnan(msd.per_particle["translational"][0, 0]))
        assert np.all(np.isnan(msd.per_particle["rotational"]))
        assert tr.config() == cfg
        assert tr.creator[0] == "taichigran"


def test_reopen_truncates_to_checkpoint_counts(tmp_path, rng):
    path = tmp_path / "t.h5"
    _write(path, rng, frames=4)
    w = TrajectoryWriter.open_existing(path, frames=2, observables=3)
    assert w.frames_written == 2 and w.observables_written == 3
    fr = _frame(rng, 9)
    w.write_frame(99, 9e-6, **fr)
    w.close()
    with TrajectoryReader(path) as tr:
        assert list(tr.frame_steps) == [0, 10, 99]
        np.testing.assert_array_equal(tr.frame(2).position, fr["position"])
        assert tr.observable("packing_fraction_bulk").value.shape == (3,)
    with pytest.raises(InputError, match="fewer than the checkpoint"):
        TrajectoryWriter.open_existing(path, frames=10, observables=3)


_DYING_WRITER = textwrap.dedent("""
    import os, sys
    import numpy as np
    from taichigran.config import Config
    from taichigran.io.h5md import OBSERVABLE_UNITS, TrajectoryWriter
    path, n = sys.argv[1], 7
    rng = np.random.default_rng(5)
    cfg = Config().replace({"particles.count": n, "box.size": [1e-3, 1e-3, 1e-3]})
    w = TrajectoryWriter(path, radius=np.full(n, 7e-5), mass=np.full(n, 2.3e-9), config=cfg)
    def frame(k):
        return dict(position=rng.uniform(0, 1e-3, (n, 3)), velocity=rng.normal(size=(n, 3)),
                    angular_velocity=rng.normal(size=(n, 3)), orientation=np.tile([1.0, 0, 0, 0], (n, 1)),
                    box_edges=np.full(3, 1e-3), box_offset=np.array([0.0, 0.0, 1e-6 * k]))
    for k in range(1, 301):                      # every write flushed (the "checkpointed" part)
        w.write_observables(k, 1e-6 * k, {name: k + 0.5 * i for i, name in enumerate(OBSERVABLE_UNITS)})
        if k % 50 == 0:
            w.write_frame(k, 1e-6 * k, **frame(k))
    w._file.flush = lambda: None                 # then appends that are never flushed, and death
    for k in range(301, 401):
        w.write_observables(k, 1e-6 * k, {name: -1.0 for name in OBSERVABLE_UNITS})
        if k % 50 == 0:
            w.write_frame(k, 1e-6 * k, **frame(k))
    os._exit(0)
""")


def test_writer_that_dies_keeps_every_flushed_row(tmp_path):
    """A writer killed with appends in its caches (here: never flushed, then os._exit, so that the
    instant of death is reproducible) leaves a file that still holds every row flushed before. Before
    the writer used SWMR, the rewritten observable chunk destroyed rows 1..300 (filter failure on
    read). The reader opens the killed file; open_existing rebuilds it (hard links, units, chunk
    filters kept), truncates it to the checkpoint counts, and it opens normally once closed."""
    path = tmp_path / "t.h5"
    p = subprocess.run([sys.executable, "-c", _DYING_WRITER, str(path)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    with pytest.raises(OSError):
        h5py.File(path, "r", locking=False).close()  # marked open for writing by the dead process
    with TrajectoryReader(path) as tr:
        assert tr.n_frames >= 6 and len(tr.observables()["step"]) >= 300
    w = TrajectoryWriter.open_existing(path, frames=6, observables=300)
    w.close()
    assert not os.path.exists(str(path) + ".rebuild")
    with h5py.File(path, "r") as f:
        p_ = f["particles/all"]
        assert p_["velocity/step"] == p_["position/step"] and p_["box/offset/time"] == p_["position/time"]
        assert p_["position/value"].compression == "gzip" and p_["velocity/value"].attrs["unit"] == "m s-1"
    with TrajectoryReader(path) as tr:
        obs = tr.observables()
        k = np.arange(1, 301)
        np.testing.assert_array_equal(obs["step"], k)
        for i, name in enumerate(OBSERVABLE_UNITS):
            np.testing.assert_array_equal(obs[name], k + 0.5 * i)
        np.testing.assert_array_equal(tr.frame_steps, 50 * np.arange(1, 7))
        np.testing.assert_array_equal(tr.read("box_offset")[:, 2], 1e-6 * (50 * np.arange(1, 7)))
        assert tr.config().particles.count == N


def test_reopen_upgrades_a_file_older_than_swmr(tmp_path, rng, monkeypatch):
    """A trajectory in the HDF5 1.8 format without SWMR (as taichigran wrote before) is rebuilt in
    the 1.10 format on reopening and then continues like any other."""
    import taichigran.io.h5md.writer as h5md_writer

    monkeypatch.setattr(h5md_writer, "LIBVER", ("v108", "latest"))
    monkeypatch.setattr(h5py.File, "swmr_mode", property(lambda f: False, lambda f, on: None))
    old = tmp_path / "old.h5"
    _, data = _write(old, rng, frames=4)
    monkeypatch.undo()
    with h5py.File(old, "r") as f:
        assert f.id.get_create_plist().get_version()[0] < 3
    w = TrajectoryWriter.open_existing(old, frames=3, observables=2)
    w.write_frame(99, 9e-6, **_frame(rng, 9))
    w.close()
    with h5py.File(old, "r") as f:
        assert f.id.get_create_plist().get_version()[0] >= 3
    with TrajectoryReader(old) as tr:
        assert list(tr.frame_steps) == [0, 10, 20, 99]
        for k in range(3):
            np.testing.assert_array_equal(tr.frame(k).position, data[k]["position"])
        np.testing.assert_array_equal(tr.msd().means["translational"], np.arange(6.0).reshape(2, 3))


def test_reopening_a_corrupt_file_fails_and_leaves_it_alone(tmp_path, rng):
    good = tmp_path / "good.h5"
    _write(good, rng)
    cut = tmp_path / "cut.h5"
    data = good.read_bytes()[: os.path.getsize(good) // 2]
    cut.write_bytes(data)
    with pytest.raises(InputError) as err:
        TrajectoryWriter.open_existing(cut, frames=1, observables=1)
    assert "\n" not in str(err.value)
    assert cut.read_bytes() == data and not os.path.exists(str(cut) + ".rebuild")


def test_bad_files_give_one_line_input_errors(tmp_path, rng):
    with pytest.raises(InputError, match="not found"):
        TrajectoryReader(tmp_path / "missing.h5")
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"this is not hdf5" * 100)
    with pytest.raises(InputError, match="not a readable HDF5"):
        TrajectoryReader(junk)
    good = tmp_path / "good.h5"
    _write(good, rng)
    cut = tmp_path / "cut.h5"
    cut.write_bytes(good.read_bytes()[: os.path.getsize(good) // 2])
    with pytest.raises(InputError) as err:
        TrajectoryReader(cut)
    assert "\n" not in str(err.value)
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = 1
    with pytest.raises(InputError, match="not a taichigran H5MD"):
        TrajectoryReader(other)


def test_run_directory_path_is_accepted(tmp_path, rng):
    _write(tmp_path / "trajectory.h5", rng)
    with TrajectoryReader(tmp_path) as tr:
        assert tr.n_frames == 3


def test_a_failed_write_gives_the_reserve_back_and_leaves_the_file_closed_and_valid(tmp_path, rng, monkeypatch):
    """While open, the writer holds its space reserve beside the file; a flush that fails (HDF5's
    report of a full disk, as h5py raises it) gives it back, closes the file with the rows
    written before, and raises a WriteError naming the file, again at every later write."""
    from taichigran.errors import WriteError
    from taichigran.io.h5md.writer import RESERVE_SUFFIX, reserve_bytes

    path = tmp_path / "t.h5"
    reserve = tmp_path / ("t.h5" + RESERVE_SUFFIX)
    cfg = Config().replace({"particles.count": N, "box.size": [1e-3, 1e-3, 1e-3]})
    w = TrajectoryWriter(path, radius=np.full(N, 7e-5), mass=np.full(N, 2.3e-9), config=cfg, msd_layout=LAYOUT)
    assert reserve.stat().st_size == reserve_bytes(N) == 2 * 104 * N + 262144
    for k in range(3):
        w.write_frame(10 * k, 1e-6 * k, **_frame(rng, k))
        w.write_observables(10 * k, 1e-6 * k, _obs(k))
    real = h5py.File.flush

    def full(f):
        raise RuntimeError("Unable to synchronously flush file (file write failed: errno = 28, "
                           "error message = 'No space left on device', offset = 4096)")

    monkeypatch.setattr(h5py.File, "flush", full)
    with pytest.raises(WriteError) as err:
        w.write_frame(30, 3e-6, **_frame(rng, 3))
    monkeypatch.setattr(h5py.File, "flush", real)
    assert (err.value.filename, err.value.strerror) == (str(path), "No space left on device")
    assert w.failed is err.value and not reserve.exists()
    with pytest.raises(WriteError):
        w.write_observables(30, 3e-6, _obs(3))
    w.close()  # nothing left to do
    with TrajectoryReader(path) as tr:  # the frame being written when the disk filled was closed in too
        assert tr.n_frames == 4 and list(tr.frame_steps) == [0, 10, 20, 30]
    w = TrajectoryWriter.open_existing(path, frames=3, observables=3)  # what a resume from a checkpoint at 20 does
    assert reserve.exists()
    w.close()
    assert not reserve.exists()
    with TrajectoryReader(path) as tr:
        assert tr.n_frames == 3
