"""numba kernels of the discrete Smoluchowski equation (seed Eq. 11).

Thin loops over arrays, kept apart from the formulas in :mod:`smolagg.pbe`. Index ``a`` holds
agglomerates of size ``a + 1``; a pair (i, j) of indices forms size ``i + j + 2``, i.e. index
``i + j + 1``. Every kernel has a plain numpy reference in :mod:`smolagg.pbe`
(``gain_reference``, ``jacobian_reference``) and a test that they agree.
"""

from __future__ import annotations

import numba
import numpy as np

_JIT = {"nopython": True, "cache": True, "fastmath": False}


@numba.jit(**_JIT)
def coagulation_gain(kernel: np.ndarray, u: np.ndarray, out: np.ndarray) -> None:
    """out[a] = ½ Σ_{i+j=a-1} K[i, j] u[i] u[j] (sizes i+1 + j+1 = a+1), for a = 0..N-1.

    Scattered row by row (i <= j, the pair i = j counted half) so K is read contiguously.
    """
    n = u.shape[0]
    for a in range(n):
        out[a] = 0.0
    for i in range(n):
        ui = u[i]
        if 2 * i + 1 < n:
            out[2 * i + 1] += 0.5 * kernel[i, i] * ui * ui
        for j in range(i + 1, n - 1 - i):
            out[i + j + 1] += kernel[i, j] * ui * u[j]


@numba.jit(**_JIT)
def coagulation_gain_tangent(
    kernel: np.ndarray, u: np.ndarray, v: np.ndarray, out: np.ndarray
) -> None:
    """out[a] = Σ_{i+j=a-1} K[i, j] u[i] v[j]: the gain term's derivative along ``v``
    (scattered row by row like :func:`coagulation_gain`)."""
    n = u.shape[0]
    for a in range(n):
        out[a] = 0.0
    for i in range(n):
        ui = u[i]
        vi = v[i]
        if 2 * i + 1 < n:
            out[2 * i + 1] += kernel[i, i] * ui * vi
        for j in range(i + 1, n - 1 - i):
            out[i + j + 1] += kernel[i, j] * (ui * v[j] + vi * u[j])


@numba.jit(**_JIT)
def coagulation_jacobian(
    kernel: np.ndarray, u: np.ndarray, loss: np.ndarray, out: np.ndarray
) -> None:
    """Fill out[a, k] = ∂f_a/∂u_k of f = gain − u·loss with loss = K u (dense N×N block).

    ∂f_a/∂u_k = K[k, a-1-k] u[a-1-k] (k < a)  −  u[a] K[a, k]  −  δ_ak loss[a].
    """
    n = u.shape[0]
    for a in range(n):
        ua = u[a]
        for k in range(n):
            out[a, k] = -ua * kernel[a, k]
        for k in range(a):
            out[a, k] += kernel[k, a - 1 - k] * u[a - 1 - k]
        out[a, a] -= loss[a]


@numba.jit(**_JIT)
def _dot(row: np.ndarray, x: np.ndarray, stop: int) -> float:
    """Σ_{k<stop} row[k] x[k] (see :func:`_dot_range`)."""
    return _dot_range(row, x, 0, stop)


@numba.jit(**_JIT)
def _dot_range(row: np.ndarray, x: np.ndarray, start: int, stop: int) -> float:
    """Σ_{start<=k<stop} row[k] x[k] with four partial sums (instruction-level parallelism
    without fastmath; a fixed, deterministic summation order)."""
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    k = start
    while k + 4 <= stop:
        s0 += row[k] * x[k]
        s1 += row[k + 1] * x[k + 1]
        s2 += row[k + 2] * x[k + 2]
        s3 += row[k + 3] * x[k + 3]
        k += 4
    while k < stop:
        s0 += row[k] * x[k]
        k += 1
    return (s0 + s1) + (s2 + s3)


@numba.jit(**_JIT)
def drop_rhs(kernel: np.ndarray, y: np.ndarray, out: np.ndarray) -> None:
    """Eq. (11) with the ``drop`` truncation, fused: out[:N] = gain − u (K u) and
    out[N] = Σ_A A (u_A (K u)_A − gain_A), the primaries' flux past N (one pass over K,
    no BLAS: immune to BLAS thread oversubscription)."""
    n = kernel.shape[0]
    for a in range(n):
        out[a] = 0.0
    for i in range(n):
        ui = y[i]
        row = kernel[i]
        out[i] -= ui * _dot(row, y, n)
        if 2 * i + 1 < n:
            out[2 * i + 1] += 0.5 * row[i] * ui * ui
        for j in range(i + 1, n - 1 - i):
            out[i + j + 1] += row[j] * ui * y[j]
    # Σ A dn_A/dt = −(flux past N)
    flux = 0.0
    for a in range(n):
        flux -= (a + 1.0) * out[a]
    out[n] = flux


