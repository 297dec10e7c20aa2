"""LAMMPS dump files (taichigran.io.dump) read into the analysis' Frames."""

import numpy as np
import pytest

from taichigran.analysis import MSD, frames_from_lammps_dump
from taichigran.errors import InputError
from taichigran.io.dump import write_dump


def test_dump_reads_back_equal_in_id_order_and_feeds_the_msd(tmp_path):
    rng = np.random.default_rng(11)
    n, t, dt, every = 40, 6, 1e-7, 1000
    ids = rng.permutation(n) + 1  # the file lists atoms out of id order
    v = rng.normal(0, 0.01, (n, 3))
    x0 = rng.uniform(0, 1e-3, (n, 3))
    omega = rng.normal(0, 10.0, (n, 3))
    radius = rng.uniform(60e-6, 80e-6, n)
    box = np.array([[0, 1e-3], [0, 1e-3], [0, 2e-3]])
    frames = []
    for k in range(t):
        time = k * every * dt
        frames.append({"step": 5000 + k * every, "box": box, "id": ids, "position": x0 + v * time,
                       "radius": radius, "velocity": v, "angular_velocity": omega})
    path = tmp_path / "dump.lammpstrj"
    write_dump(path, frames)
    fr = frames_from_lammps_dump(path, dt=dt)
    order = np.argsort(ids)
    assert fr.n_frames == t and fr.n_particles == n
    np.testing.assert_array_equal(fr.step, 5000 + every * np.arange(t))
    np.testing.assert_allclose(fr.time, every * dt * np.arange(t), rtol=1e-15)
    for k in range(t):
        np.testing.assert_array_equal(fr.position[k], frames[k]["position"][order])
    np.testing.assert_array_equal(fr.velocity[0], v[order])
    np.testing.assert_array_equal(fr.angular_velocity[0], omega[order])
    np.testing.assert_array_equal(fr.radius, radius[order])
    np.testing.assert_array_equal(fr.box.lower[0], box[:, 0])
    np.testing.assert_array_equal(fr.box.upper[0], box[:, 1])
    # ballistic motion read from the dump: MSD = <v^2> dt^2
    m = MSD(waiting_times=[0.0]).compute(fr.time, fr.position)
    np.testing.assert_allclose(m.msd[0], np.mean(np.sum(v**2, axis=1)) * np.asarray(m.lag_times) ** 2, rtol=1e-9)


def test_dump_times_from_the_file_and_missing_columns(tmp_path):
    box = np.array([[0, 1.0], [0, 1.0], [0, 1.0]])
    path = tmp_path / "timed.dump"
    write_dump(path, [{"step": s, "time": 1e-3 * s, "box": box, "position": np.zeros((3, 3)), "radius": np.ones(3)}
                      for s in (0, 10, 20)])
    fr = frames_from_lammps_dump(path)
    np.testing.assert_allclose(fr.time, [0.0, 0.01, 0.02])
    bare = tmp_path / "bare.dump"
    write_dump(bare, [{"step": 0, "box": box, "position": np.zeros((3, 3))}])
    with pytest.raises(InputError, match="radius"):
        frames_from_lammps_dump(bare, dt=1e-6)
    with pytest.raises(InputError):
        frames_from_lammps_dump(tmp_path / "missing.dump", dt=1e-6)


def test_a_run_directory_reads_into_frames_msd_results_and_config(make_run):
    from taichigran.analysis import RunData
    from taichigran.model.msd import MSDResults

    run = RunData(make_run("read", frames=5, xmu=0.1, seed=4))
    assert run.config.run.seed == 4 and run.config.contact.xmu == 0.1
    msd = run.msd
    assert isinstance(msd, MSDResults) and msd.source == "on-the-fly"
    assert msd.translational.shape == (len(msd.waiting_times), len(msd.lags)) and msd.has_rotation()
    fr = run.frames()
    assert fr.n_frames == 5 and fr.box.lower.shape == (5, 3)
    np.testing.assert_allclose(fr.box.lower[:, 2], fr.container_offset, rtol=1e-12, atol=1e-20)  # floor at w(t)
    assert np.all(fr.box.upper > fr.box.lower)


def test_horizontal_shaking_container_frame_msd_from_frames_equals_the_on_the_fly_one(tmp_path):
    """kind = "horizontal" moves the container along x: RunData's frames carry its displacement
    u(t) from box/offset, so the frames' container-frame MSD and positions subtract x - u_x, as
    the on-the-fly MSD does (frames at every step: the lags are the same)."""
    from taichigran.analysis import RunData
    from taichigran.analysis.msd import container_frame, msd_from_frames
    from taichigran.run.runner import Run

    from support.tiny_run import tiny_config

    dt = 1e-6
    cfg = tiny_config({
        "shaking.kind": "horizontal", "shaking.amplitude": 2e-5, "shaking.frequency": 200.0,
        "shaking.duration": 300 * dt, "output.frame_interval": dt, "output.observable_interval": 0.0,
        "output.msd_waiting_times": [0.0, 100 * dt], "output.msd_per_particle_lags": [50 * dt],
        "output.msd_lags_per_decade": 6})
    Run.create(cfg, tmp_path / "run", quiet=True).execute()
    run = RunData(tmp_path / "run")
    fr = run.frames(fields=())
    on_the_fly = run.msd
    u = fr.container_offset_vector
    assert u.shape == (301, 3) and np.all(u[:, 1:] == 0.0) and np.ptp(u[:, 0]) > 5e-6
    np.testing.assert_array_equal(fr.container_offset, 0.0)  # the z offset of a horizontal motion
    np.testing.assert_allclose(u[:, 0], 2e-5 * np.sin(2 * np.pi * 200.0 * fr.time), rtol=1e-12, atol=1e-20)
    positions = container_frame(fr.position, u)
    np.testing.assert_array_equal(positions[..., 0], fr.position[..., 0] - u[:, None, 0])
    np.testing.assert_array_equal(positions[..., 1:], fr.position[..., 1:])
    ours = msd_from_frames(fr, waiting_times=list(on_the_fly.waiting_times), lags=on_the_fly.lags)
    reached = np.isfinite(on_the_fly.translational_container)
    assert reached.sum() >= 10
    np.testing.assert_allclose(ours.translational_container[reached], on_the_fly.translational_container[reached],
                               rtol=1e-12)
    lab = on_the_fly.translational[reached]
    assert np.max(np.abs(lab / on_the_fly.translational_container[reached] - 1)) > 0.1  # the frames differ
