"""The time-step limit and the impact overlap of a damped contact spring, against the textbook
form and a direct integration of x'' = -omega^2 x - gamma x'."""

import math

import pytest

from taichigran.model.stability import _limit, impact_overlap


def deepest_overlap_integrated(omega: float, gamma: float, speed: float) -> float:
    """max x(t) of x'' = -omega^2 x - gamma x', x(0) = 0, x'(0) = speed, integrated with RK4 in steps
    of 1/2000 of the faster time scale until the velocity turns; the maximum refined by the
    parabola through the last three points."""
    h = min(1.0 / omega, 1.0 / gamma if gamma else math.inf) / 2000

    def acc(x, v):
        return -omega * omega * x - gamma * v

    x, v, xs = 0.0, speed, [0.0]
    while v > 0:
        k1x, k1v = v, acc(x, v)
        k2x, k2v = v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v)
        k3x, k3v = v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v)
        k4x, k4v = v + h * k3v, acc(x + h * k3x, v + h * k3v)
        x, v = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x), v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        xs.append(x)
    a, b, c = xs[-3:]
    return b + (a - c) ** 2 / (8 * (2 * b - a - c))  # the vertex of the parabola through them


@pytest.mark.parametrize("zeta", [0.0, 0.0295, 0.3, 0.999, 1.0, 1.001, 3.0, 100.0])
def test_the_impact_overlap_is_the_maximum_of_the_damped_oscillator(zeta):
    omega, speed, m = 1.7e5, 0.3, 1.15e-9  # the paper's pair contact hit at 0.3 m/s (zeta = 0.0295)
    gamma = 2 * zeta * omega
    expected = deepest_overlap_integrated(omega, gamma, speed)
    assert impact_overlap(omega**2 * m, gamma, m, speed) == pytest.approx(expected, rel=1e-7)


def test_a_heavily_damped_contact_stops_a_sphere_within_speed_over_gamma():
    """zeta >> 1: the dashpot alone stops it, x_max -> v / gamma (the asymptote taken beyond 1e8)."""
    k, m, v = 33.81, 1.15e-9, 0.3
    omega = math.sqrt(k / m)
    for zeta in (1e4, 1e7, 1e9, 1e30):
        gamma = 2 * zeta * omega
        assert impact_overlap(k, gamma, m, v) == pytest.approx(v / gamma, rel=2 * math.log(2 * zeta) / zeta**2 + 1e-15)


@pytest.mark.parametrize("zeta", [0.0, 0.03, 0.5, 1.0, 2.0, 10.0])
def test_the_stable_time_step_is_the_textbook_limit(zeta):
    k, m = 90.55, 2.3e-9
    omega = math.sqrt(k / m)
    gamma = 2 * zeta * omega
    textbook = (2 / omega) * (math.sqrt(1 + zeta**2) - zeta)  # Belytschko & Hughes
    assert _limit(k, gamma, m) == pytest.approx(textbook, rel=1e-12)


def test_at_large_damping_the_limit_is_two_over_gamma_not_zero():
    """The textbook form cancels to 0 (or worse) at large zeta; the limit tends to 2 / gamma."""
    k, m, gamma = 1e-300, 2.3e-9, 1.01e4
    omega = math.sqrt(k / m)
    zeta = gamma / (2 * omega)
    assert (2 / omega) * (math.sqrt(1 + zeta**2) - zeta) == 0.0
    assert _limit(k, gamma, m) == pytest.approx(2 / gamma, rel=1e-15)
