"""Preset-driven runs on tiny systems: resume == uninterrupted bitwise, on-the-fly MSD == MSD from
stored frames, initial.from, blow-ups."""

import numpy as np
import pytest

from taichigran.config import Config
from taichigran.errors import InputError, SimulationError
from taichigran.io.checkpoint import load_checkpoint
from taichigran.io.h5md import TrajectoryReader
from taichigran.model.packing import REPORT_ORDER, report_text
from taichigran.run.directory import RunDirectoryLock
from taichigran.run.runner import Run

from support.quaternions import rotation_matrix
from support.hdf5 import h5_tree
from support.tiny_run import tiny_config


def tiny(**over) -> Config:
    """The tiny system (support.tiny_run), 3,000 shaking steps."""
    return tiny_config({"shaking.duration": 3e-3, "output.frame_interval": 5e-4, "output.observable_interval": 2e-4,
                        "output.msd_waiting_times": [0.0, 1e-3], "output.msd_per_particle_lags": [5e-4], **over})


def assert_same_trajectory(a, b):
    ta, tb = h5_tree(a), h5_tree(b)
    assert ta.keys() == tb.keys()
    for k in ta:
        assert ta[k].shape == tb[k].shape, k
        if ta[k].dtype.kind == "f":
            assert np.array_equal(ta[k], tb[k], equal_nan=True), k
        else:
            assert np.array_equal(ta[k], tb[k]), k


def test_resume_equals_uninterrupted_bitwise(tmp_path):
    cfg = tiny()
    a = Run.create(cfg, tmp_path / "A", quiet=True).execute()
    assert a.status == "done" and a.step == 3000
    # the summary names every packing fraction it gives, the box-independent core first
    with TrajectoryReader(tmp_path / "A") as tr:
        last = {d: float(tr.observable(f"packing_fraction_{d}").value[-1]) for d in REPORT_ORDER}
    assert a.message.endswith("; final packing fraction: " + report_text(last))
    assert a.message.split("final packing fraction: ")[1].startswith("core ")
    assert all(f"{d} " in a.message for d in REPORT_ORDER) and a.message in (tmp_path / "A" / "log.txt").read_text()
    stopped = Run.create(cfg, tmp_path / "B", quiet=True).execute(stop_at_step=1100)
    assert stopped.status == "interrupted" and 1100 <= stopped.step < 3000
    ck = load_checkpoint(tmp_path / "B" / "checkpoint.h5")
    assert ck.run["shake_step"] == stopped.step and not ck.run["complete"]
    # the trajectory of the stopped run is readable and holds exactly what precedes the checkpoint
    with TrajectoryReader(tmp_path / "B") as tr:
        assert tr.n_frames == ck.writers["frames"] and tr.frame_steps[-1] <= stopped.step
    # a directory another process holds (here: another lock of this one) is neither resumed nor overwritten
    before = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "B").iterdir()}
    held = RunDirectoryLock(str(tmp_path / "B"))
    with pytest.raises(InputError, match="in use by another taichigran process"):
        Run.resume(tmp_path / "B", quiet=True)
    with pytest.raises(InputError, match="in use by another taichigran process"):
        Run.create(cfg, tmp_path / "B", overwrite=True, quiet=True)
    held.release()
    assert {p.name: p.stat().st_mtime_ns for p in (tmp_path / "B").iterdir()} == before
    done = Run.resume(tmp_path / "B", quiet=True).execute()
    assert done.status == "done" and done.step == 3000
    assert_same_trajectory(tmp_path / "A" / "trajectory.h5", tmp_path / "B" / "trajectory.h5")
    again = Run.resume(tmp_path / "B", quiet=True).execute()
    assert again.status == "complete"
    log = (tmp_path / "B" / "log.txt").read_text()
    assert "stopped at shaking step" in log and "resuming at shaking step" in log


