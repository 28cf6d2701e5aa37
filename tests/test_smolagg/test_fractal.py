"""Agglomerate structure: Eq. (13), the (χ, D_f) fit, masses and response-time readings."""

import math

import numpy as np
import pytest

from smolagg.fractal import (
    AgglomerateModel,
    agglomerate_mass,
    agglomerate_response_time,
    fit_fractal_structure,
    gyration_radius,
)


def test_gyration_radius_fixed_points_and_power_law():
    r = gyration_radius([1, 2, 3, 10, 50], 2.0, chi=1.64, fractal_dimension=1.64)
    assert r[0] == 2.0
    assert r[1] == pytest.approx(math.sqrt(1.6) * 2.0, rel=1e-15)
    for a, v in zip([3, 10, 50], r[2:], strict=True):
        assert v == pytest.approx(2.0 * (a / 1.64) ** (1 / 1.64), rel=1e-14)


def test_gyration_radius_is_monotone_on_real_sizes():
    a = np.linspace(1, 60, 2000)
    r = gyration_radius(a, 1.0)
    assert np.all(np.diff(r) > 0)
    with pytest.raises(ValueError, match="size"):
        gyration_radius([0.5], 1.0)
    with pytest.raises(ValueError, match="fractal_dimension"):
        gyration_radius([3], 1.0, fractal_dimension=3.5)


def test_fit_recovers_exact_structure_and_uncertainty_shrinks():
    rng = np.random.default_rng(1)
    a = np.repeat(np.arange(3, 13), 40)
    exact = gyration_radius(a, 1e-5, chi=1.7, fractal_dimension=1.6)
    fit = fit_fractal_structure(a, exact, 1e-5)
    assert fit.chi == pytest.approx(1.7, rel=1e-10)
    assert fit.fractal_dimension == pytest.approx(1.6, rel=1e-10)
    assert fit.r_squared == pytest.approx(1.0)
    noisy = exact * np.exp(0.05 * rng.standard_normal(a.size))
    fit_n = fit_fractal_structure(
        np.concatenate([[1, 2], a]), np.concatenate([[1e-5, 1.26e-5], noisy]), 1e-5
    )
    assert fit_n.n_samples == a.size  # sizes 1 and 2 are ignored
    assert abs(fit_n.fractal_dimension - 1.6) < 4 * fit_n.fractal_dimension_error
    assert abs(fit_n.chi - 1.7) < 4 * fit_n.chi_error
    assert 0 < fit_n.fractal_dimension_error < 0.1


def test_fit_rejects_degenerate_samples():
    with pytest.raises(ValueError, match="distinct sizes"):
        fit_fractal_structure([3, 3, 3], [1.0, 1.1, 1.2], 1.0)


def test_response_time_readings():
    r_p, rho, mu = 1e-5, 80.0, 1e-5
    tau_p = 2 * rho * r_p**2 / (9 * mu)
    a = np.array([1, 2, 5, 20])
    rg = gyration_radius(a, r_p)
    default = agglomerate_response_time(a, r_p, rho, mu)
    assert default[0] == pytest.approx(tau_p)
    np.testing.assert_allclose(default, tau_p * a * r_p / rg, rtol=1e-14)
    solid = agglomerate_response_time(a, r_p, rho, mu, model="solid-sphere")
    np.testing.assert_allclose(solid, 2 * rho * rg**2 / (9 * mu), rtol=1e-14)
    primary = agglomerate_response_time(a, r_p, rho, mu, model="primary")
    np.testing.assert_allclose(primary, tau_p)
    # mass-gyration: tau_A = A m_1 / (6 pi mu R_g)
    m1 = 4 / 3 * math.pi * rho * r_p**3
    np.testing.assert_allclose(default, agglomerate_mass(a, m1) / (6 * math.pi * mu * rg))
    with pytest.raises(ValueError, match="model"):
        agglomerate_response_time(a, r_p, rho, mu, model="stokes")


def test_agglomerate_model_matches_functions():
    m = AgglomerateModel(1e-5, 80.0, 1e-5, 1.5, 1.8, "solid-sphere")
    np.testing.assert_allclose(m.radius([4, 9]), gyration_radius([4, 9], 1e-5, 1.5, 1.8))
    np.testing.assert_allclose(
        m.response_time([4, 9]),
        agglomerate_response_time([4, 9], 1e-5, 80.0, 1e-5, 1.5, 1.8, "solid-sphere"),
    )
    with pytest.raises(ValueError, match="response_time_model"):
        AgglomerateModel(1e-5, 80.0, 1e-5, response_time_model="x")
