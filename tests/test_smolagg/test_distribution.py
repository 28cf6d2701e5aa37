"""Seed Eq. (14): β(κ), the κ fit and its exact twin, the constant-kernel solution."""

import numpy as np
import pytest

from smolagg.distribution import (
    beta_of_kappa,
    exponential_distribution,
    fit_kappa,
    fit_kappa_series,
    kappa_constant_kernel,
    mean_sizes,
    particle_fraction,
)
from smolagg.pbe import constant_kernel_solution
from smolagg.solvers import solve_pbe


@pytest.mark.parametrize("kappa", [0.05, 0.3, 1.0, 4.0, 50.0, 1e4])
def test_beta_conserves_the_primaries(kappa: float) -> None:
    a = np.arange(1, int(60 * kappa) + 200, dtype=float)
    y = exponential_distribution(a, kappa)
    assert y @ a == pytest.approx(1.0, rel=1e-10)
    assert beta_of_kappa(kappa) == pytest.approx(2 * np.cosh(1 / kappa) - 2, rel=1e-9)


@pytest.mark.parametrize("tau", [0.2, 1.0, 3.0, 10.0])
def test_constant_kernel_solution_is_eq14_with_known_kappa(tau: float) -> None:
    a = np.arange(1, 400, dtype=float)
    exact = constant_kernel_solution(a, tau)
    kappa = float(kappa_constant_kernel(tau))
    np.testing.assert_allclose(exponential_distribution(a, kappa), exact, rtol=1e-11)
    fit = fit_kappa(exact)
    assert fit.kappa == pytest.approx(kappa, rel=1e-10)
    assert fit.kappa_std < 1e-8 * kappa and fit.rms_log_residual < 1e-9
    assert fit.r_squared == pytest.approx(1.0, abs=1e-12)
    free = fit_kappa(exact, tie_beta=False)
    assert free.kappa == pytest.approx(kappa, rel=1e-9)
    assert free.beta == pytest.approx(float(beta_of_kappa(kappa)), rel=1e-8)


def test_fit_recovers_kappa_from_a_solved_pbe() -> None:
    n = 200
    res = solve_pbe(np.ones((n, n)), 1.0, [0.0, 0.5, 2.0, 6.0], rtol=1e-11, atol=1e-16)
    series = fit_kappa_series(res.t, res.n, res.n_scale)
    np.testing.assert_allclose(series.kappa[1:], kappa_constant_kernel(res.t[1:]), rtol=1e-6)
    # t = 0: only monomers, the single point n(1)/n0 = 1 is the κ = 0 limit
    assert series.n_points[0] == 1 and series.kappa[0] == 0.0


def test_noisy_tail_and_zeros_are_handled_with_an_honest_uncertainty() -> None:
    rng = np.random.default_rng(3)
    kappa = 2.5
    a = np.arange(1, 60, dtype=float)
    clean = exponential_distribution(a, kappa)
    noisy = clean * np.exp(rng.normal(0.0, 0.05, a.size))
    noisy[30:] = 0.0  # a sparse tail: zeros beyond some size
    noisy[25] = 1e-4  # below the 0.3 % cut: ignored
    fits = [
        fit_kappa(clean * np.exp(rng.normal(0.0, 0.05, a.size)), a, sigma=0.05 * clean)
        for _ in range(200)
    ]
    ks = np.array([f.kappa for f in fits])
    # the reported σ matches the spread of repeated fits (within 25 %)
    assert np.std(ks) == pytest.approx(np.mean([f.kappa_std for f in fits]), rel=0.25)
    assert np.mean([f.reduced_chi2 for f in fits]) == pytest.approx(1.0, abs=0.25)
    f = fit_kappa(noisy, a)
    assert abs(f.kappa - kappa) < 4 * f.kappa_std and f.kappa_std > 0
    assert f.max_size_used < 26 and f.n_points == int(np.sum(noisy >= 3e-3))


def test_single_point_and_empty_input() -> None:
    f = fit_kappa([0.9, 0.0, 0.0])
    # (1 − q)² = 0.9 with q = e^{−1/κ}
    q = 1 - np.sqrt(0.9)
    assert f.kappa == pytest.approx(-1 / np.log(q), rel=1e-10) and np.isnan(f.kappa_std)
    with pytest.raises(ValueError, match="threshold"):
        fit_kappa([1e-5, 0.0])
    with pytest.raises(ValueError, match="finite"):
        fit_kappa([0.5, np.nan])
    with pytest.raises(ValueError, match="kappa"):
        exponential_distribution([1, 2], -1.0)


def test_particle_fraction_and_means() -> None:
    n = np.array([4.0, 2.0, 1.0, 0.0])  # 4 + 4 + 3 = 11 primaries
    np.testing.assert_allclose(particle_fraction(n, 11.0), [4 / 11, 4 / 11, 3 / 11, 0.0])
    m = mean_sizes(n)
    assert m.number_mean == pytest.approx(11 / 7)
    assert m.mass_mean == pytest.approx((4 + 8 + 9) / 11)
    assert m.fraction_in_agglomerates == pytest.approx(7 / 11)


def test_kappa_from_number_lives_beside_the_fit():
    from smolagg import design, distribution

    assert design.kappa_from_number is distribution.kappa_from_number
    sizes = np.arange(1, 4000)
    m0 = distribution.exponential_distribution(sizes, 2.0).sum()
    assert float(distribution.kappa_from_number(m0)) == pytest.approx(2.0, rel=1e-10)
    assert float(distribution.kappa_from_number(1.0)) == 0.0


def test_one_parameter_fit_reaches_the_least_squares_minimum():
    """The κ fit's 1-D Gauss–Newton iteration lands where scipy's least_squares does (to the
    flatness of the minimum) and never at a larger sum of squares."""
    import math

    from scipy.optimize import least_squares

    from smolagg.distribution import PAPER_THRESHOLD, _initial_kappa, _log_beta

    rng = np.random.default_rng(7)
    a = np.arange(1, 80)
    for _ in range(40):
        k = math.exp(rng.uniform(-2.0, 4.0))
        y = exponential_distribution(a, k) * np.exp(rng.normal(0.0, 0.2, a.size))
        use = y >= PAPER_THRESHOLD
        if use.sum() < 2:
            continue
        ly, aa = np.log(y[use]), a[use]

        def resid(x, ly=ly, aa=aa):
            kk = math.exp(x[0])
            return ly - (_log_beta(kk) - aa / kk)

        ref = least_squares(
            resid, [math.log(_initial_kappa(aa, ly))], method="lm", xtol=1e-15, ftol=1e-15
        )
        fit = fit_kappa(y)
        assert fit.kappa == pytest.approx(math.exp(ref.x[0]), rel=1e-7)
        ours = resid([math.log(fit.kappa)])
        assert ours @ ours <= ref.fun @ ref.fun * (1 + 1e-12)
