"""``taichigran bench`` runs on a tiny box and reports self-consistent numbers."""

import json
import subprocess
import sys

import pytest

from taichigran.io import lammps as lmp_io


def run_bench(tmp_path, *extra):
    out = tmp_path / "bench.json"
    env = {"TAICHIGRAN_CACHE": str(tmp_path / "cache")}
    import os

    env = dict(os.environ, **env)
    proc = subprocess.run([sys.executable, "-m", "taichigran", "bench", "--n", "300", "--steps", "40",
                           "--warmup", "5", "--json", str(out), *extra],
                          capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(out.read_text()), proc.stdout


def test_bench_reports_sane_numbers(tmp_path):
    result, stdout = run_bench(tmp_path, "--xmu", "0,0.1")
    cases = result["cases"]
    assert [c["xmu"] for c in cases] == [0.0, 0.1]
    for c in cases:
        assert c["n"] == 300 and c["steps"] == 40
        assert c["seconds"] > 0
        assert c["ms_per_step"] == pytest.approx(1e3 * c["seconds"] / c["steps"])
        assert c["particle_steps_per_s"] == pytest.approx(c["n"] * c["steps"] / c["seconds"])
        assert c["simulated_s_per_hour"] == pytest.approx(3600 / (c["seconds"] / c["steps"]) * 1e-7)
        assert 100 < c["bytes_per_particle"] < 2048
        assert c["contacts_per_particle"] > 3  # a settled bed, not a gas
        # the 40 timed steps ran in 3 rounds (14 + 13 + 13): totals over the rounds
        assert c["rounds"] == 3 and len(c["round_ms_per_step"]) == 3
        assert min(c["round_ms_per_step"]) <= c["ms_per_step"] <= max(c["round_ms_per_step"])
    assert "ms/step" in stdout
    # the settled packing is cached: a second run does not rebuild it
    again, stdout2 = run_bench(tmp_path, "--xmu", "0")
    assert "building the settled packing" not in stdout2


@pytest.mark.skipif(not lmp_io.lammps_available(), reason=lmp_io.INSTALL_HINT)
def test_bench_against_lammps_prints_the_ratio(tmp_path):
    result, stdout = run_bench(tmp_path, "--xmu", "0", "--vs-lammps", "--threads", "1")
    case = result["cases"][0]
    assert case["lammps"]["ms_per_step"] > 0
    assert case["ratio"] == pytest.approx(case["lammps"]["ms_per_step"] / case["ms_per_step"])
    # each of our rounds was followed by a LAMMPS round of the same length
    assert case["lammps"]["steps"] == case["steps"] == 40 and case["lammps"]["rounds"] == 3
    assert case["round_ratios"] == pytest.approx(
        [b / a for a, b in zip(case["round_ms_per_step"], case["lammps"]["round_ms_per_step"])])
    assert "speed-up per round" in stdout
    assert "LAMMPS" in stdout and "speed-up" in stdout


@pytest.mark.parametrize("option, value", [("--xmu", "zero"), ("--rounds", "0")])
def test_bench_rejects_bad_options(tmp_path, option, value):
    proc = subprocess.run([sys.executable, "-m", "taichigran", "bench", option, value],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and option in proc.stderr
