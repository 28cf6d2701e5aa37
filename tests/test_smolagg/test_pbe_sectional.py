"""Sectional solvers (all schemes): discrete equivalence, Golovin, large agglomerates."""

from itertools import pairwise

import numpy as np
import pytest

from smolagg.pbe.analytic import constant_kernel_solution, golovin_solution
from smolagg.pbe.discrete import solve_pbe
from smolagg.pbe.grids import cell_edges, discretize_density, geometric_grid, hybrid_grid
from smolagg.pbe.sectional import solve_sectional


def additive(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u + v


def constant(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.ones(np.broadcast(u, v).shape)


def gyration(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Stand-in gyration-radius kernel on real sizes (seed Eq. 13, χ = D_f = 1.64) [m³/s]."""

    def rg(a: np.ndarray) -> np.ndarray:
        r = (a / 1.64) ** (1 / 1.64)
        return np.where(a < 1.5, 1.0, np.where(a < 2.5, np.sqrt(1.6), r))

    return 11 * 3.3555e-10 * ((rg(u) + rg(v)) / 2) ** 3


SCHEMES = ["three-moment", "cell-average", "fixed-pivot"]


@pytest.mark.parametrize("scheme", SCHEMES)
def test_integer_pivots_reproduce_the_discrete_equation(scheme: str) -> None:
    x = np.arange(1.0, 41.0)
    t = [0.0, 0.2, 0.6]
    sec = solve_sectional(additive, x, t, n0=1.0, rtol=1e-11, atol=1e-16, scheme=scheme)
    dis = solve_pbe(additive(x[:, None], x[None, :]), 1.0, t, rtol=1e-11, atol=1e-16)
    np.testing.assert_allclose(sec.number, dis.n, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sec.truncation_loss, dis.truncation_loss, atol=1e-12)


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("tau", [1.0, 3.0])
def test_golovin_exponential_start(tau: float, scheme: str) -> None:
    x = geometric_grid(1e6, 241, x_min=1e-3)  # ratio 2^(1/8) over 9 decades
    res = solve_sectional(additive, x, [0.0, tau], density=lambda v: np.exp(-v), scheme=scheme)
    exact = golovin_solution(x, tau) * x  # dN/d ln v
    got = res.per_log_size()[-1]
    err = np.abs(got / np.where(exact > 0, exact, 1.0) - 1.0)
    err[0] = 0.0  # the first pivot also holds the (tiny) start below x_min
    # the fixed-pivot method overshoots the steep tail: 2 % near the peak, 6 % at 1 % of it
    assert np.max(err[exact > 0.1 * exact.max()]) <= 0.02
    assert np.max(err[exact > 0.01 * exact.max()]) <= 0.06
    # number falls as e^{−τ} exactly (each fixed-pivot collision removes one agglomerate)
    assert res.moments[-1, 0] / res.moments[0, 0] == pytest.approx(np.exp(-tau), rel=1e-7)
    assert res.moments[-1, 1] == pytest.approx(1.0, abs=1e-9)
    # M2 = 2 e^{2τ} for this start; the fixed-pivot tail overshoots by a few %
    assert res.moments[-1, 2] / (2 * np.exp(2 * tau)) == pytest.approx(1.0, abs=0.08)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_billion_primary_agglomerates_constant_kernel(scheme: str) -> None:
    x = hybrid_grid(1e10, ratio=2 ** (1 / 8), discrete_up_to=16)  # ≈ 270 pivots
    assert 200 <= x.size <= 300
    tau = 1e8  # mean agglomerate ≈ τ/2 = 5e7 primaries
    res = solve_sectional(constant, x, [0.0, tau], n0=1.0, scheme=scheme)
    exact = constant_kernel_solution(x, tau) * x  # A n(A) ≈ dN/d ln A for smooth n(A)
    got = res.per_log_size()[-1]
    err = np.abs(got / np.where(exact > 0, exact, 1.0) - 1.0)
    assert np.max(err[exact > 0.1 * exact.max()]) <= 0.02
    assert np.max(err[exact > 0.01 * exact.max()]) <= 0.06
    assert res.moments[-1, 0] == pytest.approx(1.0 / (1.0 + tau / 2), rel=1e-5)
    assert abs(res.mass_defect[-1]) < 1e-8 and res.truncation_loss[-1] < 1e-6


def test_agrees_with_discrete_solver_on_the_gyration_kernel() -> None:
    n0 = 1.6126e11
    t = [0.0, 1e-3, 2e-3]
    dis = solve_pbe(gyration(*np.meshgrid(np.arange(1.0, 401), np.arange(1.0, 401))), n0, t)
    x = hybrid_grid(400, ratio=2**0.125, discrete_up_to=24)
    sec = solve_sectional(gyration, x, t, n0=n0, scheme="fixed-pivot")
    # at the integer pivots the distributions agree; beyond, compare per unit log size
    np.testing.assert_allclose(sec.number[:, :24] / n0, dis.n[:, :24] / n0, rtol=0, atol=2e-4)
    a = np.arange(1.0, 401)
    ref = np.interp(np.log(x[24:]), np.log(a), a * dis.n[-1])
    got = sec.per_log_size()[-1, 24:]
    big = ref > 1e-4 * n0
    assert np.max(np.abs(got[big] / ref[big] - 1.0)) <= 0.1


def test_cell_average_agrees_with_discrete_solver_in_bins_of_integers() -> None:
    # a cell of the geometric part holds several integer sizes, so compare what is well
    # defined: the primaries in bins whose edges fall between integers. On this steep tail
    # (homogeneity 1.8), in the last bin: ratio 2^(1/8) three-moment (the default) 4.2 %,
    # two-pivot cell-average 23 %, fixed pivot 80 %; 2^(1/16): 0.4 %, 3.7 %, 21 %
    n0 = 1.6126e11
    t = [0.0, 1e-3, 2e-3]
    dis = solve_pbe(gyration(*np.meshgrid(np.arange(1.0, 401), np.arange(1.0, 401))), n0, t)
    x = hybrid_grid(400, ratio=2 ** (1 / 16), discrete_up_to=24)
    sec = solve_sectional(gyration, x, t, n0=n0)
    np.testing.assert_allclose(sec.number[:, :24] / n0, dis.n[:, :24] / n0, rtol=0, atol=2e-4)
    bins = np.array([24.5, 40.5, 60.5, 100.5, 150.5, 250.5])
    a = np.arange(1.0, 401)
    ref = np.array([np.sum((a * dis.n[-1])[(a > lo) & (a < hi)]) for lo, hi in pairwise(bins)])
    got = sec.bin_mass(bins)[-1]
    assert np.max(np.abs(got / ref - 1.0)) <= 0.01


def test_outputs_on_any_grid_and_discretisation() -> None:
    x = geometric_grid(1e3, 60)
    n = discretize_density(lambda v: np.exp(-v / 10.0) / 10.0, x, v_max=1e4)
    # the mass of the exponential is conserved (the part below x_0 = 1 is lumped into x_0
    # by mass), its number above x_0 too
    assert n @ x == pytest.approx(10.0, rel=1e-6)
    below_mass = 10.0 - 11.0 * np.exp(-0.1)  # ∫_0^1 v e^{−v/10}/10 dv
    assert n.sum() == pytest.approx(np.exp(-0.1) + below_mass, rel=1e-6)
    res = solve_sectional(constant, x, [0.0, 1.0], n_init=n)
    d = res.per_log_size(x)
    np.testing.assert_allclose(d, res.per_log_size(), rtol=1e-12)
    out = res.per_log_size([0.5, 3.0, 5e3])
    assert out.shape == (2, 3) and out[0, 0] == 0.0 and out[0, 2] == 0.0 and out[0, 1] > 0
    e = cell_edges(x)
    assert e.size == x.size + 1 and np.all(np.diff(e) > 0)


def test_bad_input_is_named() -> None:
    with pytest.raises(ValueError, match="strictly increasing"):
        solve_sectional(constant, [1.0, 3.0, 2.0], [0.0, 1.0], n0=1.0)
    with pytest.raises(ValueError, match="pivot at size 1"):
        solve_sectional(constant, [2.0, 3.0], [0.0, 1.0], n0=1.0)
    with pytest.raises(ValueError, match="exactly one"):
        solve_sectional(constant, [1.0, 2.0], [0.0, 1.0], n0=1.0, n_init=[1.0, 0.0])
    with pytest.raises(ValueError, match="non-negative"):
        solve_sectional(lambda u, v: -u - v, [1.0, 2.0], [0.0, 1.0], n0=1.0)
    with pytest.raises(ValueError, match="t_end"):
        solve_sectional(constant, [1.0, 2.0], [0.0], n0=1.0)
    with pytest.raises(ValueError, match="ratio"):
        hybrid_grid(100.0, ratio=0.9)


@pytest.mark.numba
def test_fixed_pivot_compiled_rhs_equals_its_numpy_reference() -> None:
    from smolagg.pbe.sections import FixedPivotSystem

    rng = np.random.default_rng(7)
    x = hybrid_grid(1e4, 2**0.5, 8)
    m = x.size
    a = rng.uniform(0.5, 2.0, (m, m))
    start = np.zeros(m)
    start[0] = 1.0
    system = FixedPivotSystem(a + a.T, x, start)
    for _ in range(3):
        y = np.r_[rng.uniform(0.0, 1.0, m) * np.exp(-x / 50.0), 0.3]
        fast, slow = np.empty(m + 1), np.empty(m + 1)
        system.rhs(y, fast)
        system.rhs_reference(y, slow)
        np.testing.assert_allclose(fast, slow, rtol=1e-12, atol=1e-14 * np.abs(slow).max())
        # mass: what the cells lose, the flux past the grid gains
        assert x @ fast[:m] + fast[m] == pytest.approx(0.0, abs=1e-12 * np.abs(slow).max() * x[-1])
