"""The closed box: six flat walls shaken together along z (MODEL.md section 3).

Walls x-lo, x-hi, y-lo, y-hi stay at x = 0, Lx and y = 0, Ly but move with the container
velocity w'(t) e_z, which enters their tangential contact; walls z-lo, z-hi sit at
z = w(t) and z = H + w(t), where H is the lid height (the insertion height until shaking starts,
then box.size[2]).
"""

import math

import taichi as ti

vec3 = ti.types.vector(3, ti.f64)

WALL_NAMES = ("x-lo", "x-hi", "y-lo", "y-hi", "z-lo", "z-hi")
N_WALLS = 6


@ti.data_oriented
class SinusoidalShaking:
    """Container offset w(t) = A sin(2 pi f t + phase) [m] on the shaking clock t [s].

    Any object with the same two ``@ti.func`` methods (and ``parameters``) can stand in for it
    to drive the container with another motion.
    """

    def __init__(self, amplitude: float, frequency: float, phase: float):
        self.params = ti.field(ti.f64, shape=3)  # A [m], angular frequency 2 pi f [1/s], phase [rad]
        self.set(amplitude, frequency, phase)

    def set(self, amplitude: float, frequency: float, phase: float) -> None:
        self.amplitude, self.frequency, self.phase = float(amplitude), float(frequency), float(phase)
        self.params[0] = self.amplitude
        self.params[1] = 2.0 * math.pi * self.frequency
        self.params[2] = self.phase

    @ti.func
    def offset(self, t):
        return self.params[0] * ti.sin(self.params[1] * t + self.params[2])

    @ti.func
    def velocity(self, t):
        return self.params[0] * self.params[1] * ti.cos(self.params[1] * t + self.params[2])

    def offset_py(self, t: float) -> float:
        return self.amplitude * math.sin(2 * math.pi * self.frequency * t + self.phase)

    def velocity_py(self, t: float) -> float:
        w = 2 * math.pi * self.frequency
        return self.amplitude * w * math.cos(w * t + self.phase)


@ti.func
def wall_separation(x, k: ti.template(), lo, hi):
    """Vector delta_x = x - (closest point of wall k) [m] and its squared length [m^2].

    k: the wall index 0..5 (a compile-time or a run-time value); lo, hi: vec3 of the lower and
    upper wall coordinates (z ones include the container offset).
    """
    d = vec3(0.0)
    rsq = 0.0
    if ti.static(isinstance(k, int)):
        axis = ti.static(k // 2)
        d[axis] = x[axis] - (lo[axis] if ti.static(k % 2 == 0) else hi[axis])
        rsq = d[axis] * d[axis]
    else:
        for axis in ti.static(range(3)):
            if k == 2 * axis:
                d[axis] = x[axis] - lo[axis]
            elif k == 2 * axis + 1:
                d[axis] = x[axis] - hi[axis]
        rsq = d.dot(d)  # the two zero components add nothing: d[k // 2]^2, bitwise
    return d, rsq
