"""The sandbox's single tap: a container motion that rests, and taps once when told to.

``[shaking] kind = "taichigran.sandbox.tap:Tap"`` (a user motion class, docs/scripting.md): the
half-sine pulse of the ``taps`` kind (:class:`taichigran.model.shaking.Taps`), once, at
``tap_start`` [s] on the shaking clock:

    w(t) = A sin(pi (t - t0) / tau)   for t0 <= t < t0 + tau, else 0        (along z)
    w'(t) = A (pi / tau) cos(pi (t - t0) / tau) during the tap, else 0

with A = ``amplitude`` [m], tau = ``tap_duration`` [s], t0 = ``tap_start`` [s]. The sandbox's
tap (key T) sets ``tap_start`` to the next step's time, live (``Simulation.set_shaking``: a
field, no recompilation); between taps the container is at rest at w = 0. The peak acceleration
of a tap is A (pi / tau)^2. No Gamma (w' jumps at the ends of a tap, as for ``taps``).
"""

from __future__ import annotations

import math

import taichi as ti

from taichigran.engine.container import ContainerMotion  # absolute: the loader may import this file by its path

#: a ``tap_start`` [s] that is no tap: the last one lies before the shaking clock started
NO_TAP = -1.0


@ti.data_oriented
class Tap(ContainerMotion):
    """One half-sine tap of ``amplitude`` A [m] and ``tap_duration`` tau [s] at ``tap_start``
    t0 [s] (shaking clock), along z; ``frequency`` and ``phase`` are kept, unused (the keys every
    motion has)."""

    def __init__(self, tap_duration: float = 5e-3, tap_start: float = NO_TAP):
        if not (tap_duration > 0 and math.isfinite(tap_duration)):
            raise TypeError(f"tap_duration must be positive and finite, got {tap_duration!r}")
        self.params = ti.field(ti.f64, shape=3)  # A [m], tau [s], t0 [s]
        self.tap_duration = float(tap_duration)
        self.tap_start = float(tap_start)
        self._fill()

    def _fill(self) -> None:
        self.params[0] = self.amplitude
        self.params[1] = self.tap_duration
        self.params[2] = self.tap_start

    def set(self, amplitude: float, frequency: float, phase: float) -> None:
        super().set(amplitude, frequency, phase)
        self._fill()

    def parameters(self) -> dict:
        return {"amplitude": self.amplitude, "frequency": self.frequency, "phase": self.phase,
                "tap_duration": self.tap_duration, "tap_start": self.tap_start}

    def set_parameters(self, **values) -> None:
        p = {**self.parameters(), **{k: float(v) for k, v in values.items()}}
        if not p["tap_duration"] > 0:
            raise ValueError(f"tap_duration must be positive, got {p['tap_duration']!r}")
        self.tap_duration, self.tap_start = p["tap_duration"], p["tap_start"]
        self.set(p["amplitude"], p["frequency"], p["phase"])

    @ti.func
    def offset(self, t):
        s = t - self.params[2]
        w = 0.0
        if s >= 0.0 and s < self.params[1]:
            w = self.params[0] * ti.sin(math.pi * s / self.params[1])
        return w

    @ti.func
    def velocity(self, t):
        s = t - self.params[2]
        rate = math.pi / self.params[1]
        wv = 0.0
        if s >= 0.0 and s < self.params[1]:
            wv = self.params[0] * rate * ti.cos(rate * s)
        return wv

    def offset_py(self, t: float) -> float:
        s = t - self.tap_start
        return self.amplitude * math.sin(math.pi * s / self.tap_duration) if 0.0 <= s < self.tap_duration else 0.0

    def velocity_py(self, t: float) -> float:
        s = t - self.tap_start
        rate = math.pi / self.tap_duration
        return self.amplitude * rate * math.cos(rate * s) if 0.0 <= s < self.tap_duration else 0.0

    def gamma(self, g: float):
        return None

    def peak_offset(self) -> float:
        return self.amplitude

    def peak_acceleration(self) -> float:
        """A (pi / tau)^2 [m/s^2]."""
        return self.amplitude * (math.pi / self.tap_duration) ** 2
