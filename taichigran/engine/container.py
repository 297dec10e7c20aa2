"""The closed box: six flat walls moved together by a container motion (docs/model.md section 3:
container motion).

A :class:`ContainerMotion` moves the container along one axis (``axis``) by w(t): the container's
displacement is the vector u = w e_axis [m] and its velocity w' e_axis [m/s]. The walls sit at
lower corner u and upper corner (Lx, Ly, H) + u, where H is the lid height (the insertion
height until shaking starts, then box.size[2]); all six move with the container velocity, which
enters their tangential contact (the walls normal to e_axis also move along their normal).

The built-in motions (the paper's sinusoid and the others of ``[shaking] kind``) are in
:mod:`taichigran.engine.motions`.
"""

import abc

import taichi as ti

vec3 = ti.types.vector(3, ti.f64)

WALL_NAMES = ("x-lo", "x-hi", "y-lo", "y-hi", "z-lo", "z-hi")
N_WALLS = 6


class ContainerMotion(abc.ABC):
    """What a container motion provides to the engine, on the shaking clock t [s] (0 at
    :meth:`Simulation.start_shaking <taichigran.engine.simulation.Simulation.start_shaking>`).

    A subclass is decorated ``@ti.data_oriented`` and implements ``offset`` and ``velocity`` as
    ``@ti.func`` (read in every step, at the time of the force evaluation) and their Python
    twins ``offset_py``, ``velocity_py`` (for the outputs: ``get_state``, the observables). It
    may hold Taichi fields (created after Taichi is initialized: a motion built before its
    Simulation needs :func:`taichigran.engine.runtime.init_taichi` first); the engine compiles
    its kernels for one motion object.

    ``axis``: the axis the container moves along (0 = x, 1 = y, 2 = z, the default; a class
    attribute, read when the kernels are compiled); offset and velocity are the displacement and
    velocity along it.

    ``amplitude`` [m], ``frequency`` [Hz], ``phase`` [rad]: the shaking parameters of the
    config, set through :meth:`set` (at creation, by ``Simulation.set_shaking`` and when a
    checkpoint is loaded); a motion that has no use for them keeps the base class's
    :meth:`set`, which only records them. :meth:`parameters` / :meth:`set_parameters` are what a
    checkpoint stores and restores (by default these three).
    """

    axis: int = 2
    amplitude: float = 0.0
    frequency: float = 0.0
    phase: float = 0.0

    def set(self, amplitude: float, frequency: float, phase: float) -> None:
        """Take the shaking parameters (amplitude [m], frequency [Hz], phase [rad])."""
        self.amplitude, self.frequency, self.phase = float(amplitude), float(frequency), float(phase)

    def parameters(self) -> dict:
        """The motion's parameters (name -> float), as a checkpoint stores them."""
        return {"amplitude": self.amplitude, "frequency": self.frequency, "phase": self.phase}

    def set_parameters(self, **values) -> None:
        """Restore :meth:`parameters` (any subset)."""
        p = {**self.parameters(), **values}
        self.set(p["amplitude"], p["frequency"], p["phase"])

    @abc.abstractmethod
    def offset(self, t):
        """``@ti.func``: the container's displacement w(t) [m] along ``axis``."""

    @abc.abstractmethod
    def velocity(self, t):
        """``@ti.func``: the container velocity w'(t) [m/s] along ``axis``."""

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

    def peak_offset(self) -> float:
        """A bound on |w(t)| [m] (sizes the neighbour grid around the container; the grid stays
        exact beyond it, only slower): the amplitude here."""
        return abs(self.amplitude)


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
