"""Θ inference from κ(t) (seed Eq. 16) and the time-rescaling identity n(t; Θ) = n(Θt; 1)."""

import numpy as np
import pytest

from smolagg.distribution import fit_kappa_series, kappa_constant_kernel
from smolagg.inference import infer_theta, kappa_reference
from smolagg.solvers import solve_pbe

N0 = 1.6126e11  # [1/m³]


def gyration_kernel(n: int, gamma0: float = 11.0 * 3.3555e-10) -> np.ndarray:
    """Stand-in for the paper's kernel (seed Eqs. 13, 15 with R_g, χ = D_f = 1.64) [m³/s]."""
    a = np.arange(1, n + 1, dtype=float)
    r = (a / 1.64) ** (1 / 1.64)
    r[0], r[1] = 1.0, np.sqrt(1.6)
    return gamma0 * ((r[:, None] + r[None, :]) / 2.0) ** 3


@pytest.mark.parametrize("theta", [0.05, 0.4, 1.0])
def test_theta_rescales_time_exactly(theta: float) -> None:
    k = gyration_kernel(50)
    t = np.linspace(0.0, 2e-3, 9)
    a = solve_pbe(theta * k, N0, t, rtol=1e-10, atol=1e-16)
    b = solve_pbe(k, N0, theta * t, rtol=1e-10, atol=1e-16)
    np.testing.assert_allclose(a.n / N0, b.n / N0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.t * theta, b.t, rtol=1e-15)


def test_constant_kernel_theta_recovered_from_exact_kappa() -> None:
    n, theta = 200, 0.37
    t = np.linspace(0.0, 8.0, 17)
    kappa = np.r_[0.0, kappa_constant_kernel(theta * t[1:])]
    inf = infer_theta(t, kappa, np.ones((n, n)), 1.0, n_grid=300)
    np.testing.assert_allclose(inf.theta_t, theta, rtol=2e-4)
    assert inf.theta_mean == pytest.approx(theta, rel=2e-4)
    assert inf.theta_fit == pytest.approx(theta, rel=1e-4)
    assert inf.fit_rms < 1e-4 and np.all(inf.in_range)
    # the reference is the exact κ_1(t)
    s = np.linspace(0.5, 8.0, 7)
    np.testing.assert_allclose(inf.reference(s), kappa_constant_kernel(s), rtol=1e-4)


def test_gyration_kernel_theta_from_a_pbe_series_with_uncertainties() -> None:
    rng = np.random.default_rng(11)
    k, theta = gyration_kernel(50), 0.6
    t = np.linspace(0.0, 2e-3, 21)
    data = solve_pbe(theta * k, N0, t)
    ser = fit_kappa_series(data.t, data.n, N0)
    ref = kappa_reference(k, N0, 2e-3, n_grid=300)
    clean = infer_theta(t, ser.kappa, reference=ref)
    assert clean.theta_mean == pytest.approx(theta, rel=2e-3)
    assert clean.theta_fit == pytest.approx(theta, rel=2e-3)
    sigma = 0.02 * ser.kappa[1:]
    noisy = ser.kappa[1:] + rng.normal(0.0, sigma)
    inf = infer_theta(t[1:], noisy, reference=ref, kappa_std=sigma, n_bootstrap=100)
    assert abs(inf.theta_fit - theta) < 4 * inf.theta_fit_std
    assert abs(inf.theta_mean - theta) < 4 * inf.theta_mean_std
    lo, hi = inf.theta_fit_interval
    assert lo < inf.theta_fit < hi and np.all(inf.theta_t_std > 0)


def test_out_of_range_kappa_is_clipped_and_flagged() -> None:
    n = 100
    t = np.array([1.0, 2.0, 4.0])
    kappa = kappa_constant_kernel(t) * np.array([1.0, 1.0, 3.0])  # the last grows too fast
    inf = infer_theta(t, kappa, np.ones((n, n)), 1.0, n_grid=200)
    assert list(inf.in_range) == [True, True, False] and inf.theta_t[-1] == 1.0


def test_bad_input_is_named() -> None:
    k = np.ones((10, 10))
    with pytest.raises(ValueError, match="strictly increasing"):
        infer_theta([1.0, 0.5], [0.2, 0.3], k, 1.0)
    with pytest.raises(ValueError, match="equal length"):
        infer_theta([1.0, 2.0], [0.2], k, 1.0)
    with pytest.raises(ValueError, match="reference"):
        infer_theta([1.0], [0.2])
    with pytest.raises(ValueError, match="kappa_std"):
        infer_theta([1.0], [0.2], k, 1.0, kappa_std=[0.0])


def test_table_bootstrap_uncertainty_agrees_with_the_spread_over_independent_samples(tmp_path):
    """Sample agglomerate counts from a PBE solution with known Θ many times: the spread of the
    inferred Θ over independent samples is what the bootstrap of one sample claims."""
    import pandas as pd

    from smolagg.design import DesignInputs
    from smolagg.inference import infer_from_table

    inputs = DesignInputs.paper(Ad=1.3, sizes=20)
    n0 = inputs.scene.number_density
    theta = 0.2
    t = np.linspace(0.0, 2e-3, 6)
    sol = solve_pbe(theta * inputs.kernel().matrix(20), n0, t)
    reference = kappa_reference(inputs.kernel().matrix(20), n0, t[-1], n_grid=200)
    rng = np.random.default_rng(7)
    primaries = 3000
    estimates, claimed = [], []
    for r in range(10):
        rows = []
        for k, tk in enumerate(t):
            number = sol.n[k]
            agglomerates = round(float(primaries * number.sum() / n0))
            counts = rng.multinomial(agglomerates, number / number.sum())
            rows += [(tk, a + 1, c) for a, c in enumerate(counts) if c > 0]
        path = tmp_path / f"sample{r}.csv"
        pd.DataFrame(rows, columns=["time", "size", "count"]).to_csv(path, index=False)
        res = infer_from_table(
            path, inputs, time_unit="s", n_bootstrap=30, seed=r, reference=reference
        )
        estimates.append(res.theta)
        claimed.append(res.theta_std)
    spread = float(np.std(estimates, ddof=1))
    ratio = float(np.median(claimed)) / spread
    assert 0.5 < ratio < 2.0, (ratio, spread, claimed)
    assert abs(np.mean(estimates) - theta) < 3 * spread + 0.03 * theta
