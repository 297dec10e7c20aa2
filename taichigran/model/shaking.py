"""The container motions (docs/model.md section 3: container motion), in plain Python.

Every motion moves the whole container along one axis (``axis``: 0 = x, 1 = y, 2 = z) by w(t) [m]
with velocity w'(t) [m/s] (its exact derivative) on the shaking clock t [s] (0 at the start of
shaking). The built-in kinds of ``[shaking] kind``:

- ``sine`` (the paper's): w = A sin(2 pi f t + phase), along z;
- ``two-frequency``: w = A sin(2 pi f t + phase) + A2 sin(2 pi f2 t + phase2), along z;
- ``taps``: a half-sine tap of height A and duration tau every period T, along z:
  w = A sin(pi s / tau) for s = t - T floor(t / T) < tau, else 0 (w' jumps at a tap's ends);
- ``ramp``: w = A(t) sin(2 pi f t + phase), A(t) = A + (A_end - A) min(t / T_ramp, 1), along z;
- ``horizontal``: w = A sin(2 pi f t + phase), along x.

Gamma is the peak acceleration over g, A (2 pi f)^2 / g, where one is defined. The engine's
``@ti.func`` twins are in :mod:`taichigran.engine.motions`; they evaluate the same formulas.
"""

from __future__ import annotations

import math


def offset(amplitude: float, frequency: float, phase: float, t: float) -> float:
    """w(t) = A sin(2 pi f t + phase) [m]; amplitude A [m], frequency f [Hz], phase [rad], t [s]."""
    return amplitude * math.sin(2 * math.pi * frequency * t + phase)


def velocity(amplitude: float, frequency: float, phase: float, t: float) -> float:
    """w'(t) = A omega cos(omega t + phase) [m/s], omega = 2 pi f."""
    omega = 2 * math.pi * frequency
    return amplitude * omega * math.cos(omega * t + phase)


def gamma(amplitude: float, frequency: float, g: float) -> float:
    """Gamma = A (2 pi f)^2 / g (g [m/s^2]; 9.81 where g = 0, so that Gamma stays defined)."""
    g = g if g != 0 else 9.81
    return amplitude * (2 * math.pi * frequency) ** 2 / g


# ---- the built-in kinds -------------------------------------------------------------------------
class Sine:
    """w = A sin(2 pi f t + phase) along ``axis`` (2: the paper's vertical shaking, 0: horizontal)."""

    def __init__(self, amplitude: float, frequency: float, phase: float = 0.0, axis: int = 2):
        self.amplitude, self.frequency, self.phase, self.axis = float(amplitude), float(frequency), float(phase), axis

    def offset(self, t: float) -> float:
        return offset(self.amplitude, self.frequency, self.phase, t)

    def velocity(self, t: float) -> float:
        return velocity(self.amplitude, self.frequency, self.phase, t)

    def gamma(self, g: float) -> float:
        return gamma(self.amplitude, self.frequency, g)

    def peak_offset(self) -> float:
        """max |w| [m]."""
        return self.amplitude

    def peak_speed(self) -> float:
        """max |w'| [m/s]: A 2 pi f."""
        return self.amplitude * 2 * math.pi * self.frequency


class TwoFrequency:
    """w = A sin(2 pi f t + phase) + A2 sin(2 pi f2 t + phase2) along z. No Gamma (the peak of
    |w''| depends on the ratio of the frequencies)."""

    axis = 2

    def __init__(self, amplitude, frequency, phase, amplitude2, frequency2, phase2=0.0):
        self.first = Sine(amplitude, frequency, phase)
        self.second = Sine(amplitude2, frequency2, phase2)
        self.amplitude, self.frequency, self.phase = self.first.amplitude, self.first.frequency, self.first.phase
        self.amplitude2, self.frequency2, self.phase2 = self.second.amplitude, self.second.frequency, self.second.phase

    def offset(self, t: float) -> float:
        return self.first.offset(t) + self.second.offset(t)

    def velocity(self, t: float) -> float:
        return self.first.velocity(t) + self.second.velocity(t)

    def gamma(self, g: float) -> None:
        return None

    def peak_offset(self) -> float:
        return self.first.amplitude + self.second.amplitude

    def peak_speed(self) -> float:
        """An upper bound of |w'| [m/s], reached where the two cosines peak together."""
        return self.first.peak_speed() + self.second.peak_speed()