@numba.jit(**_JIT)
def matvec(a: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """out = A x for a C-contiguous square A (no BLAS)."""
    n = a.shape[0]
    for i in range(n):
        out[i] = _dot(a[i], x, n)


@numba.jit(**_JIT)
def forward_substitution(low: np.ndarray, r: np.ndarray, out: np.ndarray) -> None:
    """Solve L z = r for a lower-triangular C-contiguous L (no BLAS)."""
    n = low.shape[0]
    for i in range(n):
        out[i] = (r[i] - _dot(low[i], out, i)) / low[i, i]


@numba.jit(**_JIT)
def lower_solve_block(
    lo: int,
    hi: int,
    c: np.ndarray,
    f: np.ndarray,
    lam: np.ndarray,
    rhs: np.ndarray,
    diag_inv: np.ndarray,
    gamma: float,
    h: np.ndarray,
    z: np.ndarray,
    q: np.ndarray,
) -> None:
    """Forward substitution of (I + γ diag(loss) − γ G) z = rhs on rows lo..hi−1, where
    (G z)[a] = Σ_r λ_r Σ_{j<a} c[r, a−1−j] f[r, j] z[j] (the gain part of the Jacobian of the
    low-rank Smoluchowski equation, c = f ⊙ u). ``h`` holds the contributions of j < lo;
    ``q[r, j] = f[r, j] z[j]`` is filled as z is found. ``diag_inv`` = 1/(1 + γ loss)."""
    rank = c.shape[0]
    for a in range(lo, hi):
        total = 0.0
        for r in range(rank):
            acc = h[r, a]
            for j in range(lo, a):
                acc += c[r, a - 1 - j] * q[r, j]
            total += lam[r] * acc
        za = (rhs[a] + gamma * total) * diag_inv[a]
        z[a] = za
        for r in range(rank):
            q[r, a] = f[r, a] * za


# --- parallel variants for large N ----------------------------------------------------------
# Row blocks are fixed by N alone (never by the thread count) and partial results are summed
# in block order, so the result is the same with 1 or many threads.

#: From this size on :mod:`smolagg.pbe` and :mod:`smolagg.solvers` use the parallel kernels.
PARALLEL_FROM: int = 256
_ROW_BLOCKS = 8
_SUB_BLOCK = 128

_JIT_PAR = {**_JIT, "parallel": True}


@numba.jit(**_JIT)
def _balanced_row_blocks(n: int, blocks: int) -> np.ndarray:
    # bounds of row blocks with equal work in drop_rhs: row i costs n + max(0, n − 2i − 2)
    total = 0.0
    for i in range(n):
        total += n + max(0, n - 2 * i - 2)
    bounds = np.empty(blocks + 1, np.int64)
    bounds[0] = 0
    acc = 0.0
    c = 1
    for i in range(n):
        acc += n + max(0, n - 2 * i - 2)
        while c < blocks and acc >= c * total / blocks:
            bounds[c] = i + 1
            c += 1
    while c <= blocks:
        bounds[c] = n
        c += 1
    return bounds


@numba.jit(**_JIT_PAR)
def drop_rhs_parallel(kernel: np.ndarray, y: np.ndarray, out: np.ndarray) -> None:
    """:func:`drop_rhs` over fixed row blocks in parallel (thread-count independent)."""
    n = kernel.shape[0]
    bounds = _balanced_row_blocks(n, _ROW_BLOCKS)
    partial = np.zeros((_ROW_BLOCKS, n))
    for c in numba.prange(_ROW_BLOCKS):
        p = partial[c]
        for i in range(bounds[c], bounds[c + 1]):
            ui = y[i]
            row = kernel[i]
            p[i] -= ui * _dot(row, y, n)
            if 2 * i + 1 < n:
                p[2 * i + 1] += 0.5 * row[i] * ui * ui
            for j in range(i + 1, n - 1 - i):
                p[i + j + 1] += row[j] * ui * y[j]
    for a in range(n):
        s = 0.0
        for c in range(_ROW_BLOCKS):
            s += partial[c, a]
        out[a] = s
    flux = 0.0
    for a in range(n):
        flux -= (a + 1.0) * out[a]
    out[n] = flux


@numba.jit(**_JIT_PAR)
def matvec_parallel(a: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """:func:`matvec` with the rows in parallel (each row's sum as in the serial kernel)."""
    n = a.shape[0]
    for i in numba.prange(n):
        out[i] = _dot(a[i], x, n)


@numba.jit(**_JIT_PAR)
def forward_substitution_parallel(low: np.ndarray, r: np.ndarray, out: np.ndarray) -> None:
    """:func:`forward_substitution` in row blocks of 128: each block's products with the
    solved part in parallel, then the block's own triangle in sequence."""
    n = low.shape[0]
    acc = np.empty(_SUB_BLOCK)
    for start in range(0, n, _SUB_BLOCK):
        stop = min(n, start + _SUB_BLOCK)
        for i in numba.prange(start, stop):
            acc[i - start] = _dot(low[i], out, start)
        for i in range(start, stop):
            out[i] = (r[i] - acc[i - start] - _dot_range(low[i], out, start, i)) / low[i, i]
