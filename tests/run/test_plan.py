"""The cost model of ``taichigran info``, ``presets`` and the sweep's ETA (taichigran.run.plan)."""

import json

import pytest

from taichigran.config import config_from_toml
from taichigran.run import plan


def config(n, threads=1):
    return config_from_toml(f"[particles]\ncount = {n}\n[run]\nthreads = {threads}\n", "test")


def write_cache(folder, entries, key="cpu/1/frictionless"):
    (folder / "throughput.json").write_text(json.dumps({key: entries}))


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("TAICHIGRAN_CACHE", str(tmp_path))
    return tmp_path


def test_without_measurements_the_built_in_model(cache):
    step, source = plan.seconds_per_step(config(2000))
    assert source == "built-in cost model"
    assert step == pytest.approx(plan.STEP_OVERHEAD_S + 2000 / plan.PARTICLE_STEPS_PER_S)


def test_a_tiny_test_system_says_nothing_about_a_large_one(cache):
    # 60 spheres at 1.4e-4 s per step (a stalled machine, mostly overhead) would predict 4.7 ms
    # per step for 2,000 spheres, 14x the built-in model: it is ignored
    write_cache(cache, [{"n": 60, "seconds_per_step": 1.4e-4, "when": 0}])
    assert plan.seconds_per_step(config(2000))[1] == "built-in cost model"


def test_the_median_of_the_nearest_size_scaled_linearly(cache):
    rates = [3.0e-4, 3.1e-4, 9.0e-4, 2.9e-4, 3.2e-4]  # one run slowed by another job
    write_cache(cache, [{"n": 2000, "seconds_per_step": r, "when": 0} for r in rates]
                + [{"n": 1500, "seconds_per_step": 5e-3, "when": 0}])
    step, source = plan.seconds_per_step(config(4000))
    assert source == "measured on this machine (N = 2000)"
    per_particle = (3.1e-4 - plan.STEP_OVERHEAD_S) / 2000
    assert step == pytest.approx(plan.STEP_OVERHEAD_S + per_particle * 4000)


def test_measurements_of_other_threads_are_not_used(cache):
    write_cache(cache, [{"n": 2000, "seconds_per_step": 1e-3, "when": 0}], key="cpu/2/frictionless")
    assert plan.seconds_per_step(config(2000, threads=1))[1] == "built-in cost model"


def test_a_corrupt_cache_falls_back(cache):
    (cache / "throughput.json").write_text("{not json")
    assert plan.seconds_per_step(config(2000))[1] == "built-in cost model"
    (cache / "throughput.json").write_text(json.dumps({"cpu/1/frictionless": [{"n": "x"}]}))
    assert plan.seconds_per_step(config(2000))[1] == "built-in cost model"
