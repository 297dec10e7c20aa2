"""What the sandbox changes on a running Simulation: gravity live, hook parameters in cfg, user
motion keys in cfg, and a Simulation built for other radii than the config draws."""

import numpy as np
import pytest

from taichigran import Simulation
from taichigran.errors import InputError
from support.engine_cases import small_config


def test_set_gravity_changes_the_step_and_the_config_and_refuses_a_schedule():
    cfg = small_config(**{"particles.count": 1})
    sim = Simulation(cfg)
    try:
        sim.set_state(position=[[5e-4, 5e-4, 5e-4]], velocity=np.zeros((1, 3)))
        sim.set_gravity(0.25 * 9.81)
        assert sim.cfg.gravity.g == 0.25 * 9.81
        np.testing.assert_array_equal(sim.gravity_now(), [0.0, 0.0, -0.25 * 9.81])
        sim.step(1000)  # free flight for 1 ms: v = -g t exactly as velocity Verlet integrates a constant force
        v = sim.get_state()["velocity"][0, 2]
        assert v == pytest.approx(-0.25 * 9.81 * 1000 * cfg.run.dt, rel=1e-12)
        with pytest.raises(InputError, match="finite"):
            sim.set_gravity(float("nan"))
    finally:
        sim.close()
    piecewise = Simulation(small_config(**{"particles.count": 1, "gravity.schedule": "piecewise", "gravity.times": [0.0],
                                           "gravity.values": [9.81]}))
    try:
        with pytest.raises(InputError, match="only a constant gravity"):
            piecewise.set_gravity(1.0)
    finally:
        piecewise.close()


def test_given_radii_size_the_engine_and_the_same_radii_reordered_change_nothing():
    cfg = small_config(**{"particles.count": 30, "particles.polydispersity": 0.1, "run.seed": 3})
    drawn = Simulation(cfg)
    radius = drawn.get_state()["radius"]
    grid = (drawn.nlist.capacity, drawn.lid_height)
    drawn.close()
    shuffled = Simulation(cfg, radii=radius[::-1])
    assert (shuffled.nlist.capacity, shuffled.lid_height) == grid  # the config's own draw: bitwise the same engine
    np.testing.assert_array_equal(shuffled.get_state()["radius"], radius)
    shuffled.close()
    bigger = radius.copy()
    bigger[-1] = 4 * radius.max()  # an intruder
    big = Simulation(cfg, radii=bigger)
    try:
        np.testing.assert_array_equal(big.get_state()["radius"], bigger)
        assert big.nlist.capacity > grid[0]  # partner slots for the neighbours of the big sphere
    finally:
        big.close()
    with pytest.raises(InputError, match="shape"):
        Simulation(cfg, radii=radius[:5])


def test_hook_parameters_and_a_user_motions_keys_follow_in_the_config():
    from taichigran.engine.extra_forces import ExtraForce
    from taichigran.engine.runtime import init_taichi
    import taichi as ti

    init_taichi("cpu", 0)

    @ti.func
    def push(i, x, v, omega, radius, mass, t, p):
        return ti.Vector([p.f, 0.0, 0.0]), ti.Vector([0.0, 0.0, 0.0])

    cfg = small_config(**{"particles.count": 1, "shaking.kind": "taichigran.sandbox.tap:Tap",
                          "shaking.tap_duration": 2e-3, "shaking.tap_start": -1.0})
    sim = Simulation(cfg, extra_forces=[ExtraForce("push", push, {"f": 1e-9})])
    try:
        sim.set_shaking(tap_start=0.25, amplitude=1e-5)
        assert sim.cfg.shaking.parameters == {"tap_duration": 2e-3, "tap_start": 0.25}  # the keys of its table
        assert sim.cfg.shaking.amplitude == 1e-5 and sim.motion.tap_start == 0.25
        sim.set_force_parameters("push", f=2e-9)  # not a hook of the config: the config has none to follow
        assert sim.force_parameters("push") == {"f": 2e-9} and sim.cfg.hooks == {}
    finally:
        sim.close()