class Taps:
    """Half-sine taps along z: w = A sin(pi s / tau) for s = t - T floor(t / T) < tau, else 0,
    w' = A (pi / tau) cos(pi s / tau) during a tap, else 0; tap_duration tau [s] <= tap_period
    T [s]. No Gamma (w' jumps at the start and end of each tap)."""

    axis = 2

    def __init__(self, amplitude, tap_duration, tap_period):
        self.amplitude, self.tap_duration, self.tap_period = float(amplitude), float(tap_duration), float(tap_period)

    def _since_tap(self, t: float) -> float:
        return t - self.tap_period * math.floor(t / self.tap_period)

    def offset(self, t: float) -> float:
        s = self._since_tap(t)
        return self.amplitude * math.sin(math.pi * s / self.tap_duration) if s < self.tap_duration else 0.0

    def velocity(self, t: float) -> float:
        s = self._since_tap(t)
        rate = math.pi / self.tap_duration
        return self.amplitude * rate * math.cos(rate * s) if s < self.tap_duration else 0.0

    def gamma(self, g: float) -> None:
        return None

    def peak_offset(self) -> float:
        return self.amplitude

    def peak_speed(self) -> float:
        """max |w'| [m/s]: A pi / tau, at a tap's start and end."""
        return self.amplitude * math.pi / self.tap_duration


class Ramp:
    """w = A(t) sin(2 pi f t + phase) along z, A(t) = A + (A_end - A) min(t / T_ramp, 1);
    w' = A(t) 2 pi f cos(2 pi f t + phase) + A'(t) sin(2 pi f t + phase), A' = (A_end - A) / T_ramp
    for t < T_ramp, else 0. Gamma: the one of the final amplitude A_end."""

    axis = 2

    def __init__(self, amplitude, frequency, phase, amplitude_end, ramp_time):
        self.amplitude, self.frequency, self.phase = float(amplitude), float(frequency), float(phase)
        self.amplitude_end, self.ramp_time = float(amplitude_end), float(ramp_time)

    def amplitude_at(self, t: float) -> tuple[float, float]:
        """(A(t) [m], A'(t) [m/s])."""
        slope = (self.amplitude_end - self.amplitude) / self.ramp_time
        if t < self.ramp_time:
            return self.amplitude + slope * t, slope
        return self.amplitude_end, 0.0

    def offset(self, t: float) -> float:
        a, _ = self.amplitude_at(t)
        return a * math.sin(2 * math.pi * self.frequency * t + self.phase)

    def velocity(self, t: float) -> float:
        a, slope = self.amplitude_at(t)
        omega = 2 * math.pi * self.frequency
        return a * omega * math.cos(omega * t + self.phase) + slope * math.sin(omega * t + self.phase)

    def gamma(self, g: float) -> float:
        return gamma(self.amplitude_end, self.frequency, g)

    def peak_offset(self) -> float:
        return max(self.amplitude, self.amplitude_end)

    def peak_speed(self) -> float:
        """An upper bound of |w'| [m/s]: max(A, A_end) 2 pi f + |A_end - A| / T_ramp."""
        return (max(self.amplitude, self.amplitude_end) * 2 * math.pi * self.frequency
                + abs(self.amplitude_end - self.amplitude) / self.ramp_time)


def horizontal(amplitude, frequency, phase=0.0) -> Sine:
    """The sinusoid along x."""
    return Sine(amplitude, frequency, phase, axis=0)


#: kind -> the Python law of the built-in kinds
LAWS = {"sine": Sine, "two-frequency": TwoFrequency, "taps": Taps, "ramp": Ramp, "horizontal": horizontal}

#: kind -> the ``[shaking]`` keys it reads (besides ``kind`` and ``duration``); amplitude [m],
#: frequency [Hz], phase [rad], amplitude2 [m], frequency2 [Hz], phase2 [rad], tap_duration [s],
#: tap_period [s], amplitude_end [m], ramp_time [s]
KIND_KEYS = {
    "sine": ("amplitude", "frequency", "phase"),
    "two-frequency": ("amplitude", "frequency", "phase", "amplitude2", "frequency2", "phase2"),
    "taps": ("amplitude", "tap_duration", "tap_period"),
    "ramp": ("amplitude", "frequency", "phase", "amplitude_end", "ramp_time"),
    "horizontal": ("amplitude", "frequency", "phase"),
}
#: the keys of the kinds that have no default (amplitude, frequency and phase default to the paper's)
REQUIRED_KEYS = ("amplitude2", "frequency2", "tap_duration", "tap_period", "amplitude_end", "ramp_time")
#: the keys every kind may set
COMMON_KEYS = ("amplitude", "frequency", "phase")


def law(kind: str, parameters: dict):
    """The Python law of a built-in kind from its parameters (the keys of KIND_KEYS[kind])."""
    return LAWS[kind](**{k: parameters[k] for k in KIND_KEYS[kind] if parameters.get(k) is not None})


def describe(s, gamma: float | None) -> str:
    """One line naming the motion of a [shaking] section ``s`` (its kind and keys) and Gamma."""
    if ":" in s.kind:
        head = f"motion {s.kind} (A = {s.amplitude:g} m, f = {s.frequency:g} Hz)"
    elif s.kind == "sine":
        head = f"A = {s.amplitude:g} m, f = {s.frequency:g} Hz"
    else:
        keys = ", ".join(f"{k} = {getattr(s, k):g}" for k in KIND_KEYS[s.kind] if getattr(s, k) is not None)
        head = f"{s.kind} ({keys})"
    return head + (f" (Gamma = {gamma:.3g})" if gamma is not None else " (no Gamma)")
