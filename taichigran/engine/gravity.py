"""The gravity schedule g(t): the gravitational acceleration, a vector [m/s^2], compiled into the
step (the force m g(t) on every particle, docs/model.md sections 3-4: gravity, integration).

t is the shaking clock [s]; before shaking starts (insertion, settling) the engine uses g(0).
The step evaluates g once per time step, at the time of the force evaluation, as it does the
container motion. ``[gravity] schedule`` picks one of:

- :class:`ConstantGravity` (``constant``): g along -z (the paper's 9.81 m/s^2);
- :class:`PiecewiseGravity` (``piecewise``): values at times, held (``step``) or linear between them;
- :class:`FunctionGravity` (``function``): a user ``@ti.func`` g(t) -> vec3 named ``"module:name"``.
"""

import abc

import numpy as np
import taichi as ti

from ..errors import InputError
from ..config.code import load

vec3 = ti.types.vector(3, ti.f64)


@ti.data_oriented
class GravitySchedule(abc.ABC):
    """What a gravity schedule provides: ``acceleration(t)``, a ``@ti.func`` returning g(t) as a
    vec3 [m/s^2] (the force on a particle is m g). :meth:`value` evaluates it from Python;
    :meth:`parameters` / :meth:`set_parameters` are what a checkpoint stores and restores."""

    @abc.abstractmethod
    def acceleration(self, t):
        """``@ti.func``: g(t) [m/s^2], vec3."""

    @ti.kernel
    def _value(self, t: ti.f64) -> vec3:
        return self.acceleration(t)

    def value(self, t: float) -> np.ndarray:
        """g(t) [m/s^2] (3,), through a kernel launch (never in the step)."""
        return np.asarray(self._value(float(t)).to_numpy(), dtype=np.float64)

    def parameters(self) -> dict:
        """Name -> numpy array (nothing here)."""
        return {}

    def set_parameters(self, **values) -> None:
        """Restore :meth:`parameters`."""


@ti.data_oriented
class ConstantGravity(GravitySchedule):
    """g(t) = (0, 0, -g): g [m/s^2] along -z."""

    def __init__(self, g: float):
        self.g = ti.Vector.field(3, ti.f64, shape=())
        self.set_parameters(g=g)

    def parameters(self) -> dict:
        return {"g": np.asarray(-self.g[None][2])}

    def set_parameters(self, **values) -> None:
        self.g[None] = (0.0, 0.0, -float(values["g"]))

    @ti.func
    def acceleration(self, t):
        return self.g[None]


@ti.data_oriented
class PiecewiseGravity(GravitySchedule):
    """g(t) from K points: times (K,) [s] strictly increasing, values (K, 3) [m/s^2]. ``linear``
    False (step): g = values[k] for times[k] <= t < times[k + 1]; True: linear between the
    points. Before times[0] values[0], after times[K-1] values[K-1]."""

    def __init__(self, times, values, linear: bool = False):
        times = np.asarray(times, dtype=np.float64)
        self.n_points = len(times)
        self.linear = bool(linear)
        self.times = ti.field(ti.f64, shape=self.n_points)
        self.values = ti.Vector.field(3, ti.f64, shape=self.n_points)
        self.set_parameters(times=times, values=values)

    def parameters(self) -> dict:
        return {"times": self.times.to_numpy(), "values": self.values.to_numpy()}

    def set_parameters(self, **values) -> None:
        times = np.asarray(values["times"], dtype=np.float64)
        g = np.asarray(values["values"], dtype=np.float64).reshape(len(times), 3)
        if len(times) != self.n_points:
            raise InputError(f"a piecewise gravity schedule of {self.n_points} points cannot take {len(times)}")
        self.times.from_numpy(times)
        self.values.from_numpy(np.ascontiguousarray(g))

    @ti.func
    def acceleration(self, t):
        k = 0  # the last point at or before t (0 before the first)
        for j in range(1, self.n_points):
            if self.times[j] <= t:
                k = j
        g = self.values[k]
        if ti.static(self.linear):
            if k + 1 < self.n_points and t > self.times[k]:
                s = (t - self.times[k]) / (self.times[k + 1] - self.times[k])
                g = self.values[k] + s * (self.values[k + 1] - self.values[k])
        return g


@ti.data_oriented
class FunctionGravity(GravitySchedule):
    """g(t) = function(t), a user ``@ti.func`` of the shaking time t [s] returning a vec3 [m/s^2]."""

    def __init__(self, function):
        self.function = function

    @ti.func
    def acceleration(self, t):
        return self.function(t)


def schedule_points(gravity) -> tuple[np.ndarray, np.ndarray]:
    """(times (K,) [s], values (K, 3) [m/s^2]) of a piecewise [gravity] section (numbers: g along -z)."""
    values = np.array([v if isinstance(v, list) else [0.0, 0.0, -v] for v in gravity.values], dtype=np.float64)
    return np.asarray(gravity.times, dtype=np.float64), values


def load_function(spec: str, base_dir: str = ""):
    """The user ``@ti.func`` named by ``gravity.function``; InputError when it is not one."""
    fn, _ = load(spec, base_dir or None, what="gravity.function")
    if not getattr(fn, "_is_taichi_function", False):
        raise InputError(f"gravity.function {spec!r} is not a @ti.func")
    return fn
