"""The numpy transcription of docs/model.md (tests/support/dem_numpy.py) against LAMMPS itself.

The same 60-sphere polydisperse packing (pair friction 0.1, frictionless shaken walls, gravity)
runs in LAMMPS 22Jul2025 (pair gran/hooke/history, six fix wall/gran with wiggle, fix
nve/sphere, via taichigran.io.lammps) and in the reference; after 400 steps positions, velocities
and angular velocities agree to round-off. This pins the reference, which the engine tests use
where LAMMPS is not installed, and the LAMMPS mapping of our shaking (phase, clock shift).
"""

import math

import numpy as np
import pytest

from taichigran.errors import InputError
from taichigran.io import lammps as lmp_io

from support.dem_numpy import ReferenceDEM  # noqa: E402
from support.small_box import small_box  # noqa: E402

NSTEPS = 400

needs_lammps = pytest.mark.skipif(not lmp_io.lammps_available(), reason=lmp_io.INSTALL_HINT)


def _relative_errors(a: dict, ref: ReferenceDEM, box: float) -> dict:
    return {
        "position": np.abs(a["position"] - ref.position).max() / box,
        "velocity": np.abs(a["velocity"] - ref.velocity).max() / np.abs(ref.velocity).max(),
        "angular_velocity": np.abs(a["angular_velocity"] - ref.angular_velocity).max()
        / np.abs(ref.angular_velocity).max(),
    }


def _run_reference(cfg, state, nsteps=NSTEPS, **kw):
    ref = ReferenceDEM.from_config(cfg, state, **kw)
    wall_seen = np.zeros(6, dtype=int)
    sliding = 0
    touching0 = ref.touching_pairs
    for _ in range(nsteps):
        ref.step(1)
        wall_seen += ref.wall_contacts
        sliding += ref.sliding_pairs
    return ref, dict(wall_seen=wall_seen, sliding=sliding, touching0=touching0)


@needs_lammps
@pytest.mark.parametrize(
    "case",
    [
        dict(phase=0.0),  # LAMMPS clock shifted by 1/(4 f dt) = 25000 steps
        dict(phase=-math.pi / 2),  # LAMMPS' own wiggle phase: no shift
        dict(phase=0.0, shaking_time=1234e-7),  # a state taken during shaking
        dict(phase=0.0, dampflag=0),  # no tangential damping
    ],
    ids=["phase0", "phase-pi/2", "t0", "dampflag0"],
)
def test_reference_equals_lammps(case):
    cfg, state = small_box(**case)
    ref, seen = _run_reference(cfg, state)
    # the run exercises what it claims to: contacts at the start, sliding, every wall touched
    # (the top wall only by the highest sphere, at the start)
    assert seen["touching0"] > 40
    assert seen["sliding"] > 1000
    assert np.all(seen["wall_seen"] > 0), seen["wall_seen"]
    assert np.abs(ref.position - state["position"]).max() > 1e-3 * cfg.box.size[0]  # it moved

    out = lmp_io.run_lammps(state, cfg, NSTEPS)
    err = _relative_errors(out, ref, cfg.box.size[0])
    assert err["position"] < 1e-13, err
    assert err["velocity"] < 1e-11, err
    assert err["angular_velocity"] < 1e-11, err


@needs_lammps
def test_reference_equals_lammps_frictionless_unshaken():
    """xmu = 0: no tangential force, angular velocities stay as given; walls at rest."""
    cfg, state = small_box(pair_xmu=0.0)
    ref, seen = _run_reference(cfg, state, shaking=False)
    assert seen["sliding"] == 0
    np.testing.assert_array_equal(ref.angular_velocity, state["angular_velocity"])
    out = lmp_io.run_lammps(state, cfg, NSTEPS, shaking=False)
    err = _relative_errors(out, ref, cfg.box.size[0])
    assert err["position"] < 1e-13 and err["velocity"] < 1e-11, err
    np.testing.assert_array_equal(out["angular_velocity"], state["angular_velocity"])


