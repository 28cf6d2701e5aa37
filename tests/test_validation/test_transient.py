"""The collision-rate history and the collision clock against closed forms."""

import numpy as np
import pandas as pd
import pytest

from smolagg.pbe import solve_pbe
from validation.collision_rates import pair_kernel_history
from validation.transient import collision_clock, rate_factor


def _synthetic_collisions(gamma, f, times, counts, volume):
    """Collision times whose cumulative count follows ∫ ½Γ f(t) N(t)²/V dt exactly (the k-th
    collision where the expected count reaches k − ½)."""
    fine = np.linspace(times[0], times[-1], 200001)
    n = np.interp(fine, times, counts)
    rate = 0.5 * gamma * f(fine) * n * n / volume
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(fine))])
    k = np.arange(1, int(cum[-1]) + 1) - 0.5
    return np.interp(k, cum, fine)


def test_history_recovers_a_stepped_rate():
    volume, gamma = 250.0, 3.0
    times = np.arange(0.0, 21.0)
    counts = 40000.0 / (1.0 + times / 8.0)
    f = lambda t: np.where(t < 1.0, 0.4, 1.0)  # noqa: E731
    hits = _synthetic_collisions(gamma, f, times, counts, volume)
    edges = np.array([0.0, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0])
    h = pair_kernel_history(times, counts, None, hits, volume, edges)
    expected = gamma * np.array([0.4, 0.4, 1, 1, 1, 1])
    np.testing.assert_allclose(h["gamma"], expected, rtol=2e-3)
    assert h["collisions"].sum() == hits.size
    # unlike pairs: no factor ½; the same collisions against twice the exposure halve Γ
    h2 = pair_kernel_history(times, counts, counts, hits, volume, edges)
    np.testing.assert_allclose(h2["gamma"], 0.5 * h["gamma"], rtol=1e-12)
    f_est = rate_factor(h.assign(gamma_over_gamma0=h["gamma"]))
    np.testing.assert_allclose(f_est, [0.4, 0.4, 1, 1, 1, 1], rtol=3e-3)


def test_exposure_is_the_exact_integral_of_the_interpolated_densities():
    # N(t) linear between snapshots at t = 0, 2, 3: V ∫ (N/V)² / 2 dt in closed form per piece
    t = np.array([0.0, 2.0, 3.0])
    counts = np.array([100.0, 60.0, 30.0])
    volume = 4.0
    h = pair_kernel_history(t, counts, None, np.array([]), volume, [0.0, 1.0, 3.0])

    def piece(n0, n1, length):  # ∫ N² over a linear piece
        return length * (n0 * n0 + n0 * n1 + n1 * n1) / 3.0

    first = piece(100.0, 80.0, 1.0)
    second = piece(80.0, 60.0, 1.0) + piece(60.0, 30.0, 1.0)
    np.testing.assert_allclose(h["exposure"], [first, second] / np.array(2 * volume), rtol=1e-13)


def test_clock_integrates_the_rate_factor():
    h = pd.DataFrame(
        {
            "t_from": [0.0, 1.0, 2.0],
            "t_to": [1.0, 2.0, 4.0],
            "collisions": [10, 60, 100],
            "exposure": [10 / 0.5, 60 / 1.5, 100 / 1.0],
        }
    )
    # the mean rate from t = 1 on: 160 collisions over 140 exposure
    f = np.array([0.5, 1.5, 1.0]) * 140 / 160
    np.testing.assert_allclose(rate_factor(h), f, rtol=1e-12)
    tau = collision_clock(h, np.array([0.0, 0.5, 1.0, 3.0, 6.0]))
    expected = [0.0, 0.5 * f[0], f[0], f[0] + f[1] + f[2], f[0] + f[1] + 2 * f[2] + 2.0]
    np.testing.assert_allclose(tau, expected, rtol=1e-12)
    with pytest.raises(ValueError, match="t_ref"):
        rate_factor(h, t_ref=10.0)


def test_pbe_on_a_clock_is_the_time_modulated_kernel():
    """n(t) of Eq. (11) with the kernel f(t)·Γ equals the stationary solution at τ(t) = ∫ f."""
    from scipy.integrate import solve_ivp

    size = 12
    a = np.arange(1, size + 1, dtype=float)
    kernel = 0.05 * (a[:, None] ** (1 / 3) + a[None, :] ** (1 / 3)) ** 2
    f = lambda t: 0.2 + 0.8 * (1 - np.exp(-t / 0.7))  # noqa: E731

    def rhs(t, n):  # Eq. (11), sizes past N dropped
        gain = np.array(
            [
                0.5 * sum(kernel[i, k - 1 - i] * n[i] * n[k - 1 - i] for i in range(k))
                for k in range(size)
            ]
        )
        return f(t) * (gain - n * (kernel @ n))

    t = np.array([0.0, 0.5, 1.0, 2.0, 4.0])
    n_init = np.zeros(size)
    n_init[0] = 1.0
    direct = solve_ivp(rhs, (0, t[-1]), n_init, t_eval=t, rtol=1e-10, atol=1e-13).y.T
    tau = np.array([0.2 * s + 0.8 * (s - 0.7 * (1 - np.exp(-s / 0.7))) for s in t])
    on_clock = solve_pbe(kernel, 1.0, tau, rtol=1e-10, atol=1e-13).n
    np.testing.assert_allclose(on_clock, direct, rtol=1e-6, atol=1e-11)


def test_bad_history_input_raises():
    with pytest.raises(ValueError, match="snapshot_times"):
        pair_kernel_history(np.array([0.0]), np.array([1.0]), None, np.array([]), 1.0, [0, 1])
    with pytest.raises(ValueError, match="edges"):
        pair_kernel_history(np.array([0.0, 1.0]), np.ones(2), None, np.array([]), 1.0, [1, 0])
