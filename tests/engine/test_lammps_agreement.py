"""Step-for-step agreement of the Taichi engine with LAMMPS and with the numpy reference.

The same small polydisperse frictional packing (60 spheres, pair xmu = 0.1, frictionless walls:
LAMMPS 22Jul2025 scales the wall kt by the contact radius, see docs/model.md section 8) in the box
shaken at A = 3e-5 m, 100 Hz, with gravity, runs 400 steps of 1e-7 s in our engine, in LAMMPS
(pair gran/hooke/history, six wiggling fix wall/gran, fix nve/sphere) and in the numpy
transcription of docs/model.md (tests/support/dem_numpy.py, itself checked against LAMMPS in
tests/io/test_lammps_reference.py). Positions must agree to round-off relative to the box,
velocities and angular velocities relative to their scale. The reference comparison needs no
LAMMPS and runs everywhere.
"""

import math

import numpy as np
import pytest

pytest.importorskip("taichi")

from taichigran import Simulation  # noqa: E402
from taichigran.io import lammps as lmp_io  # noqa: E402

from support.agreement import assert_round_off as _assert_round_off  # noqa: E402
from support.agreement import state_errors as _errors  # noqa: E402
from support.dem_numpy import ReferenceDEM  # noqa: E402
from support.small_box import small_box  # noqa: E402

NSTEPS = 400


def _engine(cfg, state, chunks=(NSTEPS,), parallel=False) -> tuple[dict, Simulation]:
    sim = Simulation(cfg)
    sim.start_shaking()  # shaking clock t = 0, lid at box.size[2]
    sim.set_state(position=state["position"], velocity=state["velocity"],
                  angular_velocity=state["angular_velocity"], radius=state["radius"], mass=state["mass"])
    if parallel:  # a force hook sends the step through the per-step kernel launches
        sim.force_hooks.append(lambda s: None)
    for n in chunks:
        sim.step(n)
    return sim.get_state(), sim


def _reference(cfg, state, nsteps=NSTEPS) -> dict:
    ref = ReferenceDEM.from_config(cfg, state)
    ref.step(nsteps)
    return ref.state()


@pytest.mark.parametrize(
    "case, chunks, parallel",
    [
        (dict(phase=0.0), (NSTEPS,), False),
        (dict(phase=0.0), (1, 149, 250), True),
        (dict(phase=-math.pi / 2, dampflag=0), (NSTEPS,), False),
    ],
    ids=["phase0-serial", "phase0-chunked-parallel", "phase-pi/2-dampflag0"],
)
def test_engine_equals_numpy_reference(case, chunks, parallel):
    cfg, state = small_box(**case)
    ours, sim = _engine(cfg, state, chunks, parallel)
    ref = _reference(cfg, state)
    # a correct engine must have rebuilt its neighbour list mid-contact: some sphere moved more
    # than half the skin
    assert np.abs(ref["position"] - state["position"]).max() > 0.5 * cfg.skin
    assert ours["step"] == NSTEPS and ours["shaking_time"] == pytest.approx(NSTEPS * cfg.run.dt)
    np.testing.assert_array_equal(ours["mass"], state["mass"])
    _assert_round_off(_errors(ours, ref, cfg.box.size[0]))


@pytest.mark.skipif(not lmp_io.lammps_available(), reason=lmp_io.INSTALL_HINT)
@pytest.mark.parametrize("phase", [0.0, -math.pi / 2], ids=["phase0", "phase-pi/2"])
def test_engine_equals_lammps(phase):
    cfg, state = small_box(phase=phase)
    ours, _ = _engine(cfg, state)
    theirs = lmp_io.run_lammps(state, cfg, NSTEPS)
    _assert_round_off(_errors(ours, theirs, cfg.box.size[0]))


@pytest.mark.skipif(not lmp_io.lammps_available(), reason=lmp_io.INSTALL_HINT)
def test_engine_state_exported_mid_shaking_continues_in_lammps():
    """A state taken mid-shaking (get_state at t0 = 200 dt) and handed to LAMMPS continues as
    the engine does after set_state of that same state: both restart with empty shear histories
    and recompute the forces from the full-step velocities (LAMMPS' setup), and the state's
    shaking clock sets LAMMPS' wiggle phase (clock shift 25200 steps)."""
    cfg, state = small_box(phase=0.0)
    mid, sim = _engine(cfg, state, chunks=(200,))
    assert mid["shaking_time"] == pytest.approx(200 * cfg.run.dt)
    assert lmp_io.wiggle_clock_shift(cfg, mid["shaking_time"]) == 25200
    sim.set_state(position=mid["position"], velocity=mid["velocity"], angular_velocity=mid["angular_velocity"])
    sim.step(200)
    ours = sim.get_state()
    theirs = lmp_io.run_lammps(mid, cfg, 200)
    _assert_round_off(_errors(ours, theirs, cfg.box.size[0]))
