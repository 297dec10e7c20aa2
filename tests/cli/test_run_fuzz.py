"""Full runs of fuzzed presets (issue 36): what passes every check runs and does what it says.

``taichigran run`` of a tiny preset (60 spheres, 2 ms of shaking, one thread, no analysis) with
drawn ``--set`` values, drawn ``[hooks]`` that misbehave inside the step, and damaged
``initial.from`` sources: exit 0 (the run is complete and reads back), 2 (bad input, one line)
or 3 (the simulation failed: user code that raised, returned no number or NaN, or a bed that
never settled; one line, the data so far kept); never a traceback. The cheap checks of the same
inputs (``taichigran info``, the loaders) are fuzzed far more in tests/config, tests/sweep,
tests/run and tests/scripting.

Each full run costs seconds, and a preset that changes the engine's structure (the particle
count, the box, the neighbour grid, friction on or off, a motion kind) recompiles its kernels:
the suite runs only the tests' fixed examples (the draws keep to keys that leave the engine of the
first run as it is, and to runs of at most MAX_STEPS steps). The long fuzz
(TAICHIGRAN_FUZZ_EXAMPLES=N, docs/testing.md) draws them, from every key.
"""

import contextlib
import io
import os
import shutil
import tempfile

import pytest
from hypothesis import assume, event, example, given
from hypothesis import strategies as st

from taichigran.cli import main
from taichigran.cli.common import load_preset_with_overrides
from taichigran.errors import InputError
from taichigran.io.h5md import TrajectoryReader
from taichigran.run.plan import Plan

from support.fuzz import LONG, check_outcome, fuzz_settings, near, values

PRESET = """[particles]
count = 60
[box]
size = [0.0008, 0.0008, 0.0008]
[run]
dt = 1e-6
threads = 1
[settle]
max_time = 0.2
[shaking]
duration = 0.002
[output]
frame_interval = 0.0005
observable_interval = 0.0005
msd_waiting_times = [0.0]
msd_per_particle_lags = [0.0005]
checkpoint_every = 0.0
analyze = false
"""
#: keys that leave the engine of the tiny preset as it is (no recompilation): the suite's draw
SAME_ENGINE = ["contact.kn", "contact.gamma_n", "contact.gamma_t", "wall.kn", "wall.gamma_n", "wall.gamma_t",
               "gravity.g", "shaking.frequency", "shaking.phase", "shaking.duration", "settle.ke_threshold",
               "settle.max_time", "settle.check_interval", "settle.time", "run.dt", "run.seed",
               "output.frame_interval", "output.observable_interval", "output.checkpoint_every",
               "output.msd_waiting_times", "output.msd_lags_per_decade", "output.msd_per_particle_lags",
               "output.body_point_radius", "output.description", "initial.at_packing_fraction"]
ALL_KEYS = SAME_ENGINE + ["particles.count", "particles.diameter", "particles.polydispersity", "box.size",
                          "shaking.amplitude", "shaking.kind", "contact.xmu", "wall.xmu", "neighbor.skin",
                          "settle.placement", "settle.xmu", "gravity.schedule", "run.threads"]
#: a run of the suite is at most this many steps (settling to settle.max_time included)
MAX_STEPS = 250_000

CODE = """
import numpy as np

def top(ctx, fraction=0.5):
    return 1.0

def raises(ctx, **params):
    raise RuntimeError("the detector is saturated")

def string(ctx, **params):
    return "abc"

def ragged(ctx, **params):
    return [[1.0], [1.0, 2.0]]

def growing(ctx, **params):
    return np.zeros(ctx.step % 3 + 1)

def nan(ctx, **params):
    return float("nan")

def nothing(ctx, **params):
    return None

def stops(ctx, **params):
    if ctx.step > 1000:
        ctx.stop()

def two_required(ctx, a, b):
    return a + b

def exits(ctx, **params):
    import sys
    sys.exit(0)
"""


@pytest.fixture(scope="module")
def folder():
    path = tempfile.mkdtemp(prefix="run-fuzz-")
    with open(os.path.join(path, "tiny.toml"), "w") as fh:
        fh.write(PRESET)
    with open(os.path.join(path, "code.py"), "w") as fh:
        fh.write(CODE)
    yield path
    shutil.rmtree(path, ignore_errors=True)


@pytest.fixture(scope="module")
def source_run(folder):
    """The tiny preset run once (it compiles the engine the other runs reuse): a source for
    initial.from."""
    out = os.path.join(folder, "source")
    code, err = command("run", os.path.join(folder, "tiny.toml"), "--out", out)
    assert code == 0, err
    return out