def test_on_the_fly_msd_equals_msd_from_every_stored_frame(tmp_path):
    """Frames at every step; pair friction on so that the particles rotate."""
    dt = 1e-6
    R = 3e-5
    cfg = tiny(**{"shaking.duration": 400 * dt, "output.frame_interval": dt, "output.observable_interval": 0.0,
                  "output.msd_waiting_times": [0.0, 100 * dt], "output.msd_per_particle_lags": [50 * dt],
                  "output.msd_lags_per_decade": 6, "output.body_point_radius": R, "contact.xmu": 0.1})
    Run.create(cfg, tmp_path / "run", quiet=True).execute()
    with TrajectoryReader(tmp_path / "run") as tr:
        msd = tr.msd()
        steps = tr.frame_steps
        assert list(steps) == list(range(401))
        pos = tr.read("position")
        omega = tr.read("angular_velocity")
        q = tr.read("orientation")
        w = tr.read("box_offset")[:, 2]
        r = tr.radius
    rot = rotation_matrix(q)
    assert np.any(omega != 0)
    for wi, tw in enumerate(msd.waiting_times):
        s0 = int(round(tw / dt))
        for li, lag in enumerate(msd.lag_steps):
            s1 = s0 + int(lag)
            if s1 > 400:
                assert np.isnan(msd.translational[wi, li])
                continue
            dx = pos[s1] - pos[s0]
            assert msd.translational[wi, li] == pytest.approx(np.mean(np.sum(dx**2, 1)), rel=1e-12)
            dxc = dx.copy()
            dxc[:, 2] -= w[s1] - w[s0]
            assert msd.translational_container[wi, li] == pytest.approx(np.mean(np.sum(dxc**2, 1)), rel=1e-12)
            d_rot = rot[s1] - rot[s0]
            bp = np.mean([np.sum((R * d_rot @ e) ** 2, axis=1) for e in np.eye(3)], axis=0)
            assert msd.body_point[wi, li] == pytest.approx(np.mean(bp), rel=1e-9, abs=1e-30)
            # rotation integrals from the stored full-step omega (trapezoid): equal up to O(dt^2)
            omega_int = np.sum(0.5 * (omega[s0:s1] + omega[s0 + 1:s1 + 1]) * dt, axis=0)
            vec = np.mean(r**2 * np.sum(omega_int**2, axis=1))
            ab = np.mean((r * np.sum(0.5 * (np.linalg.norm(omega[s0:s1], axis=2)
                                            + np.linalg.norm(omega[s0 + 1:s1 + 1], axis=2)) * dt, axis=0)) ** 2)
            assert msd.rotational_vector[wi, li] == pytest.approx(vec, rel=2e-2)
            assert msd.rotational[wi, li] == pytest.approx(ab, rel=2e-2)
            # |int w| <= int |w| (up to the rounding of the running sums since creation)
            assert msd.rotational[wi, li] >= msd.rotational_vector[wi, li] * (1 - 1e-6)
    p = list(msd.lag_steps).index(50)
    for wi, tw in enumerate(msd.waiting_times):
        s0 = int(round(tw / dt))
        per = msd.per_particle["translational"][wi, 0]
        np.testing.assert_allclose(per, np.sum((pos[s0 + 50] - pos[s0]) ** 2, axis=1), rtol=1e-12)
        assert np.mean(per) == pytest.approx(msd.translational[wi, p], rel=1e-12)


def _synthetic_source(tmp_path):
    """A trajectory of three frames built from a real settled state S dilated in z about the floor
    (the tiny bed's centres' box is too flat for a packing fraction below 0.75): by 1.9, then
    twice by 1.5 (higher phi), each in a container displaced by w_k and moving at w'_k."""
    from taichigran.analysis.packing import packing_fraction_centers
    from taichigran.io.h5md import OBSERVABLE_UNITS, TrajectoryWriter

    cfg = tiny(**{"shaking.duration": 2e-4, "output.msd_waiting_times": [0.0]})
    Run.create(cfg, tmp_path / "real", quiet=True).execute()
    with TrajectoryReader(tmp_path / "real") as tr:
        s = tr.frame(-1)
        radius, mass = tr.radius, tr.mass
    settled = s.position.copy()
    settled[:, 2] -= s.box_offset[2]
    base, dilated = settled.copy(), settled.copy()
    base[:, 2] = radius + 1.5 * (settled[:, 2] - radius)
    dilated[:, 2] = radius + 1.9 * (settled[:, 2] - radius)
    offsets, wvel = [1e-5, -2e-5, 2.5e-5], [0.01, -0.015, 0.005]
    rng = np.random.default_rng(3)
    vel = rng.normal(0, 1e-3, (3, len(radius), 3))
    with TrajectoryWriter(tmp_path / "src.h5", radius=radius, mass=mass, config=cfg) as w:
        for k, pos in enumerate([dilated, base, base]):
            lab = pos.copy()
            lab[:, 2] += offsets[k]
            w.write_frame(100 * k, 1e-4 * k, position=lab, velocity=vel[k], angular_velocity=np.zeros_like(lab),
                          orientation=s.orientation, box_edges=np.asarray(cfg.box.size), box_offset=[0, 0, offsets[k]])
            obs = dict.fromkeys(OBSERVABLE_UNITS, 0.0)
            obs["container_velocity"] = wvel[k]
            w.write_observables(100 * k, 1e-4 * k, obs)
    phi = packing_fraction_centers(base, radius)
    assert packing_fraction_centers(dilated, radius) < phi < 0.75
    return tmp_path / "src.h5", base, vel[1], wvel[1], radius, phi


