"""taichigran.model.stability: the stable time step of each contact spring (which spring, which
mass, which factor), against the damped-oscillator bound computed here, and the paper's
numbers (the wall's normal spring limits dt to 9.6e-6 s; a pair contact lasts 1.8e-5 s)."""

import math

import pytest

from taichigran.config import Config
from taichigran.errors import InputError
from taichigran.model import stability


def bound(k: float, gamma: float, m: float) -> float:
    """Central differences on x'' = -(k/m) x - gamma x': dt < (2/omega)(sqrt(1 + zeta^2) - zeta)."""
    omega = math.sqrt(k / m)
    zeta = gamma / (2 * omega)
    return 2 / omega * (math.sqrt(1 + zeta**2) - zeta)


def mass(d: float, rho: float = 1600.0) -> float:
    return rho * math.pi * d**3 / 6


def test_an_undamped_spring_is_stable_below_two_over_omega():
    cfg = Config().replace({"contact.gamma_n": 0.0, "wall.gamma_n": 0.0})
    m = mass(140e-6)
    limits = stability.spring_limits(cfg)
    assert limits["pair normal"] == pytest.approx(2 / math.sqrt(cfg.contact.kn / (m / 2)), rel=1e-12)
    assert limits["wall normal"] == pytest.approx(2 / math.sqrt(cfg.wall.kn / m), rel=1e-12)


def test_frictionless_contacts_have_no_tangential_spring_and_friction_adds_them():
    cfg = Config()
    assert set(stability.spring_limits(cfg)) == {"pair normal", "wall normal"}
    cfg = cfg.replace({"contact.xmu": 0.1, "wall.xmu": 0.1})
    limits = stability.spring_limits(cfg)
    m = mass(140e-6)
    # the contact point of a solid sphere accelerates 7/2 times faster than its centre
    assert limits["pair tangential"] == pytest.approx(bound(3.5 * cfg.contact.kt, 3.5 * cfg.contact.gamma_t, m / 2), rel=1e-12)
    assert limits["wall tangential"] == pytest.approx(bound(3.5 * cfg.wall.kt, 3.5 * cfg.wall.gamma_t, m), rel=1e-12)
    assert stability.stability_limit(cfg)[1] == "wall tangential"  # the stiff wall kt needs ~1e-7 s
    no_damping = cfg.replace({"contact.dampflag": 0})
    assert stability.spring_limits(no_damping)["pair tangential"] == pytest.approx(
        bound(3.5 * cfg.contact.kt, 0.0, m / 2), rel=1e-12)


def test_the_paper_s_wall_normal_spring_limits_dt_to_9_6_microseconds():
    cfg = Config()
    limits = stability.spring_limits(cfg)
    assert limits["pair normal"] == pytest.approx(bound(cfg.contact.kn, cfg.contact.gamma_n, mass(140e-6) / 2), rel=1e-12)
    assert limits["wall normal"] == pytest.approx(bound(cfg.wall.kn, cfg.wall.gamma_n, mass(140e-6)), rel=1e-12)
    limit, name = stability.stability_limit(cfg)
    assert name == "wall normal" and limit == pytest.approx(9.59e-6, rel=1e-3)
    assert limits["pair normal"] == pytest.approx(1.13e-5, rel=1e-2)
    assert stability.contact_time(cfg) == pytest.approx(1.8e-5, rel=0.02)


def test_the_smallest_sphere_of_the_distribution_sets_the_limit():
    cfg = Config().replace({"particles.polydispersity": 0.2})
    assert stability.diameter_range(cfg) == pytest.approx((112e-6, 168e-6))
    gaussian = cfg.replace({"particles.distribution": "gaussian", "particles.polydispersity": 0.1})
    assert stability.diameter_range(gaussian) == pytest.approx((105e-6, 175e-6))  # +-2.5 sigma
    limit, _ = stability.stability_limit(cfg)
    assert limit == pytest.approx(bound(cfg.wall.kn, cfg.wall.gamma_n, mass(112e-6)), rel=1e-12)
    assert limit < stability.stability_limit(Config())[0]
    # a given lightest mass (the engine's, from the drawn radii) overrides the distribution's
    assert stability.stability_limit(cfg, m_min=mass(140e-6))[0] == pytest.approx(stability.stability_limit(Config())[0])


def test_an_unstable_time_step_is_one_input_error_naming_the_spring():
    cfg = Config().replace({"run.dt": 1e-5})
    with pytest.raises(InputError, match=r"run.dt = 1e-05 s is unstable: the wall normal spring needs dt < 9.59e-06 s"):
        stability.check_time_step(cfg)
    assert stability.check_time_step(Config()) == pytest.approx(stability.stability_limit(Config())[0])
