"""Sinusoidal shaking of the container (MODEL.md section 3), in plain Python.

w(t) = A sin(2 pi f t + phase) [m], w'(t) = A 2 pi f cos(2 pi f t + phase) [m/s] on the shaking
clock t [s], and the dimensionless peak acceleration Gamma = A (2 pi f)^2 / g. The engine's
``@ti.func`` twins are in :class:`taichigran.engine.container.SinusoidalShaking`.
"""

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