def test_initial_from_takes_the_first_frame_reaching_phi(tmp_path):
    src, base, vel, wv_src, radius, phi = _synthetic_source(tmp_path)
    cfg = tiny(**{"initial.from": str(src), "initial.at_packing_fraction": phi - 1e-9,
                  "contact.xmu": 0.1, "shaking.duration": 2e-4, "shaking.phase": 0.3,
                  "output.msd_waiting_times": [0.0]})
    Run.create(cfg, tmp_path / "dense", quiet=True).execute()
    with TrajectoryReader(tmp_path / "dense") as tr:
        first = tr.frame(0)
        np.testing.assert_array_equal(first.position, base)  # frame 1, in the container frame
        wv_new = 3e-5 * 2 * np.pi * 100 * np.cos(0.3)
        expect = vel.copy()
        expect[:, 2] += wv_new - wv_src
        np.testing.assert_allclose(first.velocity, expect, rtol=0, atol=1e-18)
        np.testing.assert_array_equal(tr.radius, radius)
        assert tr.config().contact.xmu == 0.1
        assert tr.config().initial.source == str(src)
    assert "initial.from: frame 1 " in (tmp_path / "dense" / "log.txt").read_text()
    import json

    record = json.loads((tmp_path / "dense" / "initial_state.json").read_text())
    assert record["frame"] == 1 and record["threshold"] == pytest.approx(phi - 1e-9)
    assert record["packing_fraction"]["centers"] == pytest.approx(phi, rel=1e-12)
    assert set(record["packing_fraction"]) == {"centers", "surfaces", "bulk", "core"}
    # the last state when at_packing_fraction = 0
    last = tiny(**{"initial.from": str(src), "shaking.duration": 1e-4, "output.msd_waiting_times": [0.0]})
    Run.create(last, tmp_path / "last", quiet=True).execute()
    assert "initial.from: frame 2 " in (tmp_path / "last" / "log.txt").read_text()
    never = tiny(**{"initial.from": str(src), "initial.at_packing_fraction": 0.74})
    with pytest.raises(InputError, match="never reaches packing fraction 0.74"):
        Run.create(never, tmp_path / "x", quiet=True)
    wrong_n = tiny(**{"initial.from": str(src), "particles.count": 50})
    with pytest.raises(InputError, match="has 60 particles but particles.count = 50"):
        Run.create(wrong_n, tmp_path / "y", quiet=True)
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_blow_up_stops_names_the_particle_and_keeps_the_last_checkpoint(tmp_path):
    cfg = tiny()
    Run.create(cfg, tmp_path / "run", quiet=True).execute(stop_at_step=1000)
    before = load_checkpoint(tmp_path / "run" / "checkpoint.h5").run["shake_step"]
    run = Run.resume(tmp_path / "run", quiet=True)
    v = run.sim.get_state()["velocity"]
    v[7] = [0.0, 0.0, 50.0]  # 5 cm per 1,000 steps: through the lid
    run.sim.set_state(velocity=v)
    with pytest.raises(SimulationError, match="particle 7") as err:
        run.execute()
    assert "last good checkpoint" in str(err.value) and "\n" not in str(err.value)
    assert load_checkpoint(tmp_path / "run" / "checkpoint.h5").run["shake_step"] == before
    with TrajectoryReader(tmp_path / "run") as tr:
        assert np.all(np.isfinite(tr.read("position")))
    assert "simulation failed" in (tmp_path / "run" / "log.txt").read_text()


def test_the_log_says_when_and_why_the_workers_changed_and_the_trajectory_is_the_same(tmp_path):
    """A run on a made-up busy machine (two workers 10x slower than one, the load average above
    the cores) goes on one worker and says so in log.txt; its datasets are bitwise those of a run
    on two workers throughout."""
    from taichigran.engine.worker_count import WorkerCount

    class Busy(WorkerCount):
        def __init__(self):
            super().__init__(wait_ns=lambda: None, load=lambda: 9.0, cores=2)

        def launched(self, workers, steps, seconds, step, measured=True):
            super().launched(workers, steps, steps * (1e-4 if workers > 1 else 1e-5), step, measured)

    cfg = tiny(**{"particles.count": 300, "box.size": [1.2e-3, 1.2e-3, 1.2e-3], "settle.ke_threshold": 0.1,
                  "output.msd_waiting_times": [0.0]})
    runs = {}
    for name in ("busy", "fixed"):
        run = Run.create(cfg, tmp_path / name, quiet=True)
        assert run.sim.workers == 2
        if name == "busy":
            run.sim.worker_count = Busy()
        else:
            run.sim.worker_count.adapting = False
        runs[name] = run
        assert run.execute().status == "done"
    changes = runs["busy"].sim.worker_count.changes
    assert [(c.before, c.after) for c in changes][:1] == [(2, 1)]
    log = (tmp_path / "busy" / "log.txt").read_text()
    assert "CPU workers 2 -> 1 at step " in log and "the load average is 9.0 on 2 cores" in log
    assert "CPU workers" not in (tmp_path / "fixed" / "log.txt").read_text()
    assert_same_trajectory(tmp_path / "busy" / "trajectory.h5", tmp_path / "fixed" / "trajectory.h5")
