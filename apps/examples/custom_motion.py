"""A container motion of your own, through the Python API: shaking along y with a slowly
swelling amplitude.

    w(t) = A sin^2(pi t / T) sin(2 pi f t)   along y,
    w'(t) = A [ (pi / T) sin(2 pi t / T) sin(2 pi f t) + 2 pi f sin^2(pi t / T) cos(2 pi f t) ]

A ContainerMotion says which axis the container moves along, and gives the offset and velocity
as @ti.func (compiled into every step) and in Python (for the outputs). 100 spheres are inserted,
settled and shaken for 20 ms; under a minute here.

    python apps/examples/custom_motion.py
"""

import math

import numpy as np
import taichi as ti

from taichigran import Simulation
from taichigran.config import Config
from taichigran.engine.container import ContainerMotion
from taichigran.engine.runtime import init_taichi


@ti.data_oriented
class SwellingSideShake(ContainerMotion):
    """w = A sin^2(pi t / T) sin(2 pi f t) along y: amplitude [m] and frequency [Hz] come from
    [shaking] (``set``); swell_time T [s] is this class's own parameter."""

    axis = 1

    def __init__(self, swell_time: float):
        self.swell_time = swell_time
        self.p = ti.field(ti.f64, shape=3)  # A [m], 2 pi f [1/s], pi / T [1/s]

    def set(self, amplitude, frequency, phase):
        super().set(amplitude, frequency, phase)
        self.p[0], self.p[1], self.p[2] = amplitude, 2 * math.pi * frequency, math.pi / self.swell_time

    @ti.func
    def offset(self, t):
        s = ti.sin(self.p[2] * t)
        return self.p[0] * s * s * ti.sin(self.p[1] * t)

    @ti.func
    def velocity(self, t):
        s = ti.sin(self.p[2] * t)
        return self.p[0] * (self.p[2] * ti.sin(2 * self.p[2] * t) * ti.sin(self.p[1] * t)
                            + self.p[1] * s * s * ti.cos(self.p[1] * t))

    def offset_py(self, t):
        return self.amplitude * math.sin(math.pi * t / self.swell_time) ** 2 * math.sin(2 * math.pi * self.frequency * t)

    def velocity_py(self, t):
        a, w, r = self.amplitude, 2 * math.pi * self.frequency, math.pi / self.swell_time
        return a * (r * math.sin(2 * r * t) * math.sin(w * t) + w * math.sin(r * t) ** 2 * math.cos(w * t))

    def peak_offset(self):
        return self.amplitude


def main():
    cfg = Config().replace({
        "particles.count": 100, "box.size": [9e-4, 9e-4, 9e-4], "run.dt": 1e-6, "settle.max_time": 0.3,
        "shaking.amplitude": 3e-5, "shaking.frequency": 100.0,
    })
    init_taichi(cfg.run.arch, cfg.run.threads)  # before the motion creates its field
    sim = Simulation(cfg, motion=SwellingSideShake(swell_time=0.02))
    sim.insert_particles()
    print(f"settled after {sim.settle():.3f} s")
    sim.start_shaking()
    for _ in range(4):
        sim.step(5000)
        s = sim.get_state()
        lo, hi = sim.container_bounds()
        v_side = np.abs(s["velocity"][:, 1]).mean()
        print(f"t = {sim.shaking_time * 1e3:5.1f} ms: container y offset {lo[1] * 1e6:+6.2f} um, "
              f"mean |v_y| of the spheres {v_side * 1e3:.2f} mm/s")
    sim.close()


if __name__ == "__main__":
    main()
