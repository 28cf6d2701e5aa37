"""The common part of the sectional schemes and the fixed-pivot scheme (the schemes are
described in :mod:`smolagg.pbe.sectional`)."""

from __future__ import annotations

import numpy as np

from smolagg.pbe import numba_kernels as kern
from smolagg.pbe.grids import cell_edges, check_edges, check_grid
from smolagg.pbe.system import ScaledSystem

__all__ = ["FixedPivotSystem", "SectionalSystem"]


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

    def rhs_reference(self, y: np.ndarray, out: np.ndarray) -> None:
        """dy/ds into ``out`` with numpy (the reference of :meth:`rhs`)."""
        u = y[: self.size_count]
        self._finish(self.gain(u), u, out)

    def rhs(self, y: np.ndarray, out: np.ndarray) -> None:
        """dy/ds into ``out`` (one compiled loop: the solver calls it thousands of times)."""
        kern.fixed_pivot_rhs(
            self._w,
            self._tgt,
            self._pair_j,
            self._pair_k,
            self.scaled_kernel,
            self.pivots,
            np.ascontiguousarray(y[: self.size_count]),
            out,
        )

    def jacobian(self, y: np.ndarray, out: np.ndarray) -> None:
        """Analytic dense Jacobian into ``out`` ((M + 1) × (M + 1))."""
        u = np.asarray(y[: self.size_count])
        self._finish_jacobian(self._scatter(self._tgt, self._w, u), u, out)
