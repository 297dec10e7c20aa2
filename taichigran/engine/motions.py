"""The built-in container motions of ``[shaking] kind`` (docs/model.md section 3: container
motion), and the loading of a user's motion class.

Each is a :class:`~taichigran.engine.container.ContainerMotion` whose ``@ti.func`` evaluates the
formula of its Python law in :mod:`taichigran.model.shaking` (``offset_py``, ``velocity_py``
and ``gamma`` delegate to that law), with its parameters in a small field ``params``, so that a
live change (``Simulation.set_shaking``) needs no recompilation.
"""

import math

import taichi as ti

from ..errors import InputError
from ..model import shaking
from ..config.code import load
from .container import ContainerMotion


class BuiltInMotion(ContainerMotion):
    """The common part of the built-in kinds: ``kind`` (a key of
    :data:`taichigran.model.shaking.KIND_KEYS`), the Python ``law`` and the field ``params``
    (filled by :meth:`_fill` from the law)."""

    kind = ""
    n_params = 0

    def __init__(self, **parameters):
        self.params = ti.field(ti.f64, shape=self.n_params)
        self.law = None
        self.set_parameters(**parameters)

    def parameters(self) -> dict:
        return {k: float(getattr(self.law, k)) for k in shaking.KIND_KEYS[self.kind]}

    def set_parameters(self, **values) -> None:
        """Change any of the kind's parameters (KIND_KEYS[kind]); InputError for another."""
        unknown = [k for k in values if k not in shaking.KIND_KEYS[self.kind]]
        if unknown:
            raise InputError(f"shaking kind {self.kind!r} has no parameter {unknown[0]!r} "
                             f"(its parameters: {', '.join(shaking.KIND_KEYS[self.kind])})")
        current = self.parameters() if self.law is not None else {}
        self.law = shaking.law(self.kind, {**current, **values})
        for k in ("amplitude", "frequency", "phase"):
            if hasattr(self.law, k):
                setattr(self, k, float(getattr(self.law, k)))
        self._fill()

    def set(self, amplitude: float, frequency: float, phase: float) -> None:
        given = {"amplitude": amplitude, "frequency": frequency, "phase": phase}
        self.set_parameters(**{k: v for k, v in given.items() if k in shaking.KIND_KEYS[self.kind]})

    def _fill(self) -> None:
        raise NotImplementedError

    def offset_py(self, t: float) -> float:
        return self.law.offset(t)

    def velocity_py(self, t: float) -> float:
        return self.law.velocity(t)

    def gamma(self, g: float):
        return self.law.gamma(g)

    def peak_offset(self) -> float:
        return self.law.peak_offset()


@ti.data_oriented
class SinusoidalShaking(BuiltInMotion):
    """``sine``: w(t) = A sin(2 pi f t + phase) [m] along z (the paper's)."""

    kind = "sine"
    n_params = 3

    def __init__(self, amplitude: float, frequency: float, phase: float = 0.0):
        super().__init__(amplitude=amplitude, frequency=frequency, phase=phase)

    def _fill(self) -> None:  # A [m], angular frequency 2 pi f [1/s], phase [rad]
        self.params[0] = self.law.amplitude
        self.params[1] = 2.0 * math.pi * self.law.frequency
        self.params[2] = self.law.phase

    @ti.func
    def offset(self, t):
        """w(t) = A sin(omega t + phase), omega = 2 pi f."""
        return self.params[0] * ti.sin(self.params[1] * t + self.params[2])

    @ti.func
    def velocity(self, t):
        """w'(t) = A omega cos(omega t + phase)."""
        return self.params[0] * self.params[1] * ti.cos(self.params[1] * t + self.params[2])


@ti.data_oriented
class HorizontalShaking(SinusoidalShaking):
    """``horizontal``: the sinusoid along x (the x walls move along their normal, the others
    drag along x)."""

    kind = "horizontal"
    axis = 0


@ti.data_oriented
class TwoFrequencyShaking(BuiltInMotion):
    """``two-frequency``: w = A sin(2 pi f t + phase) + A2 sin(2 pi f2 t + phase2) along z."""

    kind = "two-frequency"
    n_params = 6

    def _fill(self) -> None:  # (A, omega, phase) of each sinusoid
        for k, s in enumerate((self.law.first, self.law.second)):
            self.params[3 * k] = s.amplitude
            self.params[3 * k + 1] = 2.0 * math.pi * s.frequency
            self.params[3 * k + 2] = s.phase

    @ti.func
    def offset(self, t):
        p = ti.static(self.params)
        return p[0] * ti.sin(p[1] * t + p[2]) + p[3] * ti.sin(p[4] * t + p[5])

    @ti.func
    def velocity(self, t):
        p = ti.static(self.params)
        return p[0] * p[1] * ti.cos(p[1] * t + p[2]) + p[3] * p[4] * ti.cos(p[4] * t + p[5])


