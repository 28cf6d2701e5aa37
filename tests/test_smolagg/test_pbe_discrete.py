"""The discrete Smoluchowski equation (seed Eq. 11): kernels, Jacobian, truncation, checks."""

import numpy as np
import pytest

from smolagg.pbe import numba_kernels as kern
from smolagg.pbe.analytic import (
    additive_kernel_solution,
    constant_kernel_solution,
    product_kernel_solution,
)
from smolagg.pbe.discrete import (
    PBESystem,
    check_kernel_matrix,
    gain_reference,
    jacobian_reference,
)
from smolagg.pbe.system import check_output_times, initial_distribution, moments

RNG = np.random.default_rng(7)


def _random_kernel(n: int) -> np.ndarray:
    a = RNG.random((n, n))
    return a + a.T


def _gain_loops(kernel: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Eq. (11)'s source term written literally: ½ Σ_{i+j=A} Γ(i, j) n(i) n(j)."""
    n = u.size
    out = np.zeros(n)
    for big_a in range(1, n + 1):
        for i in range(1, big_a):
            out[big_a - 1] += 0.5 * kernel[i - 1, big_a - i - 1] * u[i - 1] * u[big_a - i - 1]
    return out


@pytest.mark.numba
@pytest.mark.parametrize("n", [2, 3, 8, 13])
def test_gain_kernel_matches_references(n: int) -> None:
    k, u = _random_kernel(n), RNG.random(n)
    out = np.empty(n)
    kern.coagulation_gain(k, u, out)
    np.testing.assert_allclose(out, _gain_loops(k, u), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(gain_reference(k, u), _gain_loops(k, u), rtol=1e-13, atol=1e-15)


@pytest.mark.numba
@pytest.mark.parametrize("n", [2, 5, 11])
def test_fused_drop_rhs_matches_reference(n: int) -> None:
    k, u = _random_kernel(n), RNG.random(n)
    out = np.empty(n + 1)
    kern.drop_rhs(k, np.r_[u, 0.3], out)
    du = gain_reference(k, u) - u * (k @ u)
    np.testing.assert_allclose(out[:n], du, rtol=1e-12, atol=1e-14)
    # the flux past N from its definition ½ Σ_{i+j>N} (i+j) K u_i u_j
    s = np.arange(1, n + 1)
    tot = np.add.outer(s, s)
    flux = 0.5 * np.sum(np.where(tot > n, tot * k * np.outer(u, u), 0.0))
    assert out[n] == pytest.approx(flux, rel=1e-12)


@pytest.mark.numba
@pytest.mark.parametrize("n", [2, 6, 10])
def test_jacobian_and_tangent_kernels_match_references(n: int) -> None:
    k, u, v = _random_kernel(n), RNG.random(n), RNG.random(n)
    jac = np.empty((n, n))
    kern.coagulation_jacobian(k, u, k @ u, jac)
    np.testing.assert_allclose(jac, jacobian_reference(k, u), rtol=1e-13, atol=1e-14)
    tan = np.empty(n)
    kern.coagulation_gain_tangent(k, u, v, tan)
    # d/dε gain(u + εv) = Σ K u v (exact for a quadratic: central difference)
    eps = 1e-3
    fd = (gain_reference(k, u + eps * v) - gain_reference(k, u - eps * v)) / (2 * eps)
    np.testing.assert_allclose(tan, fd, rtol=1e-10, atol=1e-13)


@pytest.mark.parametrize("truncation", ["drop", "retain"])
def test_system_jacobian_is_the_derivative_of_the_rhs(truncation: str) -> None:
    n = 9
    k = _random_kernel(n)
    sys_ = PBESystem(k, initial_distribution(n, n0=2.0), truncation)
    y = RNG.random(sys_.n_states)
    jac = np.empty((y.size, y.size))
    sys_.jacobian(y, jac)
    fd = np.empty_like(jac)
    eps = 1e-4  # the rhs is quadratic: central differences are exact up to rounding
    for c in range(y.size):
        e = np.zeros(y.size)
        e[c] = eps
        fp, fm = np.empty(y.size), np.empty(y.size)
        sys_.rhs(y + e, fp)
        sys_.rhs(y - e, fm)
        fd[:, c] = (fp - fm) / (2 * eps)
    np.testing.assert_allclose(jac, fd, rtol=1e-8, atol=1e-9)
    v = RNG.random(y.size)
    jv = np.empty(y.size)
    sys_.jvp(y, v, jv)
    np.testing.assert_allclose(jv, jac @ v, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(sys_.jacobian_diagonal(y), np.diag(jac), rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("truncation", ["drop", "retain"])
def test_rhs_conserves_primaries_including_beyond_n(truncation: str) -> None:
    n = 12
    sys_ = PBESystem(_random_kernel(n), initial_distribution(n, n0=1.0), truncation)
    y = RNG.random(sys_.n_states)
    out = np.empty_like(y)
    sys_.rhs(y, out)
    assert sys_.sizes @ out[:n] + out[-1] == pytest.approx(0.0, abs=1e-12)
    assert out[-1] > 0  # primaries cross past N, never back


def test_scaling_makes_the_state_independent_of_units() -> None:
    n = 6
    k = _random_kernel(n)
    a = PBESystem(k, initial_distribution(n, n0=1.0))
    b = PBESystem(k * 3.3e-9, initial_distribution(n, n0=1.6e11))
    np.testing.assert_allclose(a.scaled_kernel, b.scaled_kernel, rtol=1e-14)
    np.testing.assert_allclose(a.initial_state(), b.initial_state(), rtol=1e-14)
    assert b.time_scale == pytest.approx(a.time_scale / (3.3e-9 * 1.6e11), rel=1e-14)


def test_exact_solutions_conserve_mass_and_have_the_known_moments() -> None:
    s = np.arange(1, 3001)
    for tau in (0.5, 2.0, 10.0):
        n = constant_kernel_solution(s, tau)
        m = moments(n)
        assert m[1] == pytest.approx(1.0, rel=1e-10)
        assert m[0] == pytest.approx(1.0 / (1.0 + tau / 2), rel=1e-10)
    n = additive_kernel_solution(s, 0.5)
    assert moments(n)[1] == pytest.approx(1.0, rel=1e-10)
    assert moments(n)[0] == pytest.approx(np.exp(-0.5), rel=1e-10)
    n = product_kernel_solution(s, 0.5)
    assert moments(n)[0] == pytest.approx(1.0 - 0.25, rel=1e-10)
    assert moments(n)[2] == pytest.approx(1.0 / (1.0 - 0.5), rel=1e-8)
    np.testing.assert_allclose(constant_kernel_solution(s[:3], 0.0), [1.0, 0.0, 0.0])


@pytest.mark.parametrize(
    ("matrix", "word"),
    [
        (np.ones((1, 1)), "N >= 2"),
        (np.ones((3, 2)), "square"),
        (np.array([[1.0, 2.0], [1.0, 1.0]]), "symmetric"),
        (np.array([[1.0, -1.0], [-1.0, 1.0]]), "non-negative"),
        (np.array([[1.0, np.nan], [np.nan, 1.0]]), "finite"),
    ],
)
def test_bad_kernel_matrix_is_named(matrix: np.ndarray, word: str) -> None:
    with pytest.raises(ValueError, match=word):
        check_kernel_matrix(matrix)


def test_bad_times_and_starts_are_named() -> None:
    with pytest.raises(ValueError, match="t_end"):
        check_output_times([0.0, 0.0 - 0.0])
    with pytest.raises(ValueError, match="strictly increasing"):
        check_output_times([0.0, 2.0, 1.0])
    with pytest.raises(ValueError, match=">= 0"):
        check_output_times([-1.0, 1.0])
    with pytest.raises(ValueError, match="n0"):
        initial_distribution(4, n0=-1.0)
    with pytest.raises(ValueError, match="n_init"):
        initial_distribution(4, n_init=[1.0, -1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="n_init"):
        initial_distribution(4, n_init=[1.0, 1.0])
    with pytest.raises(ValueError, match="truncation"):
        PBESystem(np.ones((3, 3)), np.array([1.0, 0, 0]), "clip")


@pytest.mark.numba
@pytest.mark.parametrize("n", [3, 17, 300])
def test_drop_rhs_given_blas_loss_matches_the_row_sum_kernel(n: int) -> None:
    k, y = _random_kernel(n), RNG.random(n + 1)
    fused, split = np.empty(n + 1), np.empty(n + 1)
    kern.drop_rhs(k, y, fused)
    kern.drop_rhs_given_loss(k, y, k @ y[:n], split)
    np.testing.assert_allclose(split, fused, rtol=1e-12, atol=1e-14 * np.abs(fused).max())
