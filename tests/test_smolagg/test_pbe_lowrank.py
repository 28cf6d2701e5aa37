"""Low-rank discrete solver: low-rank kernels, FFT right-hand side, matrix-free implicit steps."""

import numpy as np
import pytest
import scipy.linalg as sl

from smolagg.pbe.analytic import constant_kernel_solution
from smolagg.pbe.discrete import PBESystem, jacobian_reference, solve_pbe
from smolagg.pbe.lowrank import (
    FastPBESystem,
    default_max_order,
    low_rank_kernel,
    solve_fast,
)
from smolagg.pbe.newton import LowerSolver, NewtonSolver
from smolagg.pbe.result import GelationWarning

N0 = 1.6126e11  # [1/m³]


def constant(i: np.ndarray, j: np.ndarray) -> np.ndarray:
    return np.ones(np.broadcast(i, j).shape)


def gyration(i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Stand-in gyration-radius kernel (seed Eq. 13, χ = D_f = 1.64) [m³/s]: exactly rank 4."""

    def rg(a: np.ndarray) -> np.ndarray:
        r = (a / 1.64) ** (1 / 1.64)
        return np.where(a < 1.5, 1.0, np.where(a < 2.5, np.sqrt(1.6), r))

    return 11 * 3.3555e-10 * ((rg(i) + rg(j)) / 2) ** 3


def smooth_nonseparable(i: np.ndarray, j: np.ndarray) -> np.ndarray:
    return (np.cbrt(i) + np.cbrt(j)) ** 2.5


@pytest.mark.parametrize(
    ("kernel", "rank"),
    [(constant, 1), (lambda i, j: i + j, 2), (lambda i, j: i * j, 1), (gyration, 4)],
)
@pytest.mark.parametrize("n", [500, 200_000])
def test_separable_kernels_have_their_exact_rank(kernel, rank: int, n: int) -> None:
    lr = low_rank_kernel(kernel, n)
    assert lr.rank == rank
    assert lr.max_rel_error <= 1e-9


def test_nonseparable_kernel_reaches_the_requested_accuracy() -> None:
    n = 1500
    lr = low_rank_kernel(smooth_nonseparable, n, tol=1e-10)
    a = np.arange(1.0, n + 1)
    exact = smooth_nonseparable(a[:, None], a[None, :])
    rel = np.max(np.abs(lr.matrix() - exact) / exact)
    assert rel == pytest.approx(lr.max_rel_error, rel=1e-6)  # every pair was checked
    assert rel <= 1e-7 and 3 <= lr.rank <= 30


def test_fft_rhs_and_jvp_match_the_dense_equation() -> None:
    n = 300
    lr = low_rank_kernel(gyration, n)
    start = np.r_[N0, np.zeros(n - 1)]
    fast = FastPBESystem(lr, start)
    dense = PBESystem(lr.matrix(), start)
    rng = np.random.default_rng(5)
    y = np.r_[rng.random(n) * np.exp(-np.arange(n) / 20.0), 0.0]
    a, b = np.empty(n + 1), np.empty(n + 1)
    fast.rhs(y, a)
    dense.rhs(y, b)
    # same scaling: both scale by the monomer kernel of the same matrix
    assert fast.rate_scale == pytest.approx(dense.rate_scale, rel=1e-12)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.max(np.abs(b)))
    v = rng.random(n + 1)
    jac = np.empty((n + 1, n + 1))
    dense.jacobian(y, jac)
    jv = np.empty(n + 1)
    fast.jvp(y, v, jv)
    np.testing.assert_allclose(jv, jac @ v, rtol=0, atol=1e-12 * np.max(np.abs(jac @ v)))


def test_flux_past_end_is_exact_where_no_pair_reaches_past_n() -> None:
    # all sizes ≤ N/2: no pair passes N, so the lost primaries' rate is exactly zero; the
    # mass balance −Σ A du_A instead reads the FFT round-off weighted by A (2e-5 here,
    # against rates up to 1e4)
    n = 1 << 14
    fast = FastPBESystem(low_rank_kernel(gyration, n), np.r_[N0, np.zeros(n - 1)])
    y = np.zeros(n + 1)
    y[: n // 2] = np.exp(-np.arange(n // 2) / 50.0)
    out = np.empty(n + 1)
    fast.rhs(y, out)
    assert out[n] == 0.0
    assert abs(float(np.arange(1, n + 1) @ out[:n])) > 0.0  # round-off the flux avoids
    # (the flux and its derivative against the dense pair sums: the test above)


def _linearisation(n: int, rng: np.random.Generator):
    """A low-rank gyration system of N = n sizes, a state u, its dense kernel and loss rates."""
    sys_ = FastPBESystem(low_rank_kernel(gyration, n), np.r_[1.0, np.zeros(n - 1)])
    u = rng.random(n) * np.exp(-np.arange(n) / 15.0)
    k = (sys_.f.T * sys_.lam) @ sys_.f
    return sys_, u, k, k @ u


@pytest.mark.numba
def test_lower_solver_is_the_triangular_part_of_the_newton_matrix() -> None:
    n = 150
    rng = np.random.default_rng(2)
    sys_, u, k, loss = _linearisation(n, rng)
    gain_part = jacobian_reference(k, u) + u[:, None] * k + np.diag(loss)
    gamma = 0.8
    t = np.eye(n) + gamma * np.diag(loss) - gamma * gain_part
    solver = LowerSolver(sys_.f, sys_.lam, block=8)  # several levels of the recursion
    solver.setup(u, loss)
    r = rng.random(n)
    z = solver.solve(r, gamma)
    np.testing.assert_allclose(z, sl.solve_triangular(t, r, lower=True), rtol=1e-11, atol=1e-13)


@pytest.mark.numba
def test_newton_solver_inverts_the_full_newton_matrix() -> None:
    n = 150
    rng = np.random.default_rng(3)
    sys_, u, k, loss = _linearisation(n, rng)
    solver = NewtonSolver(sys_.f, sys_.lam, block=8)
    solver.setup(u, loss)
    for gamma in (0.8, 30.0, 0.8):  # a new γ rebuilds the Woodbury factors, a repeat reuses them
        newton = np.eye(n) - gamma * jacobian_reference(k, u)
        r = rng.random(n)
        z = solver.solve(r, gamma)
        np.testing.assert_allclose(newton @ z, r, rtol=0, atol=1e-11 * np.max(np.abs(r)))
    assert solver.triangular_solves == 3 * (sys_.kernel.rank + 1)
    before = solver.triangular_solves
    solver.solve(rng.random(n), 0.8)
    assert solver.triangular_solves == before + 1


@pytest.mark.numba
def test_fft_rhs_kernels_against_plain_numpy() -> None:
    from smolagg.pbe import numba_kernels as kern

    rng = np.random.default_rng(5)
    r, n = 3, 40
    lam = rng.normal(size=r)
    w, v = rng.random((r, n)), rng.random((r, n))
    suffix = np.cumsum(v[:, ::-1], axis=1)  # Σ of the last i entries, i = 1..N
    plain = float(np.sum(lam * np.einsum("ri,ri->r", w * np.arange(1, n + 1), suffix)))
    assert kern.flux_past_end(lam, w, v) == pytest.approx(plain, rel=1e-13)
    a = rng.normal(size=(r, n)) + 1j * rng.normal(size=(r, n))
    b = rng.normal(size=(r, n)) + 1j * rng.normal(size=(r, n))
    out = np.empty(n, dtype=complex)
    kern.spectra_product_sum(lam, a, b, out)
    np.testing.assert_allclose(out, np.einsum("r,rk->k", lam, a * b), rtol=1e-13)
    conv, u, f = rng.random(2 * n), rng.random(n), rng.random((r, n))
    got = np.empty(n + 1)
    kern.shifted_gain_minus_loss(conv, 0.25, u, f, lam, got)
    want = np.r_[0.0, 0.25 * conv[: n - 1]] - u * (lam @ f)
    np.testing.assert_allclose(got[:n], want, rtol=1e-13, atol=1e-15)


def test_constant_kernel_n1e5_explicit() -> None:
    n, tau = 100_000, 10.0
    res = solve_fast(constant, n, 1.0, [0.0, 1.0, tau], integrator="dop853", rtol=1e-9)
    exact = constant_kernel_solution(np.arange(1, n + 1), res.t[:, None])
    m = exact > 1e-8
    assert np.max(np.abs(res.n[m] / exact[m] - 1.0)) <= 1e-6
    assert res.rank == 1 and res.min_concentration >= -1e-12
    # the lost primaries are the direct flux, so the defect carries the FFT round-off of the
    # gain summed with weight A over 10⁵ sizes (measured 2e-11)
    assert abs(res.mass_defect[-1]) < 1e-9


def test_constant_kernel_implicit_matrix_free() -> None:
    n, tau = 4096, 100.0
    res = solve_fast(constant, n, 1.0, [0.0, 10.0, tau], rtol=1e-8, atol=1e-16)
    exact = constant_kernel_solution(np.arange(1, n + 1), res.t[:, None])
    m = exact > 1e-6 * exact.max(axis=1, keepdims=True)
    assert np.max(np.abs(res.n[m] / exact[m] - 1.0)) <= 2e-5
    assert res.success and res.integrator == "cvode"


def test_gelling_kernel_past_gelation_matches_the_dense_solver() -> None:
    n = 1000
    t = np.linspace(0.0, 6e-3, 13)  # ≈ 3.5 collision times: far past the 1 % loss
    with pytest.warns(GelationWarning):
        fast = solve_fast(gyration, n, N0, t, rtol=1e-7, atol=1e-13)
    with pytest.warns(GelationWarning):
        dense = solve_pbe(
            gyration(*np.meshgrid(np.arange(1.0, n + 1), np.arange(1.0, n + 1))),
            N0,
            t,
            rtol=1e-7,
            atol=1e-13,
        )
    assert np.all(np.isfinite(fast.n)) and fast.min_concentration >= -1e-12
    np.testing.assert_allclose(fast.n / N0, dense.n / N0, rtol=0, atol=1e-5)
    assert fast.loss_time == pytest.approx(dense.loss_time, rel=1e-3)
    np.testing.assert_allclose(fast.truncation_loss, dense.truncation_loss, atol=1e-5)


@pytest.mark.parametrize("factor", [1e-8, 1e8])
def test_extreme_magnitudes(factor: float) -> None:
    n = 4096
    t = np.array([0.0, 5.0, 50.0])
    ref = solve_fast(constant, n, 1.0, t, integrator="dop853", rtol=1e-9)
    res = solve_fast(
        lambda i, j: factor * constant(i, j), n, 1.0, t / factor, integrator="dop853", rtol=1e-9
    )
    # same problem in scaled time: equal up to the integration tolerance
    np.testing.assert_allclose(res.n, ref.n, rtol=0, atol=1e-9)
    assert res.nfev == pytest.approx(ref.nfev, rel=0.1)


@pytest.mark.slow
def test_gelling_kernel_n1e4_long_horizon_fast_and_discrete_agree() -> None:
    # ≈ 6 s (fast) and 2 min, 3.7 GB (the discrete solver's dense path, BDF ≤ 3) here;
    # 3 collision times past the 1 % loss
    n = 10_000
    t = np.linspace(0.0, 5e-3, 6)
    with pytest.warns(GelationWarning):
        res = solve_fast(gyration, n, N0, t, rtol=1e-6, atol=1e-12)
    assert res.success and np.all(np.isfinite(res.n)) and res.min_concentration >= -1e-12
    assert res.truncation_loss[-1] > 0.5
    sizes = np.arange(1.0, n + 1)
    with pytest.warns(GelationWarning):
        dense = solve_pbe(gyration(sizes[:, None], sizes[None, :]), N0, t, rtol=1e-6, atol=1e-12)
    assert dense.success and dense.min_concentration >= -1e-12
    np.testing.assert_allclose(res.truncation_loss, dense.truncation_loss, atol=1e-4)
    np.testing.assert_allclose(res.n / N0, dense.n / N0, rtol=0, atol=1e-5)
    assert res.loss_time == pytest.approx(dense.loss_time, rel=1e-3)


@pytest.mark.slow
def test_gelling_kernel_n1e5_long_horizon_two_orders_agree() -> None:
    # ≈ 70 s (BDF ≤ 3, the default) and 2.5 min (BDF ≤ 2) on this machine; no dense solver
    # fits at 10⁵ sizes, so two integrators of different order check each other
    n = 100_000
    t = np.linspace(0.0, 5e-3, 6)
    lr = low_rank_kernel(gyration, n)
    runs = []
    for order in (3, 2):
        with pytest.warns(GelationWarning):
            res = solve_fast(lr, n, N0, t, rtol=1e-6, atol=1e-12, max_order=order)
        assert res.success and np.all(np.isfinite(res.n))
        assert res.min_concentration >= -1e-12 and np.max(np.abs(res.mass_defect)) < 1e-3
        runs.append(res)
    a, b = runs
    assert a.truncation_loss[-1] > 0.9  # 3 collision times past the 1 % loss
    np.testing.assert_allclose(a.truncation_loss, b.truncation_loss, atol=1e-3)
    # the monomers after gelation differed most: 1.4e-5 n0 (1.6e-4 relative) at t = 3 ms
    np.testing.assert_allclose(a.n / N0, b.n / N0, rtol=0, atol=5e-5)
    assert a.loss_time == pytest.approx(b.loss_time, rel=1e-3)


def test_bad_input_is_named() -> None:
    with pytest.raises(ValueError, match="N >= 2"):
        solve_fast(constant, 1, 1.0, [0.0, 1.0])
    with pytest.raises(ValueError, match="n0"):
        solve_fast(constant, 10, -1.0, [0.0, 1.0])
    with pytest.raises(ValueError, match="strictly increasing"):
        solve_fast(constant, 10, 1.0, [0.0, 2.0, 1.0])
    with pytest.raises(ValueError, match="integrator"):
        solve_fast(constant, 10, 1.0, [0.0, 1.0], integrator="euler")
    with pytest.raises(ValueError, match="max_order"):
        solve_fast(constant, 10, 1.0, [0.0, 1.0], max_order=6)
    with pytest.raises(ValueError, match="symmetric"):
        low_rank_kernel(lambda i, j: i + 2 * j, 10)
    with pytest.raises(ValueError, match="non-negative"):
        low_rank_kernel(lambda i, j: -(i + j), 10)


def test_bdf_order_limit_follows_the_spread_of_loss_rates() -> None:
    assert default_max_order(low_rank_kernel(constant, 1000)) == 5
    assert default_max_order(low_rank_kernel(gyration, 100)) == 5  # spread 3e2
    assert default_max_order(low_rank_kernel(gyration, 1000)) == 3  # spread 1.7e4
    assert solve_fast(gyration, 1000, N0, [0.0, 1e-3]).max_order == 3
    assert solve_fast(gyration, 100, N0, [0.0, 1e-3], max_order=2).max_order == 2
    assert solve_fast(constant, 100, 1.0, [0.0, 1.0], integrator="dop853").max_order is None
