"""Sectional population balances: seed Eq. (11) on a coarse grid of sizes.

Agglomerates are counted per cell [e_i, e_{i+1}) and represented at its pivot x_i (sizes in
primaries, need not be integers; geometric grids fit 10⁶–10⁹ primaries in 100–300 cells,
:mod:`smolagg.pbe.grids`). A collision of pivots j ≤ k forms v = x_j + x_k at the rate
(1 − ½δ_jk) Γ(x_j, x_k) N_j N_k; each agglomerate dies at the rate N_i Σ_k Γ(x_i, x_k) N_k.
The schemes differ in where a product that falls between pivots goes:

``"cell-average"`` (default; Kumar et al. 2006, Chem. Eng. Sci. 61, 3327)
    the products born in cell c are first summed — number B_c and primaries V_c — and their
    average size v̄_c = V_c/B_c is then shared between x_c and the neighbouring pivot on v̄'s
    side so that number and mass are kept: for v̄_c ≥ x_c the pivot c gets
    (x_{c+1} B_c − V_c)/(x_{c+1} − x_c) and c + 1 gets (V_c − x_c B_c)/(x_{c+1} − x_c), for
    v̄_c < x_c likewise with c − 1. Sharing the cell's average, not each product, removes the
    fixed-pivot method's systematic over-prediction of the large tail on geometric grids:
    second order in the cell width. The right-hand side is piecewise quadratic in N (the
    branch flips where v̄_c crosses x_c, continuously) and its Jacobian is analytic.
``"fixed-pivot"`` (Kumar & Ramkrishna 1996)
    every product is shared between the two pivots around v, η_i = (x_{i+1} − v)/(x_{i+1} −
    x_i) to x_i and 1 − η_i to x_{i+1}. First order on geometric grids (the tail is
    over-predicted), exact Eq. (11) on the pivots 1, 2, …, N.

Both keep number and mass of every collision inside the grid. Products beyond the grid (past
the last pivot for fixed-pivot, past the last edge for cell-average) leave; their primaries
are integrated as the last state (``drop`` truncation, as :mod:`smolagg.pbe.discrete`). With
the pivots 1, 2, …, N (cells A ± ½) both schemes are Eq. (11) itself. The sums run over
precomputed pair → cell maps (``np.bincount``), O(M²) per evaluation.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from smolagg._checks import choice, positive
from smolagg.pbe import numba_kernels as kern
from smolagg.pbe.grids import (
    cell_edges,
    check_edges,
    check_grid,
    discretize_density,
    midpoints,
)
from smolagg.pbe.result import PBEResult
from smolagg.pbe.solvers import (
    DEFAULT_ATOL,
    DEFAULT_MAX_STEPS,
    DEFAULT_RTOL,
    check_solver_options,
    integrate,
)
from smolagg.pbe.system import ScaledSystem, check_output_times

__all__ = [
    "SCHEMES",
    "CellAverageSystem",
    "FixedPivotSystem",
    "SectionalSystem",
    "solve_sectional",
]

KernelFunction = Callable[[np.ndarray, np.ndarray], np.ndarray]
SCHEMES: tuple[str, ...] = ("cell-average", "fixed-pivot")


class SectionalSystem(ScaledSystem):
    """What both schemes share: the kernel on the pivots, the pairs, the loss term, the
    scaling of :mod:`smolagg.pbe.system`, per-state tolerances and the dense Jacobian's uses.

    Parameters
    ----------
    kernel : Γ(x_i, x_j) [m³/s] on the pivots, symmetric, non-negative (M, M)
    pivots : x_i [primaries], increasing (M,)
    n_init : N_i(0) [1/m³] (M,)
    edges : cell boundaries [primaries] (M + 1,), e_i ≤ x_i < e_{i+1}; default
        :func:`~smolagg.pbe.grids.cell_edges` (geometric means between pivots)
    """

    dense_jacobian = True
    scheme: str = ""

    def __init__(
        self, kernel: np.ndarray, pivots: object, n_init: object, edges: object = None
    ) -> None:
        x = check_grid(pivots)
        m = x.size
        e = cell_edges(x) if edges is None else check_edges(edges)
        if e.size != m + 1 or np.any(x < e[:-1]) or np.any(x >= e[1:]):
            raise ValueError("edges must have one more entry than pivots, e_i <= x_i < e_{i+1}")
        k = np.asarray(kernel, dtype=float)
        if k.shape != (m, m) or not np.all(np.isfinite(k)) or np.any(k < 0):
            raise ValueError("kernel must give finite, non-negative values (M, M) on the pivots")
        if np.max(np.abs(k - k.T)) > 1e-12 * max(k.max(), 1e-300):
            raise ValueError("kernel must be symmetric, Γ(u, v) = Γ(v, u)")
        start = np.asarray(n_init, dtype=float)
        if start.shape != (m,) or not np.all(np.isfinite(start)) or np.any(start < 0):
            raise ValueError(f"n_init must be finite, >= 0, with shape ({m},) [1/m^3]")
        if not np.any(start > 0):
            raise ValueError("n_init must not be all zero")
        p = start / start.sum()
        self.kernel, self.pivots, self.edges = k, x, e
        self._set_scaling(x, start, p @ k @ p, k.max())
        self.scaled_kernel = k / self.rate_scale
        jj, kk = np.triu_indices(m)
        self._j, self._k = jj, kk
        self._pair_size = x[jj] + x[kk]
        self._pair_rate = np.where(jj == kk, 0.5, 1.0) * self.scaled_kernel[jj, kk]

    @property
    def rate_spread(self) -> float:
        """Γ(x_{M−1}, x_0)/Γ(x_0, x_0)."""
        k = self.kernel
        return float(k[-1, 0] / k[0, 0]) if k[0, 0] != 0 else np.inf

    @property
    def loss_phrase(self) -> str:
        """Where the primaries past the grid go."""
        return f"lost past the grid's end (x = {self.edges[-1]:.4g} primaries)"

    def absolute_tolerance(self, atol: float) -> np.ndarray:
        """``atol`` on the mass x_i u_i each cell carries (atol/max(x_i, 1) on u_i) and on the
        lost mass."""
        return np.r_[atol / np.maximum(self.pivots, 1.0), atol]

    def _scatter(self, cells: np.ndarray, weights: np.ndarray, u: np.ndarray) -> np.ndarray:
        """(M, M) matrix ∂/∂u of Σ_pairs weights u_j u_k scattered to ``cells``."""
        m = self.size_count
        j, k = self._pair_j, self._pair_k
        idx = np.concatenate((cells * m + j, cells * m + k))
        vals = np.concatenate((weights * u[k], weights * u[j]))
        return np.bincount(idx, weights=vals, minlength=m * m).reshape(m, m)

    def kernel_times(self, w: np.ndarray) -> np.ndarray:
        """Σ_k Γ(x_i, x_k) w_k / Γ_s."""
        return self.scaled_kernel @ w

    def _finish(self, du: np.ndarray, u: np.ndarray, out: np.ndarray) -> None:
        m = self.size_count
        du -= u * self.kernel_times(u)
        out[:m] = du
        out[m] = -float(self.pivots @ du)

    def _finish_jacobian(self, block: np.ndarray, u: np.ndarray, out: np.ndarray) -> None:
        m = self.size_count
        k = self.scaled_kernel
        block -= u[:, None] * k
        block[np.diag_indices(m)] -= k @ u
        out[:m, :m] = block
        out[:m, m] = 0.0
        out[m, :m] = -(self.pivots @ block)
        out[m, m] = 0.0

    def jvp(self, y: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
        """J(y) v into ``out`` (through the dense Jacobian; M is small)."""
        jac = np.empty((self.n_states, self.n_states))
        self.jacobian(y, jac)
        out[:] = jac @ v

    def jacobian_diagonal(self, y: np.ndarray) -> np.ndarray:
        """diag J(y)."""
        jac = np.empty((self.n_states, self.n_states))
        self.jacobian(y, jac)
        return np.diag(jac).copy()


class FixedPivotSystem(SectionalSystem):
    """The fixed-pivot scheme (module docstring)."""

    scheme = "fixed-pivot"

    @property
    def loss_phrase(self) -> str:
        """Where the primaries past the last pivot go."""
        return f"lost past the last pivot x = {self.pivots[-1]:.4g}"

    def __init__(
        self, kernel: np.ndarray, pivots: object, n_init: object, edges: object = None
    ) -> None:
        super().__init__(kernel, pivots, n_init, edges)
        x, m, v = self.pivots, self.size_count, self._pair_size
        i = np.searchsorted(x, v, side="right") - 1  # x_i <= v < x_{i+1}
        inside = (i < m - 1) | (v == x[-1])
        lo = np.minimum(i, m - 2)
        eta = np.where(i < m - 1, (x[lo + 1] - v) / (x[lo + 1] - x[lo]), 1.0)
        c = self._pair_rate
        # entries (target, weight, j, k): η to pivot i, 1 − η to i + 1 (pairs inside the grid)
        tgt = np.concatenate((i[inside], i[inside] + 1))
        wgt = np.concatenate((eta[inside] * c[inside], (1.0 - eta[inside]) * c[inside]))
        pj = np.concatenate((self._j[inside], self._j[inside]))
        pk = np.concatenate((self._k[inside], self._k[inside]))
        keep = (wgt != 0.0) & (tgt < m)
        self._tgt, self._w = tgt[keep], wgt[keep]
        self._pair_j, self._pair_k = pj[keep], pk[keep]

    def gain(self, u: np.ndarray) -> np.ndarray:
        """Fixed-pivot birth term (scaled)."""
        w = self._w * u[self._pair_j] * u[self._pair_k]
        return np.bincount(self._tgt, weights=w, minlength=self.size_count)

    def rhs(self, y: np.ndarray, out: np.ndarray) -> None:
        """dy/ds into ``out``."""
        u = y[: self.size_count]
        self._finish(self.gain(u), u, out)

    def jacobian(self, y: np.ndarray, out: np.ndarray) -> None:
        """Analytic dense Jacobian into ``out`` ((M + 1) × (M + 1))."""
        u = np.asarray(y[: self.size_count])
        self._finish_jacobian(self._scatter(self._tgt, self._w, u), u, out)


class CellAverageSystem(SectionalSystem):
    """The cell-average scheme (module docstring)."""

    scheme = "cell-average"

    def __init__(
        self, kernel: np.ndarray, pivots: object, n_init: object, edges: object = None
    ) -> None:
        super().__init__(kernel, pivots, n_init, edges)
        x, e, m, v = self.pivots, self.edges, self.size_count, self._pair_size
        cell = np.searchsorted(e, v, side="right") - 1  # e_c <= v < e_{c+1}
        inside = cell < m
        self._cell = cell[inside]
        self._pair_j, self._pair_k = self._j[inside], self._k[inside]
        self._rate_b = self._pair_rate[inside]
        self._rate_v = self._rate_b * v[inside]
        # sharing coefficients of (B_c, V_c), for v̄_c ≥ x_c ("up", with c + 1) and v̄_c < x_c
        # ("down", with c − 1); at the ends the mass is kept at x_c
        up_w = np.r_[1.0 / np.diff(x), 0.0]  # 1/(x_{c+1} − x_c)
        dn_w = np.r_[0.0, 1.0 / np.diff(x)]  # 1/(x_c − x_{c−1})
        x_next, x_prev = np.r_[x[1:], 0.0], np.r_[0.0, x[:-1]]
        self._up = {
            "self_b": x_next * up_w,
            "self_v": np.where(up_w > 0, -up_w, 1.0 / x),
            "nb_b": -x * up_w,
            "nb_v": up_w,
            "nb": np.minimum(np.arange(m) + 1, m - 1),
        }
        self._down = {
            "self_b": -x_prev * dn_w,
            "self_v": np.where(dn_w > 0, dn_w, 1.0 / x),
            "nb_b": x * dn_w,
            "nb_v": -dn_w,
            "nb": np.maximum(np.arange(m) - 1, 0),
        }
        self._split_pairs()

    def _split_pairs(self) -> None:
        # A pair j < k whose product stays in the larger partner's cell (x_j + x_k < e_{k+1};
        # on a geometric grid all but ~ln(1/h)/h neighbours of k) adds u_k Γ(x_k, x_j) u_j to
        # B_k: per row a sum over the prefix j <= J(k), a masked matrix-vector product, or
        # O(M R) prefix sums of the factors of a rank-R kernel. The other pairs go through the
        # pair table, so an evaluation costs O(M ln(1/h)/h + M R) instead of O(M²).
        m = self.size_count
        jj, kk = self._pair_j, self._pair_k
        far = (self._cell == kk) & (jj < kk)
        near = ~far
        self._near = (self._cell[near], jj[near], kk[near], self._rate_b[near], self._rate_v[near])
        self._far_last = np.bincount(kk[far], minlength=m) - 1  # J(k), −1: none
        if np.any(np.diff(self._far_last) < 0):  # the prefix sums need J(k) non-decreasing
            raise ValueError("edges and pivots must both increase")
        mask = np.arange(m)[None, :] <= self._far_last[:, None]
        self._far_kernel = np.where(mask, self.scaled_kernel, 0.0)
        self._factors = low_rank_factors(self.scaled_kernel)

    def kernel_times(self, w: np.ndarray) -> np.ndarray:
        """Σ_k Γ(x_i, x_k) w_k / Γ_s (by the factors when the kernel has low rank)."""
        if self._factors is None:
            return self.scaled_kernel @ w
        lam, phi = self._factors
        return phi @ (lam * (w @ phi))

    def _far_sums(self, w: np.ndarray) -> np.ndarray:
        """Σ_{j <= J(k)} Γ(x_k, x_j) w_j / Γ_s for every k."""
        if self._factors is None:
            return self._far_kernel @ w
        out = np.empty(self.size_count)
        lam, phi = self._factors
        kern.prefix_factor_sums(w, lam, phi, self._far_last, out)
        return out

    def births(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Number B_c and primaries V_c born per cell (scaled)."""
        u = np.ascontiguousarray(u)
        far_u = self._far_sums(u)
        far_xu = self._far_sums(self.pivots * u)
        b = u * far_u
        v = u * (far_xu + self.pivots * far_u)
        kern.near_pair_births(u, *self._near, b, v)
        return b, v

    def _coefficients(self, b: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
        up = v >= self.pivots * b
        return {key: np.where(up, self._up[key], self._down[key]) for key in self._up}

    def shared_births(self, u: np.ndarray) -> np.ndarray:
        """The births shared between the pivots (numpy reference of the compiled kernel)."""
        m = self.size_count
        b, v = self.births(u)
        c = self._coefficients(b, v)
        du = c["self_b"] * b + c["self_v"] * v
        du += np.bincount(c["nb"], weights=c["nb_b"] * b + c["nb_v"] * v, minlength=m)
        return du

    def rhs(self, y: np.ndarray, out: np.ndarray) -> None:
        """dy/ds into ``out``."""
        u = y[: self.size_count]
        b, v = self.births(u)
        du = np.zeros(self.size_count)
        kern.cell_average_share(b, v, self.pivots, du)
        self._finish(du, u, out)

    def jacobian(self, y: np.ndarray, out: np.ndarray) -> None:
        """Analytic dense Jacobian into ``out`` ((M + 1) × (M + 1)) on the current branches."""
        m = self.size_count
        u = np.asarray(y[:m])
        c = self._coefficients(*self.births(u))
        db = self._scatter(self._cell, self._rate_b, u)
        dv = self._scatter(self._cell, self._rate_v, u)
        block = c["self_b"][:, None] * db + c["self_v"][:, None] * dv
        to_nb = c["nb_b"][:, None] * db + c["nb_v"][:, None] * dv
        np.add.at(block, c["nb"], to_nb)
        self._finish_jacobian(block, u, out)


def low_rank_factors(
    kernel: np.ndarray, max_rank: int = 12, tol: float = 1e-12
) -> tuple[np.ndarray, np.ndarray] | None:
    """(λ, Φ) with kernel ≈ Φ diag(λ) Φᵀ of rank R <= ``max_rank`` to the relative accuracy
    ``tol`` on every positive entry, or None. The eigen-decomposition is taken of the kernel
    scaled by its diagonal, Γ(i, j)/√(Γ(i, i) Γ(j, j)), which keeps the factors of kernels
    spanning many decades (such as u + v on 10 decades of sizes) accurate."""
    diag = np.diag(kernel)
    if np.any(diag <= 0):
        return None
    d = np.sqrt(diag)
    lam, vec = np.linalg.eigh(kernel / np.outer(d, d))
    keep = np.abs(lam) > tol * np.max(np.abs(lam))
    if np.count_nonzero(keep) > max_rank:
        return None
    lam, phi = lam[keep], vec[:, keep] * d[:, None]
    approx = (phi * lam) @ phi.T
    pos = kernel > 0
    if np.max(np.abs(approx[pos] - kernel[pos]) / kernel[pos]) > 1e3 * tol:
        return None
    return lam, phi


SYSTEMS: dict[str, type[SectionalSystem]] = {
    "cell-average": CellAverageSystem,
    "fixed-pivot": FixedPivotSystem,
}


def solve_sectional(
    kernel: KernelFunction,
    pivots: object,
    t_eval: object,
    *,
    edges: object = None,
    scheme: str = "cell-average",
    n0: float | None = None,
    n_init: object = None,
    density: Callable[[np.ndarray], np.ndarray] | None = None,
    method: str = "cvode",
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    max_steps: int = DEFAULT_MAX_STEPS,
    max_order: int | None = None,
) -> PBEResult:
    """Integrate a sectional scheme of Eq. (11).

    Parameters
    ----------
    kernel : Γ(u, v) [m³/s], a callable on (broadcast) arrays of sizes [primaries]
    pivots : increasing sizes [primaries] (:func:`~smolagg.pbe.grids.geometric_grid`,
        :func:`~smolagg.pbe.grids.hybrid_grid`), or None with ``edges`` (pivots at the
        cells' centres)
    t_eval : output times [s]
    edges : cell boundaries [primaries] (default: geometric means between the pivots)
    scheme : ``"cell-average"`` (second order, default) or ``"fixed-pivot"``
    n0 : monodisperse start, n0 [1/m³] of primaries placed at a pivot x = 1 (must exist)
    n_init : or N_i(0) [1/m³] per cell
    density : or a continuous f(v) [1/(m³ · primary)], placed by
        :func:`~smolagg.pbe.grids.discretize_density` (number and mass kept)
    method, rtol, atol, max_steps, max_order : as in :func:`smolagg.pbe.discrete.solve_pbe`

    Returns
    -------
    PBEResult
        ``n`` per cell, ``sizes`` the pivots, ``edges`` the cells; distributions on any bins
        with :meth:`~smolagg.pbe.result.PBEResult.bin_number`, ``bin_mass`` and
        ``mass_per_log_radius``.
    """
    choice("scheme", scheme, SCHEMES)
    if pivots is None:
        if edges is None:
            raise ValueError("give pivots or edges")
        x = midpoints(edges)
    else:
        x = check_grid(pivots)
    t = check_output_times(t_eval)
    rtol, atol = check_solver_options(method, rtol, atol, max_steps, max_order)
    given = [a is not None for a in (n0, n_init, density)]
    if sum(given) != 1:
        raise ValueError("give exactly one of n0, n_init, density")
    if n0 is not None:
        x0 = positive("n0", n0, "1/m^3")
        hit = np.flatnonzero(np.isclose(x, 1.0, rtol=1e-12, atol=0))
        if hit.size != 1:
            raise ValueError("a monodisperse start (n0) needs a pivot at size 1")
        start = np.zeros(x.size)
        start[hit[0]] = x0
    elif n_init is not None:
        start = np.asarray(n_init, dtype=float)
    else:
        start = discretize_density(density, x)  # type: ignore[arg-type]
    t0 = time.perf_counter()
    kmat = np.asarray(kernel(x[:, None], x[None, :]), dtype=float)
    kmat = np.broadcast_to(kmat, (x.size, x.size)).copy()
    system = SYSTEMS[scheme](kmat, x, start, edges)
    setup = time.perf_counter() - t0
    return integrate(
        system,
        t,
        method,
        rtol,
        atol,
        max_steps,
        max_order=max_order,
        scheme=scheme,
        edges=system.edges.copy(),
        setup_time=setup,
    )
