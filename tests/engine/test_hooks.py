"""The points where user Taichi code enters the step: force hooks and the container motion."""

import numpy as np
import pytest
import taichi as ti

from taichigran import Simulation
from taichigran.engine.container import ContainerMotion
from taichigran.errors import InputError
from support.engine_cases import small_config, sphere_mass


def test_a_force_hook_adds_a_per_particle_force():
    """A kernel adding m * a_extra along -z is the same as stronger gravity (free fall, no contact)."""
    extra = 5.0  # m/s^2
    cfg = small_config(**{"particles.count": 1, "run.dt": 1e-6, "box.size": [2e-3, 2e-3, 4e-3]})
    x0 = np.array([[1e-3, 1e-3, 3e-3]])

    @ti.kernel
    def push_down(force: ti.template(), mass: ti.template()):
        for i in force:
            force[i][2] -= mass[i] * extra

    sim = Simulation(cfg)
    sim.set_state(position=x0)
    sim.force_hooks.append(lambda s: push_down(s.state.force, s.state.mass))
    sim.step(1000)
    hooked = sim.get_state()
    sim.close()

    ref = Simulation(cfg.replace({"gravity.g": cfg.gravity.g + extra}))
    ref.set_state(position=x0)
    ref.step(1000)
    expected = ref.get_state()
    t = 1000 * cfg.run.dt
    assert hooked["velocity"][0, 2] == pytest.approx(-(cfg.gravity.g + extra) * t, rel=1e-9)
    np.testing.assert_allclose(hooked["position"], expected["position"], rtol=0, atol=1e-15)


@ti.data_oriented
class Jump(ContainerMotion):
    """A container that moves at constant speed u along z (w = u t)."""

    def __init__(self, u):
        self.u = u

    @ti.func
    def offset(self, t):
        return self.u * t

    @ti.func
    def velocity(self, t):
        return self.u

    def offset_py(self, t):
        return self.u * t

    def velocity_py(self, t):
        return self.u


def test_a_custom_container_motion_drives_the_walls():
    """A floor rising at u carries a resting sphere up with it: v_z -> u (u omega_wall < g, so
    the start does not throw the sphere off the floor)."""
    u = 2e-5
    cfg = small_config(**{"particles.count": 1, "run.dt": 1e-7})
    sim = Simulation(cfg, motion=Jump(u))
    r = cfg.particles.diameter / 2
    z_eq = r - sphere_mass(cfg, r) * cfg.gravity.g / cfg.wall.kn
    sim.set_state(position=np.array([[5e-4, 5e-4, z_eq]]))
    sim.start_shaking()
    sim.step(20000)  # 2 ms: the wall dashpot has long damped the start
    s = sim.get_state()
    assert s["container_offset"] == pytest.approx(u * 2e-3)
    assert s["velocity"][0, 2] == pytest.approx(u, rel=1e-3)
    lo, _ = sim.container_bounds()
    assert s["position"][0, 2] - lo[2] == pytest.approx(z_eq, rel=1e-3)


def test_a_motion_must_be_a_container_motion():
    class Offsets:  # the two Taichi functions alone do not say what the engine needs
        def offset(self, t):
            return 0.0

        def velocity(self, t):
            return 0.0

    with pytest.raises(InputError, match="ContainerMotion"):
        Simulation(small_config(), motion=Offsets())
