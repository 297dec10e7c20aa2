"""The closed box: six flat walls shaken together along z (MODEL.md section 3).

Walls x-lo, x-hi, y-lo, y-hi stay at x = 0, Lx and y = 0, Ly but move with the container
velocity w'(t) e_z, which enters their tangential contact; walls z-lo, z-hi sit at
z = w(t) and z = H + w(t), where H is the lid height (the insertion height until shaking starts,
then box.size[2]).

The motion w(t) is a :class:`ContainerMotion`; :class:`SinusoidalShaking` is the paper's.
"""

import abc
import math

import taichi as ti

from ..model import shaking

vec3 = ti.types.vector(3, ti.f64)

WALL_NAMES = ("x-lo", "x-hi", "y-lo", "y-hi", "z-lo", "z-hi")
N_WALLS = 6


class ContainerMotion(abc.ABC):
    """What a container motion provides to the engine, on the shaking clock t [s] (0 at
    :meth:`Simulation.start_shaking <taichigran.engine.simulation.Simulation.start_shaking>`).

    A subclass is decorated ``@ti.data_oriented`` and implements ``offset`` and ``velocity`` as
    ``@ti.func`` (read in every step, at the time of the force evaluation) and their Python
    twins ``offset_py``, ``velocity_py`` (for the outputs: ``get_state``, the observables). It
    may hold Taichi fields; the engine compiles its kernels for one motion object.

    ``amplitude`` [m], ``frequency`` [Hz], ``phase`` [rad]: the shaking parameters of the
    config, set through :meth:`set` (at creation, by ``Simulation.set_shaking`` and when a
    checkpoint is loaded) and stored in checkpoints; a motion that has no use for them keeps
    the base class's :meth:`set`, which only records them.
    """

    amplitude: float = 0.0
    frequency: float = 0.0
    phase: float = 0.0

    def set(self, amplitude: float, frequency: float, phase: float) -> None:
        """Take the shaking parameters (amplitude [m], frequency [Hz], phase [rad])."""
        self.amplitude, self.frequency, self.phase = float(amplitude), float(frequency), float(phase)

    @abc.abstractmethod
    def offset(self, t):
        """``@ti.func``: the container's z offset w(t) [m]."""

    @abc.abstractmethod
    def velocity(self, t):
        """``@ti.func``: the container velocity w'(t) [m/s]."""

    @abc.abstractmethod
    def offset_py(self, t: float) -> float:
        """w(t) [m], in Python."""

    @abc.abstractmethod
    def velocity_py(self, t: float) -> float:
        """w'(t) [m/s], in Python."""

    def gamma(self, g: float) -> float | None:
        """The dimensionless peak acceleration Gamma for gravity g [m/s^2], where the motion
        defines one (None here)."""
        return None


@ti.data_oriented
class SinusoidalShaking(ContainerMotion):
    """w(t) = A sin(2 pi f t + phase) [m] (the formulas of :mod:`taichigran.model.shaking`)."""

    def __init__(self, amplitude: float, frequency: float, phase: float):
        self.params = ti.field(ti.f64, shape=3)  # A [m], angular frequency 2 pi f [1/s], phase [rad]
        self.set(amplitude, frequency, phase)

    def set(self, amplitude: float, frequency: float, phase: float) -> None:
        super().set(amplitude, frequency, phase)
        self.params[0] = self.amplitude
        self.params[1] = 2.0 * math.pi * self.frequency
        self.params[2] = self.phase

    @ti.func
    def offset(self, t):
        """w(t) = A sin(omega t + phase), omega = 2 pi f."""
        return self.params[0] * ti.sin(self.params[1] * t + self.params[2])

    @ti.func
    def velocity(self, t):
        """w'(t) = A omega cos(omega t + phase)."""
        return self.params[0] * self.params[1] * ti.cos(self.params[1] * t + self.params[2])

    def offset_py(self, t: float) -> float:
        return shaking.offset(self.amplitude, self.frequency, self.phase, t)

    def velocity_py(self, t: float) -> float:
        return shaking.velocity(self.amplitude, self.frequency, self.phase, t)

    def gamma(self, g: float) -> float:
        return shaking.gamma(self.amplitude, self.frequency, g)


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