@needs_lammps
def test_omp_suffix_two_threads_agrees():
    """The OPENMP styles (the benchmark's setting) follow the same trajectory to round-off."""
    cfg, state = small_box()
    serial = lmp_io.run_lammps(state, cfg, NSTEPS)
    omp = lmp_io.run_lammps(state, cfg, NSTEPS, threads=2, suffix="omp")
    assert omp["threads"] == 2 and omp["suffix"] == "omp"
    assert np.abs(omp["position"] - serial["position"]).max() / cfg.box.size[0] < 1e-13
    scale = np.abs(serial["angular_velocity"]).max()
    assert np.abs(omp["angular_velocity"] - serial["angular_velocity"]).max() / scale < 1e-10


@needs_lammps
def test_timing_with_warmup():
    cfg, state = small_box()
    out = lmp_io.run_lammps(state, cfg, 200, warmup=50)
    assert out["step"] == 250
    assert 0 < out["seconds"] < 60
    assert out["seconds_per_step"] == pytest.approx(out["seconds"] / 200)
    assert out["particle_steps_per_second"] == pytest.approx(60 * 200 / out["seconds"])


def test_wiggle_clock_shift():
    cfg, _ = small_box(phase=0.0)
    assert lmp_io.wiggle_clock_shift(cfg) == 25000  # 1 / (4 f dt)
    assert lmp_io.wiggle_clock_shift(cfg, shaking_time=1234e-7) == 26234
    cfg, _ = small_box(phase=-math.pi / 2)
    assert lmp_io.wiggle_clock_shift(cfg) == 0
    cfg, _ = small_box(phase=math.pi / 2)
    assert lmp_io.wiggle_clock_shift(cfg) == 50000
    # a state two periods in: the shift is reduced modulo the period (100000 steps)
    cfg, _ = small_box(phase=0.0)
    assert lmp_io.wiggle_clock_shift(cfg, shaking_time=0.02) == 25000
    cfg, _ = small_box(phase=0.1)  # not on the time-step grid
    with pytest.raises(InputError, match="time-step grid"):
        lmp_io.wiggle_clock_shift(cfg)


def test_wiggle_mapping_is_our_container_motion():
    """LAMMPS' wiggle, z0 + A (1 - cos(2 pi f (k + k0) dt)) with z0 = -A, and its wall velocity
    equal w(t0 + k dt) and w'(t0 + k dt) (checked here without LAMMPS, from the formulas of
    FixWallGran::post_force)."""
    for phase, t0 in [(0.0, 0.0), (math.pi / 2, 3e-4), (-math.pi / 2, 1e-7), (math.pi, 0.0)]:
        cfg, _ = small_box(phase=phase)
        A, f, dt = cfg.shaking.amplitude, cfg.shaking.frequency, cfg.run.dt
        k0 = lmp_io.wiggle_clock_shift(cfg, t0)
        omega = 2 * math.pi / (1.0 / f)
        k = np.arange(0, 3000, 7)
        lammps_z = -A + A - A * np.cos(omega * (k + k0) * dt)
        lammps_v = A * omega * np.sin(omega * (k + k0) * dt)
        t = t0 + k * dt
        np.testing.assert_allclose(lammps_z, A * np.sin(2 * math.pi * f * t + phase), rtol=0, atol=1e-12 * A)
        np.testing.assert_allclose(lammps_v, A * omega * np.cos(2 * math.pi * f * t + phase), rtol=0,
                                   atol=1e-10 * A * omega)


def test_input_script_refuses_what_lammps_gets_wrong():
    cfg, _ = small_box()
    with pytest.raises(InputError, match="gamma_n > 0"):
        lmp_io.input_script(cfg.replace({"wall.gamma_n": 0.0}), "state.data", 10)
    with pytest.raises(InputError, match="suffix"):
        lmp_io.input_script(cfg, "state.data", 10, suffix="gpu")
