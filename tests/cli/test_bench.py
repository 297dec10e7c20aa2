"""``taichigran bench`` on a tiny box: the JSON holds every case with the steps it was asked for,
the engine (and LAMMPS) really ran them, the packing is cached, bad options are rejected."""

import json
import os
import subprocess
import sys

import pytest

from taichigran.io import lammps as lmp_io

N, STEPS, WARMUP = 300, 40, 5


def run_bench(tmp_path, *extra):
    out = tmp_path / "bench.json"
    env = dict(os.environ, TAICHIGRAN_CACHE=str(tmp_path / "cache"))
    proc = subprocess.run([sys.executable, "-m", "taichigran", "bench", "--n", str(N), "--steps", str(STEPS),
                           "--warmup", str(WARMUP), "--json", str(out), *extra],
                          capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(out.read_text()), proc.stdout


def test_bench_runs_every_case_for_the_steps_asked(tmp_path):
    result, stdout = run_bench(tmp_path, "--xmu", "0,0.1")
    assert set(result) == {"cases", "scaling", "machine"} and result["scaling"] == []
    cases = result["cases"]
    assert [c["xmu"] for c in cases] == [0.0, 0.1]
    for c in cases:
        assert c["engine"] == "taichigran" and c["n"] == N
        # 40 timed steps in 3 rounds (14 + 13 + 13), each after its own warm-up: the engine's
        # shaking clock advanced by warm-up + round
        assert c["rounds"] == 3 and c["round_steps"] == [14, 13, 13] and c["steps"] == STEPS
        assert c["round_steps_run"] == [WARMUP + k for k in c["round_steps"]]
        for key in ("seconds", "ms_per_step", "particle_steps_per_s", "simulated_s_per_hour", "compile_and_setup_s"):
            assert c[key] > 0, key
        assert 100 < c["bytes_per_particle"] < 2048
        assert c["contacts_per_particle"] > 3  # a settled bed, not a gas
        assert "state" not in c and "cfg" not in c  # the JSON holds numbers, not the engine state
    assert result["machine"]["cores"] == os.cpu_count()
    assert "ms/step" in stdout and "building the settled packing" in stdout
    # the settled packing is cached: a second run does not rebuild it
    _, stdout2 = run_bench(tmp_path, "--xmu", "0", "--rounds", "1")
    assert "building the settled packing" not in stdout2


def test_bench_with_the_drag_hook_times_it_beside_the_plain_case(tmp_path):
    result, stdout = run_bench(tmp_path, "--xmu", "0", "--hook", "drag", "--rounds", "2")
    plain, hooked = result["cases"]
    assert plain["hook"] == "" and hooked["hook"] == "drag" and hooked["steps"] == plain["steps"] == STEPS
    assert hooked["round_steps_run"] == plain["round_steps_run"]
    assert hooked["hook_cost"] == pytest.approx(hooked["ms_per_step"] / plain["ms_per_step"] - 1)
    assert "the drag hook costs" in stdout
    assert "+ drag" in " ".join(stdout.split())  # its table row (rich may wrap the cell)


@pytest.mark.skipif(not lmp_io.lammps_available(), reason=lmp_io.INSTALL_HINT)
def test_bench_against_lammps_runs_the_same_steps(tmp_path):
    result, stdout = run_bench(tmp_path, "--xmu", "0", "--vs-lammps", "--threads", "1")
    case = result["cases"][0]
    lam = case["lammps"]
    assert lam["engine"].startswith("LAMMPS") and lam["n"] == N and lam["ms_per_step"] > 0
    # each of our rounds was followed by a LAMMPS round of the same length, and LAMMPS' own step
    # counter says it ran warm-up + round each time
    assert lam["round_steps"] == case["round_steps"] and lam["steps"] == STEPS
    assert lam["round_steps_run"] == case["round_steps_run"]
    assert len(case["round_ratios"]) == 3 and case["ratio"] > 0
    assert "speed-up per round" in stdout and "LAMMPS" in stdout


def test_bench_from_a_lammps_data_file_in_each_order_and_after_shaking(tmp_path):
    """--from a data file (60 spheres): its N, each --order, and --shaken's row after shaking."""
    import math

    import numpy as np

    from support.tiny_run import tiny_config

    rng = np.random.default_rng(4)
    side = 8e-4
    grid = (np.stack(np.meshgrid(*[np.arange(4) * 2e-4 + 1e-4] * 3, indexing="ij"), axis=-1)).reshape(-1, 3)
    radius = np.full(60, 7e-5)
    state = dict(position=grid[rng.permutation(64)[:60]], velocity=np.zeros((60, 3)), angular_velocity=np.zeros((60, 3)),
                 radius=radius, mass=1600.0 * 4.0 / 3.0 * math.pi * radius**3)
    cfg = tiny_config()  # 60 spheres in the 0.8 mm box
    lmp_io.write_data(tmp_path / "bed.data", state, cfg, box=[[0.0, side]] * 3)
    for order in ("shuffled", "as-is"):
        result, stdout = run_bench(tmp_path, "--from", str(tmp_path / "bed.data"), "--order", order, "--xmu", "0",
                                   "--rounds", "1", "--shaken", "2e-6")
        case = result["cases"][0]
        assert case["n"] == 60 and case["steps"] == STEPS
        after = case["after_shaking"]
        assert after["shaken_s"] == pytest.approx(2e-6, rel=1e-12) and after["ms_per_step"] > 0
        assert case["steps_run"] == WARMUP + STEPS  # the steps timed at the start of shaking
        # shaken 2 steps of 1e-6 s, continued at the bench's 1e-7 s from 20 steps on its clock
        assert after["steps_run"] == [20 + WARMUP + STEPS]  # one round
        assert after["round_ratios"] == [pytest.approx(after["ms_per_step"] / case["ms_per_step"])]
        # the list is rebuilt in the untimed steps after each new state (set, continued, re-sorted);
        # in the timed ones no sphere moves half a skin (2.1 um) relative to the walls: the free
        # spheres fall < 1 nm in those 4.5 us, the walls move < 0.1 um
        assert after["rebuilds_while_timed"] == 0 and case["rebuilds_while_timed"] == 0
        assert ("resorted_ms_per_step" in after) == (order == "shuffled")  # as-is: the reordering is off
        assert f"order {order}" in stdout and "after 2e-06 s of shaking" in stdout
        assert "shaking the bed 2e-06 s" in stdout  # once per packing and order: then cached
    _, stdout = run_bench(tmp_path, "--from", str(tmp_path / "bed.data"), "--order", "as-is", "--xmu", "0",
                          "--rounds", "1", "--shaken", "2e-6")
    assert "shaking the bed" not in stdout


def test_a_shaken_checkpoint_continues_at_the_bench_time_step_with_the_same_state_and_container():
    """--shaken's state: shaken at dt 1e-6 s (rows reordered), then taken over by a simulation at
    1e-7 s: the same particles, spins and histories, id for id, and the same container phase."""
    import numpy as np

    from taichigran import Simulation
    from taichigran.benchmark import speed as bench
    from taichigran.engine.ordering import ReorderPolicy

    base = bench.settled_packing(300, threads=1, log=lambda m: None)
    packing = bench.ordered(base, "shuffled")
    n = len(packing["radius"])
    cfg = bench.bench_config(n, float(packing["box"][0]), float(packing["box"][2]), 0.1, threads=1)
    policy = ReorderPolicy(check_steps=5, decay=0.0, min_particles=0)  # reorder at every second check
    shaker = Simulation(bench.bench_config(n, float(packing["box"][0]), float(packing["box"][2]), 0.0, dt=1e-6, threads=1))
    shaker.reorder_policy = policy
    shaker.set_state(position=packing["position"], radius=packing["radius"])
    shaker.start_shaking()
    shaker.step(30)
    ck = dict(shaker.get_checkpoint(), **{"bench/shake_dt": 1e-6})
    assert shaker.reorders >= 1
    sim = Simulation(cfg)
    bench.continue_shaken(sim, ck, 0.1)
    a, b = shaker.get_state(), sim.get_state()
    for k in ("position", "velocity", "angular_velocity", "orientation"):
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    np.testing.assert_array_equal(sim.particle_ids, shaker.particle_ids)
    assert sim.shaking_steps == 300 and sim.shaking_time == pytest.approx(shaker.shaking_time, rel=1e-12)
    assert sim.container_offset() == pytest.approx(shaker.container_offset(), rel=1e-9, abs=1e-15)
    assert sim.container_velocity() == pytest.approx(shaker.container_velocity(), rel=1e-9)
    assert sim.cfg.contact.xmu == sim.cfg.wall.xmu == 0.1
    sim.step(10)  # and it runs on
    assert np.all(np.isfinite(sim.get_state()["position"]))
    shaker.close()
    sim.close()


def test_bench_contention_runs_every_case_with_its_runs_side_by_side(tmp_path):
    """``--contention``: each case's runs are processes of their own, started together; the first
    to finish stops the others after their current call, so each took at most the steps asked and
    at least one call's; every taichigran and (where it loads) LAMMPS case is in the table."""
    extra = ("--vs-lammps",) if lmp_io.lammps_available() else ()
    result, stdout = run_bench(tmp_path, "--contention", "--xmu", "0", "--rounds", "1", *extra)
    (c,) = result["contention"]
    assert c["n"] == N and c["xmu"] == 0.0 and c["steps"] == STEPS and c["rounds"] == 1
    rows = c["rows"]
    assert len(rows) == (9 if extra else 6)
    for r in rows:
        assert len(r["rates"]) == r["copies"] == (2 if r["situation"] == "two at once" else 1)
        assert all(v > 0 for v in r["rates"]) and r["together"] == pytest.approx(sum(r["rates"]))
        assert r["round_together"] and r["workers"][0]
    default = [r for r in rows if r["engine"] == "taichigran" and r["threads"] == 0]
    assert {tuple(r["workers"][0]) for r in default} <= {(1,), (2,), (1, 1), (1, 2), (2, 1), (2, 2)}
    assert all(w == [1] * len(w) for r in rows if r["threads"] == 1 for w in r["workers"])
    text = " ".join(stdout.split())
    assert "two default runs at once: together" in text and "beside a busy process" in text
    assert ("taichigran (default threads) over LAMMPS" in text) == bool(extra)


@pytest.mark.parametrize("option, value, message", [("--xmu", "zero", "--xmu"), ("--rounds", "0", "--rounds"),
                                                    ("--lammps-skin", "0", "--lammps-skin"),
                                                    ("--scaling", "1", "--n >= 2"),
                                                    ("--from", "no-such-bed.data", "--from"),
                                                    ("--shaken", "-1", "--shaken"), ("--shake-dt", "0", "--shake-dt")])
def test_bench_rejects_bad_options(tmp_path, option, value, message):
    proc = subprocess.run([sys.executable, "-m", "taichigran", "bench", option, value],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and message in proc.stderr
    assert "Traceback" not in proc.stderr


def test_building_the_packing_shows_a_progress_bar_with_an_eta(tmp_path, monkeypatch):
    """The settling passes a callback through Simulation.settle(progress=...) to the run's
    progress bar (a stand-in simulation: the real settling takes minutes)."""
    import numpy as np
    from rich.console import Console

    from taichigran.benchmark import speed as bench
    from taichigran.engine import simulation
    from taichigran.ui import Progress

    class Settling:
        n = 8

        def __init__(self, cfg):
            self.cfg = cfg

        def insert_particles(self):
            pass

        def settle(self, progress=None):
            for t in (0.1, 0.2, 0.3):
                progress(t, 1e-3)
            return 0.3

        def get_state(self):
            return {"position": np.zeros((8, 3)), "radius": np.full(8, 7e-5)}

        def close(self):
            pass

    monkeypatch.setenv("TAICHIGRAN_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(simulation, "Simulation", Settling)
    console = Console(record=True, width=120, force_terminal=True)
    updates = []
    progress = Progress(console=console)
    monkeypatch.setattr(progress, "update", lambda done, t, **kw: (updates.append(done), Progress.update(progress, done, t, **kw)))
    bench.settled_packing(8, log=lambda msg: None, progress=progress)
    assert updates == [0.1, 0.2, 0.3]
    text = console.export_text()
    assert "settle" in text and "ETA" in text and "t = 0.3000 s" in text
    assert os.path.exists(tmp_path / "cache" / "bench-packing-8.npz")
