"""numba kernels of the Smoluchowski equation (seed Eq. 11): discrete, low-rank and sectional.

Thin loops over arrays, kept apart from the formulas in :mod:`smolagg.pbe.discrete`,
:mod:`smolagg.pbe.newton` and :mod:`smolagg.pbe.sectional`. Index ``a`` holds
agglomerates of size ``a + 1``; a pair (i, j) of indices forms size ``i + j + 2``, i.e. index
``i + j + 1``. Every kernel has a plain numpy reference (``gain_reference``,
``jacobian_reference``, the pair tables of the sectional schemes) and a test that they agree.
"""

from __future__ import annotations

import numba
import numpy as np

from smolagg._jit import JIT

__all__ = [
    "BLAS_FROM",
    "breakage_apply",
    "cell_average_share",
    "coagulation_gain",
    "coagulation_gain_tangent",
    "coagulation_jacobian",
    "drop_rhs",
    "drop_rhs_given_loss",
    "fixed_pivot_rhs",
    "flux_past_end",
    "lower_solve_block",
    "near_pair_births",
    "prefix_factor_sums",
    "shifted_gain_minus_loss",
    "spectra_product_sum",
    "three_moment_share",
]


@numba.njit(**JIT)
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


@numba.njit(**JIT)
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


@numba.njit(**JIT)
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


@numba.njit(**JIT)
def _dot(row: np.ndarray, x: np.ndarray, stop: int) -> float:
    """Σ_{k<stop} row[k] x[k] with four partial sums (instruction-level parallelism without
    fastmath; a fixed, deterministic summation order)."""
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    k = 0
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


@numba.njit(**JIT)
def drop_rhs(kernel: np.ndarray, y: np.ndarray, out: np.ndarray) -> None:
    """Eq. (11) with the ``drop`` truncation: out[:N] = gain − u (K u) and
    out[N] = Σ_A A (u_A (K u)_A − gain_A), the primaries' flux past N; the loss rates K u by
    row sums (no BLAS: immune to BLAS thread oversubscription, fastest for small N)."""
    n = kernel.shape[0]
    loss = np.empty(n)
    for i in range(n):
        loss[i] = _dot(kernel[i], y, n)
    drop_rhs_given_loss(kernel, y, loss, out)


@numba.njit(**JIT)
def lower_solve_block(
    lo: int,
    hi: int,
    c_rev: np.ndarray,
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
    low-rank Smoluchowski equation, c = f ⊙ u), given ``c_rev = c[:, ::-1]`` so that each sum
    is a contiguous dot product: c[r, a−1−j] = c_rev[r, N−a+j]. ``h[a]`` holds the
    λ-weighted contributions of j < lo; ``q[r, j] = f[r, j] z[j]`` is filled as z is found.
    ``diag_inv`` = 1/(1 + γ loss)."""
    rank = c_rev.shape[0]
    n = c_rev.shape[1]
    for a in range(lo, hi):
        total = h[a]
        for r in range(rank):
            # slices indexed from 0 let LLVM drop numba's negative-index wraparound: 1.6x
            # faster at 200 rows. (Reassociating the sum for SIMD was 4x faster per call
            # but doubled CVODE's evaluations on the gelling kernel at N = 10⁴.)
            c_seg = c_rev[r, n - a + lo :]
            q_seg = q[r, lo:]
            acc = 0.0
            for j in range(a - lo):
                acc += c_seg[j] * q_seg[j]
            total += lam[r] * acc
        za = (rhs[a] + gamma * total) * diag_inv[a]
        z[a] = za
        for r in range(rank):
            q[r, a] = f[r, a] * za


# --- large N: the loss rates from BLAS ------------------------------------------------------

#: From this size on :meth:`smolagg.pbe.discrete.PBESystem.rhs` takes the loss rates K u from BLAS
#: dsymv (upper triangle, SIMD: 0.18 ms at N = 1000 against 0.4 ms for the scalar loop) and
#: the rest from :func:`drop_rhs_given_loss`.
BLAS_FROM: int = 256


@numba.njit(**JIT)
def fixed_pivot_rhs(
    weight: np.ndarray,
    target: np.ndarray,
    pair_j: np.ndarray,
    pair_k: np.ndarray,
    kernel: np.ndarray,
    pivots: np.ndarray,
    u: np.ndarray,
    out: np.ndarray,
) -> None:
    """The fixed-pivot sectional Eq. (11): out[i] = Σ_e∈i w_e u[j_e] u[k_e] − u_i (K u)_i for
    the M cells and out[M] = −Σ_i x_i out[i], the primaries' flux past the grid. The pair
    table (w_e, target cell, j_e, k_e) is the scheme's
    (:class:`smolagg.pbe.sections.FixedPivotSystem`, whose numpy ``gain`` is the reference)."""
    m = u.shape[0]
    for i in range(m):
        out[i] = -u[i] * _dot(kernel[i], u, m)
    for e in range(weight.shape[0]):
        out[target[e]] += weight[e] * u[pair_j[e]] * u[pair_k[e]]
    flux = 0.0
    for i in range(m):
        flux -= pivots[i] * out[i]
    out[m] = flux


@numba.njit(**JIT)
def drop_rhs_given_loss(
    kernel: np.ndarray, y: np.ndarray, loss: np.ndarray, out: np.ndarray
) -> None:
    """:func:`drop_rhs` with the loss rates loss = K u given: out[:N] = gain − u·loss,
    out[N] = the primaries' flux past N."""
    n = kernel.shape[0]
    for a in range(n):
        out[a] = -y[a] * loss[a]
    for i in range(n):
        ui = y[i]
        row = kernel[i]
        if 2 * i + 1 < n:
            out[2 * i + 1] += 0.5 * row[i] * ui * ui
        for j in range(i + 1, n - 1 - i):
            out[i + j + 1] += row[j] * ui * y[j]
    flux = 0.0
    for a in range(n):
        flux -= (a + 1.0) * out[a]
    out[n] = flux


