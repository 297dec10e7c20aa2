"""The sandbox's experiment without its window (taichigran.sandbox.lab): it records from the first
shaking step; after an intruder, live changes and a tap, "save as run" hands over a run
directory that ``taichigran resume`` continues headless bitwise to the sandbox's own
continuation, dataset by dataset; the log lists the changes in order with their times; the
console's statements run on the stepping thread and its changes are logged."""

import threading

import numpy as np
import pytest

from taichigran.config import Config, load_preset
from taichigran.errors import InputError
from taichigran.io.run_files import check_run_directory
from taichigran.run.runner import Run
from taichigran.sandbox.lab import TAP_KIND, Lab

from support.hdf5 import h5_tree

TINY = {"particles.count": 60, "box.size": [8e-4, 8e-4, 8e-4], "run.dt": 1e-6, "run.threads": 1,
        "shaking.duration": 3e-3, "settle.max_time": 0.2, "output.frame_interval": 5e-4,
        "output.observable_interval": 2e-4, "output.msd_waiting_times": [0.0, 1e-3],
        "output.msd_per_particle_lags": [5e-4], "output.checkpoint_every": 0.0, "output.analyze": False}


def shaking_lab(tmp_path, **over):
    lab = Lab(Config().replace({**TINY, **over}), name="tiny", out=str(tmp_path / "out"), log=lambda text: None)
    lab.reset()
    while lab.phase == "settling":
        lab.advance(5000)
    assert lab.record is not None and lab.record.step == 0
    return lab


def test_save_as_run_after_an_intruder_live_changes_and_a_tap_resumes_bitwise_to_the_sandbox(tmp_path):
    lab = shaking_lab(tmp_path)
    try:
        with pytest.raises(InputError, match="already exists"):
            (tmp_path / "taken").mkdir()
            (tmp_path / "taken" / "file").write_text("x")
            lab.save_run(tmp_path / "taken")
        n0 = lab.sim.n
        assert lab.add_intruder(2.0)
        intruder = lab.intruder
        assert intruder == lab.sim.n - 1 and lab.sim.n < n0 + 1  # the spheres in its way went
        assert lab.sim.get_state()["radius"][intruder] == pytest.approx(1.4e-4)
        assert lab.record.step == 0 and lab.record.sim is lab.sim  # the record began again
        lab.advance(137)
        lab.set_friction(xmu=0.2)
        lab.set_gravity(0.5 * 9.81)
        lab.set_shaking(amplitude=2e-5)
        lab.advance(411)
        before = lab.sim.get_checkpoint()
        u_before = lab.sim.container_offset_vector()
        lab.tap()
        ck = lab.sim.get_checkpoint()
        assert lab.settings.shaking.kind == TAP_KIND and lab.sim.shaking_steps == 548
        # another engine, the same spheres: contact histories kept, the bed moved with the container
        np.testing.assert_array_equal(ck["neighbors/shear"], before["neighbors/shear"])
        shift = lab.sim.container_offset_vector() - u_before
        np.testing.assert_allclose(ck["state/position"] - before["state/position"], np.tile(shift, (lab.sim.n, 1)),
                                   atol=1e-18)
        lab.advance(250)
        assert lab.intruder_height() > 0
        saved = lab.save_run(tmp_path / "saved")
        assert lab.record.step == 798
        while lab.recording:
            lab.advance(300)
        assert lab.record.finished and lab.record.plan.shake_steps == 3000
        ours = h5_tree(lab.record.trajectory_path)
        result = Run.resume(saved, quiet=True).execute()
        assert result.status == "done" and result.step == 3000
        theirs = h5_tree(tmp_path / "saved" / "trajectory.h5")
        assert ours.keys() == theirs.keys() and "observables/msd/translational" in ours
        for name in ours:
            assert np.array_equal(ours[name], theirs[name], equal_nan=True), name
    finally:
        lab.close()
    check_run_directory(saved)  # config.toml is the record's start, as trajectory.h5 stores it
    settings = load_preset(tmp_path / "saved" / "sandbox.toml")
    assert settings.contact.xmu == 0.2 and settings.gravity.g == 0.5 * 9.81 and settings.shaking.kind == TAP_KIND
    assert settings.particles.count == lab.sim.n and settings.shaking.amplitude == 2e-5
    log = (tmp_path / "saved" / "sandbox_log.txt").read_text().splitlines()
    events = ["inserted", "settled", "shaking started", "intruder", "friction", "gravity", "shaking: amplitude",
              "tap:", "saved as run"]
    where = [next((i for i, line in enumerate(log) if e in line), None) for e in events]
    assert None not in where, (events, log)
    assert where == sorted(where), log
    times = [float(line.split("t = ")[1].split(" s")[0]) for line in log]
    assert times == sorted(times)
    assert (tmp_path / "out" / "sandbox_log.txt").read_text().count("\n") >= len(log)


def test_the_consoles_statements_run_between_steps_and_its_changes_are_logged(tmp_path):
    from taichigran.sandbox.console import Console

    lab = shaking_lab(tmp_path, **{"shaking.duration": 0.05})
    console = Console(lab)
    threads = {}

    def record_thread():
        threads["statement"] = threading.get_ident()

    try:
        lab.plot("ident", lambda ctx: 1.0)
        compiled = console.shell.compile("sim.set_shaking(frequency=55.0); record_thread()", "<test>", "exec")
        console.shell.locals["record_thread"] = record_thread
        answer = threading.Thread(target=console.shell.runcode, args=(compiled,))
        answer.start()
        while answer.is_alive():
            lab.advance(50)
            lab.drain()
        assert threads["statement"] == threading.get_ident()  # on the stepping thread
        assert lab.sim.motion.parameters()["frequency"] == 55.0 and lab.settings.shaking.frequency == 55.0
        assert "console: shaking.frequency 100.0 -> 55.0" in lab.changes[-1].text
        failed = lab.submit(lambda: 1 / 0)
        lab.drain()
        ok, exc = failed.get_nowait()
        assert not ok and isinstance(exc, ZeroDivisionError)
        # another motion kind from the console: the same record, the keys of the kind from A and f
        record, step = lab.record, lab.record.step
        run_statement(lab, console, 'sb.set_motion("two-frequency")')
        s = lab.settings.shaking
        assert s.kind == "two-frequency" and (s.amplitude2, s.frequency2) == (1.5e-5, 110.0)
        assert lab.record is record and lab.record.step >= step and lab.record.sim is lab.sim and "motion: sine -> two-frequency" in lab.changes[-1].text
        # poured spheres fall in from above the bed: a new record of N + 12
        n, top = lab.sim.n, _top(lab)
        assert lab.pour(12) and lab.sim.n == n + 12 and lab.record.step == 0
        z = lab.sim.get_state()["position"][n:, 2] - lab.sim.get_state()["container_offset_vector"][2]
        assert np.all(z > top) and "poured 12 spheres" in " ".join(c.text for c in lab.changes[-3:])
    finally:
        console.close()
        lab.close()


def _top(lab):
    s = lab.sim.get_state()
    return float(np.max(s["position"][:, 2] + s["radius"]) - s["container_offset_vector"][2])


def run_statement(lab, console, text):
    """Run one console statement as the shell does: queued, run by the stepping thread's drain."""
    compiled = console.shell.compile(text, "<test>", "exec")
    answer = threading.Thread(target=console.shell.runcode, args=(compiled,))
    answer.start()
    while answer.is_alive():
        lab.advance(20)
        lab.drain()
