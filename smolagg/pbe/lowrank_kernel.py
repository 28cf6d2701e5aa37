"""The low-rank approximation of an agglomeration kernel for :mod:`smolagg.pbe.lowrank`:
Γ_a(i, j) ≈ Σ_{r=1}^{R} λ_r f_r(i) f_r(j) over the sizes 1..N (seed Eq. 12).

The factors are built from the kernel *callable* without forming N×N: the kernel is scaled
by its diagonal, G(i, j) = Γ(i, j)/√(Γ(i, i)Γ(j, j)), a cross approximation with full
pivoting is run on G over a skeleton of sizes (all sizes up to ``dense_up_to``, else 1…64 and
log-spaced sizes), the chosen rows/columns are evaluated for all N sizes (N × k kernel calls)
and G ≈ C G(I, I)⁺ Cᵀ is orthogonalised and truncated to rank R by |λ_r| > tol · max|λ|.
Separable kernels come out exact: constant (R = 1), additive (2), product (1), the
gyration-radius Saffman–Turner form (R_i + R_j)³ (4). The achieved accuracy is *measured*
on sampled pairs (or on every pair for N ≤ 2048) and reported.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from smolagg._checks import integer, positive

__all__ = ["KernelFunction", "LowRankKernel", "check_size_count", "low_rank_kernel"]

KernelFunction = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class LowRankKernel:
    """Γ(i, j) ≈ Σ_r weights[r] factors[i, r] factors[j, r] [m³/s] for sizes 1..N.

    Attributes
    ----------
    factors : (N, R); weights : (R,) (signs allowed: indefinite kernels such as i + j)
    rank : R; tol : the truncation tolerance requested
    max_rel_error : max |Γ̃ − Γ|/Γ over the checked pairs; checked_pairs : how many
    method : ``"cross"`` (skeleton cross approximation)
    """

    factors: np.ndarray
    weights: np.ndarray
    tol: float
    max_rel_error: float
    checked_pairs: int
    method: str = "cross"

    @property
    def rank(self) -> int:
        """R."""
        return int(self.weights.size)

    @property
    def size_count(self) -> int:
        """N."""
        return int(self.factors.shape[0])

    def __call__(self, i: object, j: object) -> np.ndarray:
        """Γ̃(i, j) [m³/s] for integer sizes (arrays broadcast)."""
        ii = np.asarray(i, dtype=np.int64) - 1
        jj = np.asarray(j, dtype=np.int64) - 1
        return np.einsum("...r,r,...r->...", self.factors[ii], self.weights, self.factors[jj])

    def matrix(self) -> np.ndarray:
        """The approximate N×N matrix (small N only)."""
        return (self.factors * self.weights) @ self.factors.T


def _skeleton(n: int, dense_up_to: int, points: int) -> np.ndarray:
    if n <= dense_up_to:
        return np.arange(1, n + 1)
    head = np.arange(1, min(64, n) + 1)
    tail = np.unique(np.round(np.geomspace(64, n, points)).astype(np.int64))
    return np.unique(np.concatenate((head, tail, [n])))


def check_size_count(size_count: object) -> int:
    """N as an int: a whole number >= 2 (2000.5 is refused, not truncated)."""
    try:
        return integer("size_count", size_count, 2)
    except ValueError:
        raise ValueError(f"size_count must be an integer N >= 2, got {size_count!r}") from None


def low_rank_kernel(
    kernel: KernelFunction,
    size_count: int,
    *,
    tol: float = 1e-12,
    max_rank: int = 48,
    dense_up_to: int = 1024,
    skeleton_points: int = 400,
    check_pairs: int = 20000,
    seed: int = 0,
) -> LowRankKernel:
    """Low-rank factors of Γ(i, j) [m³/s] on sizes 1..N from the callable ``kernel(i, j)``
    (arrays of sizes, broadcast), never forming N×N for large N. See the module docstring."""
    n = check_size_count(size_count)
    tol = positive("tol", tol)
    sizes = np.arange(1, n + 1, dtype=float)
    diag = np.asarray(kernel(sizes, sizes), dtype=float)
    if diag.shape != (n,) or not np.all(np.isfinite(diag)) or np.any(diag < 0):
        raise ValueError("kernel(i, i) must be finite and non-negative for every size")
    d = np.sqrt(np.where(diag > 0, diag, 1.0))
    skel = _skeleton(n, dense_up_to, skeleton_points)
    ks = skel.astype(float)
    g = np.asarray(kernel(ks[:, None], ks[None, :]), dtype=float) / np.outer(
        d[skel - 1], d[skel - 1]
    )
    if not np.all(np.isfinite(g)) or np.any(g < 0):
        raise ValueError("kernel must be finite and non-negative")
    if np.max(np.abs(g - g.T)) > 1e-10 * max(np.max(np.abs(g)), 1e-300):
        raise ValueError("kernel must be symmetric, Γ(i, j) = Γ(j, i)")
    # cross approximation with full pivoting on the skeleton
    res = g.copy()
    scale = float(np.max(np.abs(g))) if g.size else 0.0
    picked: list[int] = []
    for _ in range(int(max_rank)):
        p, q = np.unravel_index(int(np.argmax(np.abs(res))), res.shape)
        piv = res[p, q]
        if scale == 0.0 or abs(piv) <= tol * scale:
            break
        picked.extend((int(p), int(q)))
        res -= np.outer(res[:, q], res[p, :]) / piv
    idx = np.unique(np.asarray(picked, dtype=np.int64)) if picked else np.array([0])
    cols = skel[idx]
    c = np.asarray(kernel(sizes[:, None], cols[None, :].astype(float)), dtype=float)
    c = c / np.outer(d, d[cols - 1])
    core = c[cols - 1]
    core_pinv = np.linalg.pinv(core, rcond=tol, hermitian=True)
    qm, rm = np.linalg.qr(c)
    mid = rm @ core_pinv @ rm.T
    lam, vec = np.linalg.eigh(0.5 * (mid + mid.T))
    keep = np.abs(lam) > tol * max(np.max(np.abs(lam)), 1e-300)
    lam, vec = lam[keep], vec[:, keep]
    factors = (qm @ vec) * d[:, None]
    # measured accuracy
    rng = np.random.default_rng(seed)
    if n <= 2048:
        ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        ii, jj = ii.ravel(), jj.ravel()
    else:
        m = int(check_pairs)
        ii = np.concatenate((rng.integers(0, n, m), np.arange(min(n, 64)), [n - 1, 0]))
        jj = np.concatenate((rng.integers(0, n, m), np.arange(min(n, 64)), [0, n - 1]))
    exact = np.asarray(kernel(sizes[ii], sizes[jj]), dtype=float)
    approx = np.einsum("kr,r,kr->k", factors[ii], lam, factors[jj])
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(exact > 0, np.abs(approx - exact) / exact, np.abs(approx))
    return LowRankKernel(factors, lam, tol, float(np.max(rel)), int(ii.size))