def command(*argv) -> tuple[int, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv] + ["--quiet", "--no-analyze"])
    return code, err.getvalue()


def run_and_check(preset, sets, out) -> int:
    """``taichigran run`` of ``preset`` with ``sets``: the outcome's contract; a complete run's
    trajectory reads back to its last step."""
    shutil.rmtree(out, ignore_errors=True)
    code, err = command("run", preset, *sets, "--out", out)
    check_outcome(code, err, allowed=(0, 2, 3))
    if code == 3:
        assert "simulation failed" in err, err
    if code == 0:
        with TrajectoryReader(out) as tr:
            tr.verify()
    return code


def affordable(preset, sets) -> bool:
    """Whether the run is short enough for the suite; a refused preset is (a run refuses it at
    once), except in the long fuzz, which spends its runs on the presets the checks accept (the
    refusals are fuzzed far more cheaply through ``taichigran info``)."""
    try:
        cfg = load_preset_with_overrides(preset, [s for s in sets if s != "--set"])
        plan = Plan.from_config(cfg)
    except InputError:
        return not LONG
    settle = cfg.settle.time if cfg.settle.time > 0 else cfg.settle.max_time
    return plan.shake_steps + settle / plan.dt <= MAX_STEPS and plan.n_frames <= 500 and plan.n_observables <= 5000


def key_and_value(key):
    """(key, a TOML value): mostly near the tiny preset's value, else any value."""
    plausible = near(DEFAULTS[key])
    return st.tuples(st.just(key), st.one_of(plausible, plausible, values))


def _defaults() -> dict:
    from taichigran.config import config_from_toml

    cfg = config_from_toml(PRESET, "the tiny preset")
    return {key: cfg.get(key) for key in ALL_KEYS}


DEFAULTS = _defaults()


@fuzz_settings(suite=0)
@given(st.lists(st.sampled_from(ALL_KEYS if LONG else SAME_ENGINE).flatmap(key_and_value), min_size=1, max_size=2))
@example([("run.dt", "1e-30")])
@example([("shaking.amplitude", "99999999999"), ("output.msd_waiting_times", "[1e308]")])
@example([("contact.kn", "50.0"), ("run.seed", "7")])
@example([("shaking.duration", "0.003"), ("output.msd_waiting_times", "[0.0, 0.001, 0.003]")])
@example([("settle.ke_threshold", "1e-30"), ("settle.max_time", "0.01")])
def test_a_drawn_preset_runs_or_fails_in_one_line(folder, source_run, pairs):
    sets = [a for key, value in pairs for a in ("--set", f"{key}={value}")]
    preset = os.path.join(folder, "tiny.toml")
    assume(affordable(preset, sets))
    event(f"exit {run_and_check(preset, sets, os.path.join(folder, 'fuzz'))}")


HOOKS = ["raises", "string", "ragged", "growing", "nan", "nothing", "stops", "top", "two_required", "exits"]


@fuzz_settings(suite=0)
@given(st.sampled_from(["observable", "callback"]), st.sampled_from(HOOKS),
       st.sampled_from(['{}', '{a = 1, b = 2}', '{fraction = 0.2}']))
@example("observable", "growing", "{}")
@example("callback", "exits", "{}")
def test_user_code_that_misbehaves_in_the_step_fails_in_one_line(folder, source_run, kind, name, params):
    preset = os.path.join(folder, f"hook-{kind}-{name}.toml")
    with open(preset, "w") as fh:
        fh.write(PRESET + f'[hooks.user]\n{kind} = "code.py:{name}"\nevery = 2.5e-4\nparams = {params}\n')
    event(f"exit {run_and_check(preset, [], os.path.join(folder, 'hooked'))}")


@pytest.mark.parametrize("damage, expected", [("truncate", 2), ("empty", 2)])
def test_an_initial_state_from_a_damaged_run_is_refused_in_one_line(folder, source_run, damage, expected):
    source = os.path.join(folder, f"source-{damage}")
    shutil.rmtree(source, ignore_errors=True)
    shutil.copytree(source_run, source)
    path = os.path.join(source, "trajectory.h5")
    if damage == "truncate":
        data = open(path, "rb").read()
        open(path, "wb").write(data[: len(data) * 2 // 3])
    elif damage == "empty":
        open(path, "wb").close()
    out = os.path.join(folder, f"from-{damage}")
    code = run_and_check(os.path.join(folder, "tiny.toml"), ["--set", f"initial.from={source}"], out)
    assert code == expected, out
    if code == 2:
        assert not os.path.exists(out)  # refused before the run directory was made
