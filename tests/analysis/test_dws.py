"""Predicted DWS g1 (Pine et al. 1990 diffusion approximation) in the three geometries."""

import numpy as np
import pytest

from taichigran.analysis import DWS, rotational_displacement
from taichigran.errors import InputError

LAMBDA = 532e-9
K0 = 2 * np.pi / LAMBDA


def test_backscattering_is_exp_minus_gamma_k0_rms():
    dws = DWS("backscattering", wavelength=LAMBDA, refractive_index=1.0, gamma=2.0)
    assert dws.k0 == pytest.approx(K0)
    msd = np.array([0.0, 1 / K0**2, 4 / K0**2])
    np.testing.assert_allclose(dws.g1_of(msd), [1.0, np.exp(-2.0), np.exp(-4.0)], rtol=1e-12)
    assert dws.linear_coefficient is None
    # Brownian scatterers, <dr^2> = 6 D t: g1 = exp(-gamma sqrt(6 t / tau)), tau = 1/(D k0^2)
    diff, t = 1e-13, np.logspace(-6, -2, 30)
    tau = 1 / (diff * K0**2)
    g = dws.compute(t, 6 * diff * t).g1
    np.testing.assert_allclose(g, np.exp(-2.0 * np.sqrt(6 * t / tau)), rtol=1e-12)
    # the 1/e decay time: gamma sqrt(6 t/tau) = 1
    assert dws.decay_time == pytest.approx(tau / (6 * 4.0), rel=0.02)


def test_transmission_slab_formula_and_its_linear_limit():
    L, lstar = 4e-3, 4e-4
    dws = DWS("transmission", wavelength=LAMBDA, thickness=L, transport_mean_free_path=lstar)
    b = L / lstar
    x = np.array([1e-4, 0.05, 0.5, 2.0])
    s = np.sqrt(x)
    direct = (b + 4 / 3) / (5 / 3) * (np.sinh(s) + 2 / 3 * s * np.cosh(s)) / (
        (1 + 4 * x / 9) * np.sinh(b * s) + 4 / 3 * s * np.cosh(b * s))
    np.testing.assert_allclose(dws.g1_of(x / K0**2), direct, rtol=1e-10)
    assert dws.g1_of(np.array([0.0]))[0] == pytest.approx(1.0)
    # small displacements: g1 = exp(-C <dr^2>) (the paper's eq. 4), C ~ k0^2 (L/l*)^2 / 6
    tiny = 1e-6 / K0**2
    c = dws.linear_coefficient
    assert -np.log(dws.g1_of(np.array([tiny]))[0]) / tiny == pytest.approx(c, rel=1e-4)
    thick = DWS("transmission", wavelength=LAMBDA, thickness=1000 * lstar, transport_mean_free_path=lstar)
    assert thick.linear_coefficient == pytest.approx(K0**2 * 1000**2 / 6, rel=0.005)
    # large thickness: the formula stays finite
    assert np.all(np.isfinite(dws.g1_of(np.logspace(-16, -10, 20))))


def test_linear_geometry_and_rotational_displacement():
    dws = DWS("linear", coefficient=1e14)
    np.testing.assert_allclose(dws.g1_of([0.0, 1e-14]), [1.0, np.exp(-1.0)])
    rmsd = np.array([1e-16, 4e-16])
    np.testing.assert_allclose(rotational_displacement(rmsd, 140e-6), rmsd)  # R = d/2
    np.testing.assert_allclose(rotational_displacement(rmsd, 140e-6, scatterer_radius=35e-6), rmsd / 4)
    with pytest.raises(InputError, match="wavelength"):
        DWS("backscattering")
    with pytest.raises(InputError, match="geometry"):
        DWS("sideways", wavelength=LAMBDA)
