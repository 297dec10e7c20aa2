"""A live run (the sandbox's record): stepped in the caller's slices it writes what a run writes,
and a copy saved half-way resumes headless bitwise to the caller's own continuation."""

import numpy as np
import pytest

from taichigran.engine import protocol
from taichigran.engine.simulation import Simulation
from taichigran.errors import InputError
from taichigran.io.checkpoint import load_checkpoint
from taichigran.run.recording import LiveRun
from taichigran.run.runner import Run

from test_run import assert_same_trajectory, tiny


def _shaking_sim(cfg):
    sim = Simulation(cfg)
    protocol.insert_particles(sim)
    protocol.settle(sim)
    protocol.start_shaking(sim)
    return sim


def test_a_live_run_saved_half_way_resumes_bitwise_to_its_own_continuation(tmp_path):
    cfg = tiny(**{"contact.xmu": 0.2})
    sim = _shaking_sim(cfg)
    with pytest.raises(InputError, match="shaking step 0"):
        sim.step(1)
        LiveRun.start(sim, tmp_path / "never")
    sim.close()
    sim = _shaking_sim(cfg)
    record = LiveRun.start(sim, tmp_path / "live")
    try:
        done = [record.advance(n) for n in (37, 700, 401)]  # slices that are not the events' steps
        assert done == [37, 700, 401] and record.step == 1138 and not record.finished
        saved = record.save_as(tmp_path / "saved")
        with pytest.raises(InputError, match="already exists"):
            record.save_as(tmp_path / "saved")
        ck = load_checkpoint(tmp_path / "saved" / "checkpoint.h5")
        assert ck.run["shake_step"] == 1138 and not ck.run["complete"]
        while not record.finished:
            record.advance(333)
        assert record.step == 3000
        record.finish()
    finally:
        record.close()
        sim.close()
    result = Run.resume(saved, quiet=True).execute()
    assert result.status == "done" and result.step == 3000
    assert_same_trajectory(tmp_path / "live" / "trajectory.h5", tmp_path / "saved" / "trajectory.h5")
    ours, theirs = (load_checkpoint(tmp_path / d / "checkpoint.h5") for d in ("live", "saved"))
    assert ours.run["complete"] and theirs.run["complete"]
    for key, value in ours.engine.items():  # the state and clocks (the list's rebuild bookkeeping may differ)
        if key.startswith("state/") or key in ("step_count", "shaking_steps"):
            assert np.array_equal(np.asarray(value), np.asarray(theirs.engine[key])), key
