"""The cell-average schemes: two-pivot (Kumar et al. 2006) and three-moment sharing of each
cell's births (described in :mod:`smolagg.pbe.sectional`)."""

from __future__ import annotations

import numpy as np

from smolagg.pbe import numba_kernels as kern
from smolagg.pbe.sections import SectionalSystem

__all__ = ["CellAverageSystem", "ThreeMomentSystem", "low_rank_factors"]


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
        self._offset = v[inside] - x[self._cell]  # product size − the pivot of its cell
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
        self._near_mask = near
        self._near = (self._cell[near], jj[near], kk[near])
        self._near_rates = np.stack((self._rate_b[near], self._rate_v[near]))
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
        out = np.stack((u * far_u, u * (far_xu + self.pivots * far_u)))
        kern.near_pair_births(u, *self._near, self._near_rates, out)
        return out[0], out[1]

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


class ThreeMomentSystem(CellAverageSystem):
    """The three-moment cell-average scheme (module docstring)."""

    scheme = "three-moment"

    def _split_pairs(self) -> None:
        # the last step of the set-up: the pair tables, then the three-pivot weights
        super()._split_pairs()
        off, rate = self._offset, self._rate_b
        self._rate_m = np.stack((rate, rate * off, rate * off * off))  # q-th moment about x_c
        self._near_moment_rates = np.ascontiguousarray(self._rate_m[:, self._near_mask])
        x = self.pivots
        d_lo = np.r_[np.nan, x[:-1] - x[1:]]  # x_{c−1} − x_c < 0
        d_hi = np.r_[x[1:] - x[:-1], np.nan]  # x_{c+1} − x_c > 0
        m = x.size
        share = np.zeros((3, 3, m))  # (to c − 1, c, c + 1) × (moment 0, 1, 2) per cell
        inner = slice(1, m - 1)
        lo, hi = d_lo[inner], d_hi[inner]
        share[2, 1, inner], share[2, 2, inner] = -lo / (hi * (hi - lo)), 1.0 / (hi * (hi - lo))
        share[0, 1, inner], share[0, 2, inner] = -hi / (lo * (lo - hi)), 1.0 / (lo * (lo - hi))
        share[1, 0, inner] = 1.0
        share[1, 1:, inner] = -(share[0, 1:, inner] + share[2, 1:, inner])
        # the two-pivot shares (mean at or above x_c: with c + 1; below: with c − 1; outward
        # in an end cell: mass kept at x_c), in the same layout
        up, down = np.zeros((3, 3, m)), np.zeros((3, 3, m))
        up[1, 0], down[1, 0] = 1.0, 1.0
        up[2, 1, :-1], up[1, 1, :-1] = 1.0 / d_hi[:-1], -1.0 / d_hi[:-1]
        up[1, 1, -1] = 1.0 / x[-1]
        down[0, 1, 1:], down[1, 1, 1:] = 1.0 / d_lo[1:], -1.0 / d_lo[1:]
        down[1, 1, 0] = 1.0 / x[0]
        self._three, self._up2, self._down2 = share, up, down

    def birth_moments(self, u: np.ndarray) -> np.ndarray:
        """Number, first and second moment about the pivot x_c of the births in each cell c
        (scaled), (3, M). A far pair (x_j in the cell of x_k) adds x_j^q Γ(x_k, x_j) u_j u_k:
        the moments come straight from prefix sums, with no cancellation."""
        u = np.ascontiguousarray(u)
        x = self.pivots
        out = np.stack([u * self._far_sums(x**q * u) for q in range(3)])
        kern.near_pair_births(u, *self._near, self._near_moment_rates, out)
        return out

    #: The limiter's threshold: θ = u_nb L_nb/(u_nb L_nb + LIMIT · rate taken), with L_nb the
    #: neighbour's collision rate per agglomerate: θ < ½ only where the three-pivot share
    #: would take more from it than its own collisions do. Golovin test at 150/200 cells:
    #: 1.02e-3/4.6e-4 (unlimited 1.01e-3/4.2e-4); LIMIT = 0.01 kept more accuracy but made
    #: fronts moving into empty cells stiff (10x the steps at rtol 1e-8).
    LIMIT: float = 1.0

    def share_coefficients(self, moments: np.ndarray, u: np.ndarray) -> np.ndarray:
        """(3, 3, M) weights of the moments of cell c's births on the pivots c − 1, c, c + 1:
        two-pivot + θ_c (three-pivot − two-pivot). θ_c = 1 keeps number, mass and the
        second moment; θ_c < 1 only where the three-pivot share would take from a neighbour
        that holds few agglomerates (θ_c → 0 as that neighbour empties, so no state is driven
        below zero); θ = 0 in the end cells."""
        two = np.where(moments[1] >= 0.0, self._up2, self._down2)
        taken = np.maximum(-np.einsum("tqc,qc->tc", self._three, moments), 0.0)
        turnover = self._turnover(u)
        theta = np.ones(self.size_count)
        for row, held in ((0, np.r_[0.0, turnover[:-1]]), (2, np.r_[turnover[1:], 0.0])):
            lim = taken[row] > 0.0
            scale = held[lim] + self.LIMIT * taken[row][lim]
            theta[lim] *= np.divide(held[lim], scale, out=np.zeros(scale.size), where=scale > 0)
        theta[[0, -1]] = 0.0
        return two + theta * (self._three - two)

    def _turnover(self, u: np.ndarray) -> np.ndarray:
        """Collisions per unit s in each cell, u_i Σ_k Γ(x_i, x_k) u_k / Γ_s (u clipped at 0)."""
        u = np.maximum(u, 0.0)
        return u * np.abs(self.kernel_times(u))

    def _shared(self, share: np.ndarray, moments: np.ndarray) -> np.ndarray:
        parts = np.einsum("tqc,qc...->tc...", share, moments)
        du = parts[1].copy()
        du[:-1] += parts[0][1:]
        du[1:] += parts[2][:-1]
        return du

    def rhs(self, y: np.ndarray, out: np.ndarray) -> None:
        """dy/ds into ``out``."""
        u = y[: self.size_count]
        du = np.zeros(self.size_count)
        kern.three_moment_share(
            self.birth_moments(u),
            self._turnover(u),
            self._three,
            self._up2,
            self._down2,
            self.LIMIT,
            du,
        )
        self._finish(du, u, out)

    def jacobian(self, y: np.ndarray, out: np.ndarray) -> None:
        """Dense Jacobian into ``out`` ((M + 1) × (M + 1)): analytic for the sharing, which is
        linear in the moments, with the limiter θ and the branches held at their values."""
        m = self.size_count
        u = np.asarray(y[:m])
        share = self.share_coefficients(self.birth_moments(u), u)
        dmom = np.stack([self._scatter(self._cell, rate, u) for rate in self._rate_m])
        self._finish_jacobian(self._shared(share, dmom), u, out)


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