@ti.data_oriented
class TapShaking(BuiltInMotion):
    """``taps``: w = A sin(pi s / tau) for s = t - T floor(t / T) < tau, else 0, along z."""

    kind = "taps"
    n_params = 3

    def _fill(self) -> None:  # A [m], tap duration tau [s], tap period T [s]
        self.params[0] = self.law.amplitude
        self.params[1] = self.law.tap_duration
        self.params[2] = self.law.tap_period

    @ti.func
    def _since_tap(self, t):
        return t - self.params[2] * ti.floor(t / self.params[2])

    @ti.func
    def offset(self, t):
        s = self._since_tap(t)
        w = 0.0
        if s < self.params[1]:
            w = self.params[0] * ti.sin(math.pi * s / self.params[1])
        return w

    @ti.func
    def velocity(self, t):
        s = self._since_tap(t)
        rate = math.pi / self.params[1]
        wv = 0.0
        if s < self.params[1]:
            wv = self.params[0] * rate * ti.cos(rate * s)
        return wv


@ti.data_oriented
class RampShaking(BuiltInMotion):
    """``ramp``: w = A(t) sin(2 pi f t + phase) along z, A(t) = A + (A_end - A) min(t / T_ramp, 1)."""

    kind = "ramp"
    n_params = 5

    def _fill(self) -> None:  # A [m], omega [1/s], phase [rad], A_end [m], ramp time [s]
        self.params[0] = self.law.amplitude
        self.params[1] = 2.0 * math.pi * self.law.frequency
        self.params[2] = self.law.phase
        self.params[3] = self.law.amplitude_end
        self.params[4] = self.law.ramp_time

    @ti.func
    def _amplitude(self, t):
        """(A(t) [m], A'(t) [m/s])."""
        p = ti.static(self.params)
        slope = (p[3] - p[0]) / p[4]
        a = p[3]
        da = 0.0
        if t < p[4]:
            a = p[0] + slope * t
            da = slope
        return a, da

    @ti.func
    def offset(self, t):
        a, _ = self._amplitude(t)
        return a * ti.sin(self.params[1] * t + self.params[2])

    @ti.func
    def velocity(self, t):
        a, da = self._amplitude(t)
        phase = self.params[1] * t + self.params[2]
        return a * self.params[1] * ti.cos(phase) + da * ti.sin(phase)


#: kind -> its motion class
BUILT_IN = {cls.kind: cls for cls in (SinusoidalShaking, TwoFrequencyShaking, TapShaking, RampShaking,
                                      HorizontalShaking)}


def kind_parameters(s) -> dict:
    """The parameters of a built-in kind from the config's [shaking] (a Shaking section)."""
    return {k: getattr(s, k) for k in shaking.KIND_KEYS[s.kind] if getattr(s, k) is not None}


def motion_class(spec: str, base_dir: str = "") -> type:
    """The class named by ``spec`` ("module:Class"); InputError unless it is a ContainerMotion subclass."""
    cls, _ = load(spec, base_dir or None, what="shaking.kind")
    if not (isinstance(cls, type) and issubclass(cls, ContainerMotion)):
        raise InputError(f"shaking.kind {spec!r} is not a ContainerMotion subclass "
                         f"(got {type(cls).__name__} {getattr(cls, '__name__', '')})")
    return cls


def load_motion(s, base_dir: str = "") -> ContainerMotion:
    """A user's motion class named by ``[shaking] kind = "module:Class"``, built with the table's
    other keys as keyword arguments and given amplitude, frequency and phase through ``set``.
    InputError (one line, naming the class) when it cannot be loaded, is not a ContainerMotion
    subclass or rejects the parameters."""
    cls = motion_class(s.kind, base_dir)
    try:
        motion = cls(**s.parameters)
    except TypeError as exc:
        raise InputError(f"shaking.kind {s.kind!r}: {exc}") from None
    motion.set(s.amplitude, s.frequency, s.phase)
    return motion