# --- the cell-average sectional scheme (smolagg.pbe.sectional) ------------------------------


@numba.njit(**JIT)
def near_pair_births(
    u: np.ndarray,
    cell: np.ndarray,
    j: np.ndarray,
    k: np.ndarray,
    rates: np.ndarray,
    out: np.ndarray,
) -> None:
    """out[q, c] += Σ rates[q, p] u_j u_k over the listed pairs p = (j, k) that form products
    in cell c, for every moment q of the births (reference: ``np.bincount``)."""
    moments = rates.shape[0]
    for p in range(cell.shape[0]):
        prod = u[j[p]] * u[k[p]]
        c = cell[p]
        for q in range(moments):
            out[q, c] += rates[q, p] * prod


@numba.njit(**JIT)
def prefix_factor_sums(
    w: np.ndarray, lam: np.ndarray, phi: np.ndarray, last: np.ndarray, out: np.ndarray
) -> None:
    """out[k] = Σ_{j <= last[k]} Σ_r λ_r φ[k, r] φ[j, r] w[j] (0 where last[k] < 0), for
    ``last`` non-decreasing: one pass of running sums, O(M R) (reference: the masked
    matrix-vector product)."""
    m, rank = phi.shape
    run = np.zeros(rank)
    j = 0
    for kk in range(m):
        while j <= last[kk]:
            for r in range(rank):
                run[r] += phi[j, r] * w[j]
            j += 1
        acc = 0.0
        for r in range(rank):
            acc += lam[r] * phi[kk, r] * run[r]
        out[kk] = acc


