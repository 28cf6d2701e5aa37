"""The cell-average sectional schemes (two-pivot and three-moment sharing): compiled kernels,
Jacobians, Golovin convergence, bins."""

import numpy as np
import pytest

from smolagg.pbe import numba_kernels as kern
from smolagg.pbe.analytic import golovin_solution
from smolagg.pbe.grids import geometric_grid, integrate_density
from smolagg.pbe.sectional import (
    CellAverageSystem,
    ThreeMomentSystem,
    low_rank_factors,
    solve_sectional,
)

RNG = np.random.default_rng(11)


def additive(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u + v


def ballistic(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A kernel of full rank: (u^⅓ + v^⅓)² |u^⅓ − v^⅓| + small constant."""
    a, b = np.cbrt(u), np.cbrt(v)
    return (a + b) ** 2 * np.abs(a - b) + 1e-3


def _system(kernel, m: int = 120, cls=CellAverageSystem) -> tuple[CellAverageSystem, np.ndarray]:
    x = geometric_grid(1e6, m, x_min=1e-2)
    sys_ = cls(kernel(x[:, None], x[None, :]), x, np.exp(-x) * x)
    u = RNG.random(m) * np.exp(-x / 1e3)
    return sys_, u


@pytest.mark.numba
@pytest.mark.parametrize("kernel", [additive, ballistic])
def test_births_match_the_full_pair_table(kernel) -> None:
    sys_, u = _system(kernel)
    assert (sys_._factors is not None) == (kernel is additive)  # rank 2 is used, full is not
    prod = u[sys_._pair_j] * u[sys_._pair_k]
    b_ref = np.bincount(sys_._cell, weights=sys_._rate_b * prod, minlength=u.size)
    v_ref = np.bincount(sys_._cell, weights=sys_._rate_v * prod, minlength=u.size)
    b, v = sys_.births(u)
    np.testing.assert_allclose(b, b_ref, rtol=1e-11, atol=1e-14 * b_ref.max())
    np.testing.assert_allclose(v, v_ref, rtol=1e-11, atol=1e-14 * v_ref.max())
    # most pairs are summed as prefix sums, only the near ones are listed
    assert sys_._near[0].size < 0.5 * sys_._cell.size


@pytest.mark.numba
def test_compiled_sharing_and_prefix_sums_match_their_references() -> None:
    sys_, u = _system(additive)
    y, out = np.r_[u, 0.0], np.empty(u.size + 1)
    sys_.rhs(y, out)
    ref = sys_.shared_births(u) - u * (sys_.scaled_kernel @ u)
    np.testing.assert_allclose(out[:-1], ref, rtol=1e-10, atol=1e-13 * np.abs(ref).max())
    lam, phi = low_rank_factors(sys_.scaled_kernel)
    w = RNG.random(u.size)
    got = np.empty(u.size)
    kern.prefix_factor_sums(w, lam, phi, sys_._far_last, got)
    np.testing.assert_allclose(got, sys_._far_kernel @ w, rtol=1e-10)


def test_rhs_keeps_number_and_mass_of_every_collision_inside_the_grid() -> None:
    sys_, u = _system(ballistic)
    u[-20:] = 0.0  # no pair reaches past the grid
    out = np.empty(u.size + 1)
    sys_.rhs(np.r_[u, 0.0], out)
    b, _ = sys_.births(u)
    loss = u * (sys_.scaled_kernel @ u)
    # number: births minus deaths; mass: zero up to the pairs that leave (none here)
    assert out[:-1].sum() == pytest.approx(b.sum() - loss.sum(), rel=1e-12)
    assert abs(sys_.pivots @ out[:-1]) <= 1e-12 * (sys_.pivots @ loss)
    assert out[-1] == pytest.approx(0.0, abs=1e-12 * (sys_.pivots @ loss))


@pytest.mark.numba
@pytest.mark.parametrize("kernel", [additive, ballistic])
def test_three_moment_births_match_the_pair_table(kernel) -> None:
    sys_, u = _system(kernel, cls=ThreeMomentSystem)
    prod = u[sys_._pair_j] * u[sys_._pair_k]
    offset = sys_.pivots[sys_._pair_j] + sys_.pivots[sys_._pair_k] - sys_.pivots[sys_._cell]
    got = sys_.birth_moments(u)
    for q in range(3):
        ref = np.bincount(
            sys_._cell, weights=sys_._rate_b * offset**q * prod, minlength=u.size
        )  # moment q of the births about the pivot of their cell
        np.testing.assert_allclose(got[q], ref, rtol=1e-10, atol=1e-13 * np.abs(ref).max())


@pytest.mark.numba
@pytest.mark.parametrize("kernel", [additive, ballistic])
def test_compiled_three_moment_share_matches_its_reference(kernel) -> None:
    sys_, u = _system(kernel, cls=ThreeMomentSystem)
    u[70:] = 0.0  # an empty region: the limiter is active at its edge
    u[::7] *= 1e-6  # and nearly empty cells inside
    out = np.empty(u.size + 1)
    sys_.rhs(np.r_[u, 0.0], out)
    mom = sys_.birth_moments(u)
    ref = sys_._shared(sys_.share_coefficients(mom, u), mom) - u * sys_.kernel_times(u)
    np.testing.assert_allclose(out[:-1], ref, rtol=1e-10, atol=1e-13 * np.abs(ref).max())
    assert np.all(out[:-1][u == 0.0] >= -1e-13 * np.abs(ref).max())  # no push below zero


@pytest.mark.parametrize("kernel", [additive, ballistic])
def test_three_moment_sharing_keeps_number_mass_and_second_moment(kernel) -> None:
    sys_, u = _system(kernel, cls=ThreeMomentSystem)
    u[-20:] = 0.0  # no pair reaches past the grid or into the last cell
    u[0] = 0.0  # nor into the first
    mom = sys_.birth_moments(u)
    x = sys_.pivots
    raw = [
        np.sum(mom[0]),
        np.sum(mom[1] + x * mom[0]),
        np.sum(mom[2] + 2 * x * mom[1] + x**2 * mom[0]),
    ]
    three = sys_._shared(sys_._three, mom)  # the unlimited three-pivot share
    for q, total in enumerate(raw):
        assert np.sum(three * x**q) == pytest.approx(total, rel=1e-9)
    # the limited share (empty neighbours here) keeps number and mass, and no weight it puts
    # on an empty cell is negative
    limited = sys_._shared(sys_.share_coefficients(mom, u), mom)
    for q, total in enumerate(raw[:2]):
        assert np.sum(limited * x**q) == pytest.approx(total, rel=1e-9)
    assert np.all(limited[u == 0.0] >= -1e-15 * np.abs(limited).max())
    assert np.any(three[u == 0.0] < 0.0)


@pytest.mark.parametrize("cls", [CellAverageSystem, ThreeMomentSystem])
@pytest.mark.parametrize("kernel", [additive, ballistic])
def test_jacobian_is_the_derivative_of_the_rhs(kernel, cls) -> None:
    sys_, _ = _system(kernel, m=40, cls=cls)
    sys_.LIMIT = 1e-12  # the limiter (held in the Jacobian) off: θ = 1 − O(1e-12)
    u = 0.1 + np.random.default_rng(3).random(40)  # every cell occupied, no branch switch
    y = np.r_[u, 0.0]
    jac = np.empty((y.size, y.size))
    sys_.jacobian(y, jac)
    eps = np.full(y.size, 1e-6)
    fd = np.empty_like(jac)
    for c in range(y.size):
        e = np.zeros(y.size)
        e[c] = eps[c]
        fp, fm = np.empty(y.size), np.empty(y.size)
        sys_.rhs(y + e, fp)
        sys_.rhs(y - e, fm)
        fd[:, c] = (fp - fm) / (2 * eps[c])
    # piecewise quadratic: central differences are exact up to rounding on one branch; the
    # lost-mass row −Σ x_i du_i cancels to round-off, so it is checked as that sum
    np.testing.assert_allclose(jac[:-1], fd[:-1], rtol=1e-6, atol=1e-8 * np.max(np.abs(jac)))
    np.testing.assert_allclose(jac[-1, :-1], -(sys_.pivots @ jac[:-1, :-1]), rtol=1e-12)


TAU = 5.0  # b N0 X0 t: the mean mass grows e^5 ≈ 150x
BINS = np.geomspace(1e-3, 1e7, 68)  # 20 bins per decade of radius


def _golovin_error(res) -> float:
    """Relative L2 error of dM/d ln R over the bins that hold the distribution."""
    exact = integrate_density(lambda v: golovin_solution(v, TAU), BINS, power=1)
    exact /= np.diff(np.log(BINS)) / 3.0
    got = res.mass_per_log_radius(BINS)[-1]
    hold = exact > 1e-6 * exact.max()
    return float(np.sqrt(np.sum((got - exact)[hold] ** 2) / np.sum(exact[hold] ** 2)))


def test_golovin_second_order_and_far_better_than_fixed_pivot() -> None:
    errs = {}
    for scheme, m in (
        ("three-moment", 75),
        ("three-moment", 150),
        ("cell-average", 150),
        ("cell-average", 300),
        ("fixed-pivot", 150),
    ):
        x = geometric_grid(1e7, m, x_min=1e-3)
        res = solve_sectional(
            additive, x, [0.0, TAU], density=lambda v: np.exp(-v), scheme=scheme,
            rtol=1e-5, atol=1e-9,
        )  # fmt: skip
        assert res.success and res.scheme == scheme
        errs[scheme, m] = _golovin_error(res)
    # measured: three-moment 8.6e-3 (75 cells) and 1.0e-3 (150); cell-average 4.1e-2 and
    # 8.1e-3 (order 2.3); fixed pivot 0.124
    assert errs["three-moment", 150] <= 1.5e-3
    assert np.log2(errs["three-moment", 75] / errs["three-moment", 150]) >= 2.0
    assert errs["cell-average", 150] >= 10 * errs["three-moment", 150]
    assert errs["cell-average", 300] <= 1e-2
    assert np.log2(errs["cell-average", 150] / errs["cell-average", 300]) >= 2.0
    assert errs["fixed-pivot", 150] >= 2.5 * errs["cell-average", 150]


def test_bins_of_any_edges_integrate_the_solution() -> None:
    x = geometric_grid(1e5, 90, x_min=1e-2)
    res = solve_sectional(additive, x, [0.0, 1.0], density=lambda v: np.exp(-v))
    e = res.edges
    # bins on cell edges reproduce the cells' sums exactly
    np.testing.assert_allclose(
        res.bin_number(e[::3])[-1],
        np.add.reduceat(res.n[-1], np.arange(0, 90, 3)),
        rtol=1e-12,
        atol=1e-15 * res.M0[-1],  # differences of the cumulative sum
    )
    # any bins covering the grid hold all the number and mass, none negative
    bins = np.geomspace(e[0] / 2, e[-1] * 2, 17)
    num, mass = res.bin_number(bins), res.bin_mass(bins)
    assert np.all(num >= 0) and np.all(mass >= 0)
    np.testing.assert_allclose(num.sum(axis=1), res.M0, rtol=1e-12)
    np.testing.assert_allclose(mass.sum(axis=1), res.M1, rtol=1e-12)
    # against the exact Golovin mass in wide bins
    wide = np.geomspace(0.1, 1e3, 9)
    exact = integrate_density(lambda v: golovin_solution(v, 1.0), wide, power=1)
    big = exact > 0.01 * exact.sum()  # 90 cells on 7 decades: the far tail is not resolved
    np.testing.assert_allclose(res.bin_mass(wide)[-1][big], exact[big], rtol=0.02)
    with pytest.raises(ValueError, match="bin_edges"):
        res.bin_mass([1.0, 0.5])


def test_bad_scheme_and_grid_are_named() -> None:
    x = geometric_grid(1e3, 20)
    with pytest.raises(ValueError, match="scheme"):
        solve_sectional(additive, x, [0.0, 1.0], n0=1.0, scheme="moving-pivot")
    with pytest.raises(ValueError, match="edges"):
        solve_sectional(additive, x, [0.0, 1.0], n0=1.0, edges=np.geomspace(1, 1e3, 5))
    with pytest.raises(ValueError, match="pivots or edges"):
        solve_sectional(additive, None, [0.0, 1.0], n0=1.0)