@numba.njit(**JIT)
def cell_average_share(b: np.ndarray, v: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """out[:M] += the births (number b, primaries v per cell) shared between each cell's
    pivot x_c and its neighbour on the side of the average v/b so that number and mass are
    kept (at the ends: mass kept at x_c). Reference: ``CellAverageSystem._coefficients``."""
    m = x.shape[0]
    for c in range(m):
        bc = b[c]
        vc = v[c]
        if vc >= x[c] * bc:
            if c < m - 1:
                w = 1.0 / (x[c + 1] - x[c])
                out[c] += (x[c + 1] * bc - vc) * w
                out[c + 1] += (vc - x[c] * bc) * w
            else:
                out[c] += vc / x[c]
        elif c > 0:
            w = 1.0 / (x[c] - x[c - 1])
            out[c] += (vc - x[c - 1] * bc) * w
            out[c - 1] += (x[c] * bc - vc) * w
        else:
            out[c] += vc / x[c]


@numba.njit(**JIT)
def three_moment_share(
    moments: np.ndarray,
    turnover: np.ndarray,
    three: np.ndarray,
    up: np.ndarray,
    down: np.ndarray,
    limit: float,
    out: np.ndarray,
) -> None:
    """out[:M] += the births of every cell c (moments (3, M) about x_c) shared on the pivots
    c − 1, c, c + 1 with two-pivot + θ_c (three-pivot − two-pivot) weights (``three``, ``up``,
    ``down``: (3 targets, 3 moments, M)); θ_c limits what the three-pivot weights take from a
    neighbour against its ``turnover``. Reference:
    ``ThreeMomentSystem._shared(ThreeMomentSystem.share_coefficients(...), moments)``."""
    m = moments.shape[1]
    w2 = np.empty(3)
    w3 = np.empty(3)
    for c in range(m):
        two = up if moments[1, c] >= 0.0 else down
        for t in range(3):
            a = 0.0
            b = 0.0
            for q in range(3):
                a += three[t, q, c] * moments[q, c]
                b += two[t, q, c] * moments[q, c]
            w3[t] = a
            w2[t] = b
        theta = 0.0
        if 0 < c < m - 1:
            theta = 1.0
            for t in (0, 2):
                taken = -w3[t]
                if taken > 0.0:
                    held = turnover[c + t - 1]
                    scale = held + limit * taken
                    theta *= held / scale if scale > 0.0 else 0.0
        for t in range(3):
            target = c + t - 1
            if 0 <= target < m:
                out[target] += w2[t] + theta * (w3[t] - w2[t])


# --- the low-rank FFT form (smolagg.pbe.lowrank) -----------------------------------------------
@numba.njit(**JIT)
def spectra_product_sum(coef: np.ndarray, a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """out[k] = Σ_r coef[r] a[r, k] b[r, k] for spectra a, b (R, M) (complex)."""
    rank, m = a.shape
    for k in range(m):
        acc = 0.0j
        for r in range(rank):
            acc += coef[r] * a[r, k] * b[r, k]
        out[k] = acc


@numba.njit(**JIT)
def shifted_gain_minus_loss(
    conv: np.ndarray,
    scale: float,
    u: np.ndarray,
    factors: np.ndarray,
    coef: np.ndarray,
    out: np.ndarray,
) -> None:
    """out[A] = scale·conv[A − 1] − u[A] Σ_r coef[r] factors[r, A] (out[0] without the
    gain): the gain of size A + 1 is the convolution at index A − 1, the loss rate is the
    low-rank kernel applied to u (coef = λ_r ⟨f_r, u⟩)."""
    rank = factors.shape[0]
    for k in range(u.shape[0]):
        loss = 0.0
        for r in range(rank):
            loss += coef[r] * factors[r, k]
        gain = scale * conv[k - 1] if k > 0 else 0.0
        out[k] = gain - u[k] * loss


@numba.njit(**JIT)
def flux_past_end(lam: np.ndarray, w: np.ndarray, v: np.ndarray) -> float:
    """Σ_r λ_r Σ_i i w_r(i) Σ_{j > N−i} v_r(j) (sizes i, j = 1..N) by one running suffix sum
    per row, without temporaries."""
    rank, n = w.shape
    total = 0.0
    for r in range(rank):
        suffix = 0.0
        acc = 0.0
        for k in range(n):  # size i = k + 1 pairs with the last k + 1 entries of v
            suffix += v[r, n - 1 - k]
            acc += (k + 1.0) * w[r, k] * suffix
        total += lam[r] * acc
    return total


# --- breakage of agglomerates (smolagg.pbe.breakage) -------------------------------------------
@numba.njit(**JIT)
def breakage_apply(
    collision: np.ndarray,
    bond_rate: float,
    weights: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    tangent: bool,
    out: np.ndarray,
) -> None:
    """out += −g + Σ_{A>i} w(A) g(A), the breakage terms of
    :class:`smolagg.pbe.breakage.ScaledBreakage`: g = r u (the rhs; ``tangent`` False, ``v``
    unused) or g = r v + u (B v) (the product J_b v), with r(A) = Σ_l B(A, l) u(l) + S (A − 1)
    and r(1) = 0. One backward pass over the sizes, no temporaries."""
    n = u.shape[0]
    above = 0.0  # Σ_{A > i} w(A) g(A)
    for k in range(n - 1, -1, -1):
        g = 0.0
        if k > 0:
            r = bond_rate * k
            for j in range(n):
                r += collision[k, j] * u[j]
            if tangent:
                bv = 0.0
                for j in range(n):
                    bv += collision[k, j] * v[j]
                g = r * v[k] + u[k] * bv
            else:
                g = r * u[k]
        out[k] += above - g
        above += weights[k] * g
