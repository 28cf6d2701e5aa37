"""Fast discrete Smoluchowski solver for 10³ … 2²⁰ sizes: low-rank kernel + FFT convolutions.

With a symmetric low-rank approximation of the agglomeration kernel (seed Eq. 12),

    Γ_a(i, j) ≈ Σ_{r=1}^{R} λ_r f_r(i) f_r(j),

seed Eq. (11) becomes, with w_r = f_r ⊙ n,

    gain(A) = ½ Σ_r λ_r (w_r ∗ w_r)(A),     loss(A) = n(A) Σ_r λ_r f_r(A) ⟨f_r, n⟩,

i.e. R real FFTs of length 2N and one inverse per evaluation (the spectra are summed before the
inverse): O(N R log N) instead of O(N²). Gain and loss use the *same* approximate kernel, so
the number of primaries is conserved exactly up to the flux past N (``drop`` truncation,
integrated as an extra state as in :mod:`smolagg.pbe`).

The factors are built from the kernel *callable* without forming N×N: the kernel is scaled
by its diagonal, G(i, j) = Γ(i, j)/√(Γ(i, i)Γ(j, j)), a cross approximation with full
pivoting is run on G over a skeleton of sizes (all sizes up to ``dense_up_to``, else 1…64 and
log-spaced sizes), the chosen rows/columns are evaluated for all N sizes (N × k kernel calls)
and G ≈ C G(I, I)⁺ Cᵀ is orthogonalised and truncated to rank R by |λ_r| > tol · max|λ|.
Separable kernels come out exact: constant (R = 1), additive (2), product (1), the
gyration-radius Saffman–Turner form (R_i + R_j)³ (4). The achieved accuracy is *measured*
on sampled pairs (or on every pair for N ≤ 2048) and reported.

Integrators: ``cvode`` (default), CVODE BDF with GMRES, matrix-free Jacobian-vector products
through the same FFTs, preconditioned by the exact inverse of I − γJ: its lower-triangular
part (gain and loss; :class:`LowerSolver`, O(N R log² N)) plus the rank-R rest by the Woodbury
identity (:class:`NewtonSolver`), so that GMRES converges in one iteration; every state
carries CVODE's non-negativity constraint (on the gelling kernel at N = 10⁴ this also cut the
evaluations from 1570 to 934). This is what keeps gelling kernels affordable (at N = 1000
the triangular part alone took 1.3k evaluations, against 62k with a Jacobi preconditioner
and 68k with RK45). ``cvode-adams``, and
``rk45``/``dop853`` (scipy's error-controlled explicit methods), are cheaper for non-stiff
kernels such as the constant one (``dop853`` is the fastest there). Keep ``atol`` ≥ 1e-14:
below, FFT round-off in the far tail dominates the error test and forces ~10x more steps.

Three choices carry the gelling kernel to N = 10⁵ and past gelation (measured on the
gyration kernel, t = 0–5e-3 s, rtol 1e-6, atol 1e-12, 1 thread):

- The lost primaries' rate is the flux Σ_{i+j>N} i Γ̃(i, j) u_i u_j itself, from suffix sums
  (:meth:`FastPBESystem._flux_past_end`), not the mass balance −Σ A du_A: that sum weights
  the FFT round-off of every size by A. The low-rank factors cancel (Σ_r |λ_r| f_r(1)² is
  3e5 Γ(1, 1) at N = 10⁵), so before gelation, with a true flux of ~1e-100, it read
  4e-6 ± 3e-7 per collision time. The mass defect now shows that round-off instead.
- The lost primaries' absolute tolerance is N · atol (see :func:`solve_fast`).
- BDF order ≤ 3 (``max_order``) for stiff kernels. BDF4 and BDF5 are not A-stable, and the
  capture chain of the large sizes is strongly non-normal, with rates ∝ A^1.8 up to 10⁹
  times the monomers'.
  At N = 10⁴, order 5 took 868 evaluations, shifted the 1 % loss time by 0.5 % and left
  a mass defect of 1e-3; orders 2/3/4 took 1087/390/251 and agreed to 4e-5. At N = 10⁵,
  order 3 took 333 evaluations and 70 s; at order 5 the steps fell to 1e-10 s after
  gelation, and order 4 did not finish in 5 min. The price is paid by smooth problems:
  the constant kernel at N = 4096, rtol 1e-8, took 2558 evaluations at order 3 against
  587 at order 5. By default the order limit is therefore 3 only when the loss rates under
  a monomer bath spread by more than :data:`smolagg.pbe.STIFF_RATE_SPREAD`, Γ̃(N, 1)/Γ̃(1, 1)
  > 10⁴, and 5 otherwise (``dop853`` is faster still for smooth kernels). Measured evaluations,
  order 3 against 5: gyration kernel, spread 1.7e4 at N = 1000, 932 against 1021; spread
  7e4 at N = 3000, 826 against 1789; ZWW paper kernel, spread 2e3 at N = 1000, 646 against
  520.
"""

from __future__ import annotations

import logging
import math
import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.fft as sfft

from smolagg._checks import choice, positive
from smolagg.pbe import (
    LOSS_WARNING_LEVEL,
    AccuracyWarning,
    GelationWarning,
    bdf_order_limit,
    check_output_times,
)

log = logging.getLogger(__name__)

KernelFunction = Callable[[np.ndarray, np.ndarray], np.ndarray]
INTEGRATORS: tuple[str, ...] = ("cvode", "cvode-adams", "rk45", "dop853")


# ---------------------------------------------------------------------------------------------
# low-rank kernel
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
    n = int(size_count)
    if n < 2:
        raise ValueError(f"size_count must be >= 2, got {size_count!r}")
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


# ---------------------------------------------------------------------------------------------
class _Convolver:
    """Batched real FFTs of length L = 2N (pyfftw, ≤ 2 threads; numpy as fallback)."""

    def __init__(self, n: int, rank: int, threads: int) -> None:
        self.n = n
        self.length = 2 * n
        self.rank = rank
        try:
            import pyfftw

            self.buf = pyfftw.empty_aligned((rank, self.length), dtype="float64")
            self.spec = pyfftw.empty_aligned(self.length // 2 + 1, dtype="complex128")
            self._fwd = pyfftw.builders.rfft(
                self.buf, axis=1, threads=threads, planner_effort="FFTW_ESTIMATE"
            )
            self._inv = pyfftw.builders.irfft(
                self.spec, n=self.length, threads=threads, planner_effort="FFTW_ESTIMATE"
            )
            self.backend = "pyfftw"
        except ImportError:  # pragma: no cover - pyfftw is a dependency
            self.buf = np.empty((rank, self.length))
            self.spec = np.empty(self.length // 2 + 1, dtype=complex)
            self._fwd = lambda: np.fft.rfft(self.buf, axis=1)
            self._inv = lambda: np.fft.irfft(self.spec, n=self.length)
            self.backend = "numpy"
        self.buf[:, n:] = 0.0

    def forward(self, w: np.ndarray) -> np.ndarray:
        """Spectra of the rows of w (R, N) zero-padded to 2N (a copy)."""
        self.buf[:, : self.n] = w
        return np.array(self._fwd(), copy=True)

    def inverse(self, spec: np.ndarray) -> np.ndarray:
        """First N entries of the inverse transform of one spectrum."""
        self.spec[:] = spec
        return np.array(self._inv()[: self.n], copy=True)


class LowerSolver:
    """Solves (I + γ diag(loss) − γ G_L) z = r in O(N R log² N): the lower-triangular part of
    I − γJ (gain and loss). Forward substitution whose causal convolution sums are computed
    online: blocks of ``block`` rows directly (numba), larger off-diagonal blocks by FFT
    (divide and conquer; the R spectra are summed with their weights λ_r before the one
    inverse transform)."""

    def __init__(self, f: np.ndarray, lam: np.ndarray, block: int = 64) -> None:
        self.f = f
        self.lam = lam
        self.block = int(block)
        self.c = np.zeros_like(f)
        self.c_rev = np.zeros_like(f)
        self.diag_inv = np.ones(f.shape[1])
        self.gamma = 0.0
        self.loss = np.zeros(f.shape[1])
        self._c_spectra: dict[tuple[int, int], np.ndarray] = {}

    def setup(self, u: np.ndarray, loss: np.ndarray) -> None:
        """Linearise at the scaled state u with its loss rates (Γ̃ u)."""
        self.c = np.ascontiguousarray(self.f * u)
        self.c_rev = np.ascontiguousarray(self.c[:, ::-1])
        self.loss = np.asarray(loss, dtype=float)
        self._c_spectra = {}  # spectra of c's leading segments, one per recursion node size

    def _c_spectrum(self, length: int, size: int) -> np.ndarray:
        # the off-diagonal block of a node multiplies by c[:, :length]; it depends on the node
        # size only, so each (length, FFT size) is transformed once per setup, not per solve
        key = (length, size)
        spec = self._c_spectra.get(key)
        if spec is None:
            spec = sfft.rfft(self.c[:, :length], n=size, axis=1)
            spec *= self.lam[:, None]
            self._c_spectra[key] = spec
        return spec

    def solve(self, rhs: np.ndarray, gamma: float) -> np.ndarray:
        """z with (I + γ diag(loss) − γ G_L) z = rhs."""
        from smolagg import _pbe_kernels as kern

        n = self.f.shape[1]
        self.gamma = float(gamma)
        diag_inv = 1.0 / (1.0 + gamma * self.loss)
        h = np.zeros(n)
        q = np.zeros_like(self.f)
        z = np.zeros(n)
        r = np.ascontiguousarray(rhs, dtype=float)

        def rec(lo: int, hi: int) -> None:
            if hi - lo <= self.block:
                kern.lower_solve_block(
                    lo, hi, self.c_rev, self.f, self.lam, r, diag_inv, self.gamma, h, z, q
                )
                return
            mid = lo + (hi - lo) // 2
            rec(lo, mid)
            # contributions of q[lo:mid] to rows mid..hi−1: h[a] += Σ_r λ_r Σ_j c_r[a−1−j] q_r[j]
            # for a − 1 − j in [0, lb). A cyclic convolution of length ≥ lb is exact at the
            # wanted outputs la−1 … (its wrap-around lands past the linear product's end), so
            # the transforms are half as long as a full linear convolution's.
            la, lb = mid - lo, hi - lo - 1
            size = 1 << (lb - 1).bit_length()
            qa = sfft.rfft(q[:, lo:mid], n=size, axis=1)
            qa *= self._c_spectrum(lb, size)
            conv = sfft.irfft(qa.sum(axis=0), n=size)
            h[mid:hi] += conv[la - 1 : la - 1 + (hi - mid)]
            rec(mid, hi)

        rec(0, n)
        return z


class NewtonSolver:
    """Exact solve of (I − γJ) z = r for the low-rank Smoluchowski Jacobian
    J = G_L − diag(loss) − diag(u) Γ̃ with Γ̃ = Fᵀ Λ F of rank R.

    I − γJ = P + U Vᵀ with the triangular part P (:class:`LowerSolver`), U = γ diag(u) Fᵀ Λ
    and V = Fᵀ, so by the Sherman–Morrison–Woodbury identity

        z = P⁻¹r − W (I_R + F W)⁻¹ F P⁻¹r,   W = P⁻¹U,

    which costs one triangular solve per call plus R of them whenever γ changes. As the
    preconditioner of GMRES it makes one Krylov iteration per Newton iteration enough (the
    triangular part alone needed about R + 2)."""

    def __init__(self, f: np.ndarray, lam: np.ndarray, block: int = 256) -> None:
        self.lower = LowerSolver(f, lam, block=block)
        self.f = f
        self.lam = lam
        self.u = np.zeros(f.shape[1])
        self._gamma: float | None = None
        self._w = np.zeros_like(f)
        self._cap = np.eye(f.shape[0])
        self.triangular_solves = 0

    def setup(self, u: np.ndarray, loss: np.ndarray) -> None:
        """Linearise at the scaled state u with its loss rates (Γ̃ u)."""
        self.lower.setup(u, loss)
        self.u = np.array(u, dtype=float)
        self._gamma = None

    def _lower(self, r: np.ndarray, gamma: float) -> np.ndarray:
        self.triangular_solves += 1
        return self.lower.solve(r, gamma)

    def solve(self, rhs: np.ndarray, gamma: float) -> np.ndarray:
        """z with (I − γJ) z = rhs at the state of :meth:`setup`."""
        gamma = float(gamma)
        if gamma != self._gamma:
            for r in range(self.f.shape[0]):
                self._w[r] = self._lower(gamma * self.lam[r] * self.u * self.f[r], gamma)
            self._cap = np.eye(self.f.shape[0]) + self.f @ self._w.T
            self._gamma = gamma
        z = self._lower(rhs, gamma)
        coef = np.linalg.solve(self._cap, self.f @ z)
        return z - coef @ self._w


@dataclass(eq=False)
class FastPBESystem:
    """Eq. (11) with a low-rank kernel, ``drop`` truncation, scaled like
    :class:`smolagg.pbe.PBESystem` (u = n/n_s, s = t Γ_s n_s, last state: lost primaries)."""

    kernel: LowRankKernel
    n_init: np.ndarray
    threads: int = 2
    n_scale: float = field(init=False)
    rate_scale: float = field(init=False)
    nfft: int = field(init=False, default=0)

    def __post_init__(self) -> None:
        n = self.kernel.size_count
        if self.n_init.shape != (n,):
            raise ValueError(f"n_init must have shape ({n},)")
        self.sizes = np.arange(1, n + 1, dtype=float)
        self.n_scale = float(self.sizes @ self.n_init)
        p = self.n_init / self.n_init.sum()
        fp = self.kernel.factors.T @ p
        rate = float(np.sum(self.kernel.weights * fp * fp))
        if not rate > 0:
            rate = float(np.max(np.abs(self.kernel.weights))) or 1.0
        self.rate_scale = rate
        # scaled factors f_r/√Γ_s with the weights: Γ̃/Γ_s = Σ λ_r f_r f_rᵀ / Γ_s
        self.f = np.ascontiguousarray(self.kernel.factors.T / math.sqrt(rate))  # (R, N)
        self.lam = self.kernel.weights.copy()
        self.conv = _Convolver(n, self.kernel.rank, self.threads)
        self._cache: dict = {}

    @property
    def size_count(self) -> int:
        """N."""
        return self.kernel.size_count

    @property
    def n_states(self) -> int:
        """N + 1."""
        return self.size_count + 1

    @property
    def time_scale(self) -> float:
        """1/(Γ_s n_s) [s]."""
        return 1.0 / (self.rate_scale * self.n_scale)

    def initial_state(self) -> np.ndarray:
        """Scaled y(0)."""
        return np.r_[self.n_init / self.n_scale, 0.0]

    def _parts(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = self.f * u  # (R, N)
        spec = self.conv.forward(w)  # (R, N+1)
        self.nfft += self.kernel.rank
        moments = self.f @ u  # ⟨f_r, u⟩
        return w, spec, moments

    def rhs(self, y: np.ndarray, out: np.ndarray) -> None:
        """dy/ds into ``out``."""
        n = self.size_count
        u = y[:n]
        w, spec, mom = self._parts(u)
        total = np.einsum("r,rk->k", 0.5 * self.lam, spec * spec)
        conv = self.conv.inverse(total)
        self.nfft += 1
        gain = np.empty(n)
        gain[0] = 0.0
        gain[1:] = conv[: n - 1]
        loss = (self.lam * mom) @ self.f
        out[:n] = gain - u * loss
        out[n] = self._flux_past_end(w, w)
        # CVODE sets up J v at the state it has just evaluated: keep the spectra
        self._cache = {"u": np.array(u), "w": w, "spec": spec, "loss": loss}

    def _flux_past_end(self, w: np.ndarray, v: np.ndarray) -> float:
        """Σ_r λ_r Σ_i i w_r(i) Σ_{j > N−i} v_r(j): with v = w = f ⊙ u the flux of primaries
        past N, Σ_{i+j>N} i Γ̃(i, j) u_i u_j, from suffix sums in O(N R).

        In exact arithmetic it equals −Σ_A A du_A, but that sum weights the FFT round-off of
        every size by A: at N = 10⁵ before gelation (true flux ~1e-100) it read 4e-6 ± 3e-7,
        a spurious loss whose noise, through this state's error test, cut CVODE's steps to
        1e-10 s. Here only the states themselves enter."""
        suffix = np.cumsum(v[:, ::-1], axis=1)  # suffix[r, i−1] = Σ_{j ≥ N−i+1} v_r(j)
        return float(np.sum(self.lam * np.einsum("ri,ri->r", w * self.sizes, suffix)))

    def setup_jv(self, y: np.ndarray) -> None:
        """Cache the spectra of f_r ⊙ u at the linearisation point."""
        n = self.size_count
        if self._cache and np.array_equal(self._cache["u"], y[:n]):
            return
        u = np.array(y[:n])
        w, spec, mom = self._parts(u)
        self._cache = {"u": u, "w": w, "spec": spec, "loss": (self.lam * mom) @ self.f}

    def jvp(self, y: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
        """J(y) v into ``out`` (two FFT passes; uses the cache of :meth:`setup_jv`)."""
        n = self.size_count
        c = self._cache
        if not c or not np.array_equal(c["u"], y[:n]):
            self.setup_jv(y)
            c = self._cache
        u, z = c["u"], v[:n]
        wz = self.f * z
        zs = self.conv.forward(wz)
        self.nfft += self.kernel.rank
        total = np.einsum("r,rk->k", self.lam, c["spec"] * zs)
        conv = self.conv.inverse(total)
        self.nfft += 1
        dgain = np.empty(n)
        dgain[0] = 0.0
        dgain[1:] = conv[: n - 1]
        dloss = (self.lam * (self.f @ z)) @ self.f
        out[:n] = dgain - z * c["loss"] - u * dloss
        out[n] = self._flux_past_end(wz, c["w"]) + self._flux_past_end(c["w"], wz)

    def jacobian_diagonal(self, y: np.ndarray) -> np.ndarray:
        """diag J(y): −loss(A) − u_A Γ̃(A, A)/Γ_s (the gain part is strictly lower)."""
        n = self.size_count
        u = y[:n]
        loss = (self.lam * (self.f @ u)) @ self.f
        kdiag = np.einsum("r,rk,rk->k", self.lam, self.f, self.f)
        return np.r_[-loss - u * kdiag, 0.0]


@dataclass(frozen=True)
class FastPBEResult:
    """Fast solver output. n : (nt, N) [1/m³]; moments M0–M2 over 1..N [1/m³]; the rest as
    :class:`smolagg.solvers.PBEResult`; plus the kernel's ``rank`` and ``kernel_rel_error``,
    the FFT count and the FFT backend."""

    t: np.ndarray
    n: np.ndarray
    n_scale: float
    moments: np.ndarray
    mass_defect: np.ndarray
    truncation_loss: np.ndarray
    loss_time: float | None
    min_concentration: float
    rank: int
    kernel_rel_error: float
    integrator: str
    nfev: int
    nfft: int
    wall_time: float
    setup_time: float
    success: bool
    message: str
    fft_backend: str
    warnings: tuple[str, ...] = ()
    max_order: int | None = None  # the BDF order limit used (None: not BDF)


def solve_fast(
    kernel: KernelFunction | LowRankKernel,
    size_count: int,
    n0: float | None,
    t_eval: object,
    *,
    n_init: object = None,
    integrator: str = "cvode",
    rtol: float = 1e-6,
    atol: float = 1e-14,
    tol: float = 1e-12,
    max_rank: int = 48,
    threads: int | None = None,
    krylov_dim: int = 10,
    max_steps: int = 1_000_000,
    max_order: int | None = None,
) -> FastPBEResult:
    """Integrate Eq. (11) for sizes 1..N (``drop`` truncation) with the low-rank FFT method.

    Parameters
    ----------
    kernel : Γ_a(i, j) [m³/s] as a callable on arrays of sizes, or a :class:`LowRankKernel`
    size_count : N (10³ … 2²⁰)
    n0 : monodisperse start n(1) = n0 [1/m³] (or ``n_init`` of length N)
    t_eval : output times [s]
    integrator : ``"cvode"`` (BDF + GMRES, matrix-free), ``"rk45"`` or ``"dop853"`` (explicit)
    rtol, atol : tolerances (atol in units of n_s)
    tol, max_rank : low-rank truncation (ignored when a LowRankKernel is given)
    threads : FFT threads (default 1)
    max_order : highest BDF order of ``cvode`` (1 … 5). Default: 3 if Γ̃(N, 1)/Γ̃(1, 1) >
        :data:`smolagg.pbe.STIFF_RATE_SPREAD` (stiff, e.g. gelling kernels), else 5; see the
        module docstring

    The lost primaries (the last state) get the absolute tolerance N · atol: an error atol
    in n(A) near A = N is a mass error N · atol, and that is where they come from.
    """
    n = int(size_count)
    if n < 2:
        raise ValueError(f"size_count must be N >= 2, got {size_count!r}")
    t = check_output_times(t_eval)
    choice("integrator", integrator, INTEGRATORS)
    rtol = positive("rtol", rtol)
    atol = positive("atol", atol)
    if max_order is not None and not 1 <= int(max_order) <= 5:
        raise ValueError(f"max_order must be in [1, 5], got {max_order!r}")
    if n_init is not None:
        start = np.asarray(n_init, dtype=float)
        if start.shape != (n,) or np.any(start < 0) or not np.any(start > 0):
            raise ValueError(f"n_init must be >= 0, not all zero, with shape ({n},)")
    else:
        if n0 is None:
            raise ValueError("give n0 or n_init")
        start = np.zeros(n)
        start[0] = positive("n0", n0, "1/m^3")
    # one FFT thread unless asked: on a shared 2-core machine 2 threads were 50x slower at
    # N = 2^14 (measured), and only pay off for N >= 2^18 on an idle machine
    th = int(threads) if threads is not None else 1
    if not 1 <= th <= max(2, os.cpu_count() or 1):
        raise ValueError(f"threads must be in [1, {max(2, os.cpu_count() or 1)}], got {threads!r}")
    t_setup = time.perf_counter()
    if isinstance(kernel, LowRankKernel):
        lr = kernel
        if lr.size_count != n:
            raise ValueError(f"the LowRankKernel has N = {lr.size_count}, not {n}")
    else:
        lr = low_rank_kernel(kernel, n, tol=tol, max_rank=max_rank)
    system = FastPBESystem(lr, start, threads=th)
    order = None
    if integrator == "cvode":
        order = int(max_order) if max_order is not None else default_max_order(lr)
    setup = time.perf_counter() - t_setup
    s_eval = t / system.time_scale
    t0 = time.perf_counter()
    if integrator.startswith("cvode"):
        bdf = integrator == "cvode"
        y, nfev, success, message, s_loss = _cvode(
            system, s_eval, rtol, atol, krylov_dim, max_steps, bdf, order or 5
        )
    else:
        y, nfev, success, message, s_loss = _explicit(system, s_eval, rtol, atol, integrator)
    wall = time.perf_counter() - t0
    ns = system.n_scale
    nn = y[:, :n] * ns
    sizes = system.sizes
    mom = np.stack([nn.sum(axis=1), nn @ sizes, nn @ sizes**2], axis=-1)
    beyond = y[:, n]
    defect = 1.0 - (y[:, :n] @ sizes + beyond)
    loss_time = None if s_loss is None else s_loss * system.time_scale
    msgs = []
    if loss_time is not None:
        msg = (
            f"primaries lost past N = {n} passed {LOSS_WARNING_LEVEL:.0%} at t = {loss_time:.4g}; "
            f"at t_end they are {np.nanmax(beyond):.2%}: past that time the result is not the "
            "untruncated Eq. (11)'s (gelation or N too small)"
        )
        msgs.append(msg)
        warnings.warn(msg, GelationWarning, stacklevel=2)
    if not success:
        msgs.append(message)
        warnings.warn(f"{integrator}: {message}", AccuracyWarning, stacklevel=2)
    return FastPBEResult(
        t=t,
        n=nn,
        n_scale=ns,
        moments=mom,
        mass_defect=defect,
        truncation_loss=beyond,
        loss_time=loss_time,
        min_concentration=float(np.nanmin(y[:, :n])) if np.any(np.isfinite(y)) else math.nan,
        rank=lr.rank,
        kernel_rel_error=lr.max_rel_error,
        integrator=integrator,
        nfev=nfev,
        nfft=system.nfft,
        wall_time=wall,
        setup_time=setup,
        success=success,
        message=message,
        fft_backend=system.conv.backend,
        max_order=order,
        warnings=tuple(msgs),
    )


def default_max_order(kernel: LowRankKernel) -> int:
    """3 if the monomer loss rates spread by more than ``smolagg.pbe.STIFF_RATE_SPREAD``,
    else 5."""
    return bdf_order_limit(float(kernel(kernel.size_count, 1)), float(kernel(1, 1)))


def _cvode(
    system: FastPBESystem,
    s_eval: np.ndarray,
    rtol: float,
    atol: float,
    krylov_dim: int,
    max_steps: int,
    bdf: bool = True,
    max_order: int = 3,
) -> tuple[np.ndarray, int, bool, str, float | None]:
    from sksundae.cvode import CVODE, CVODEJacTimes, CVODEPrecond

    m = system.n_states
    n = m - 1
    # measured on the gelling kernel at N = 1000: block 256 took half the time of 64; a
    # Jacobi preconditioner in "non-stiff" phases (γ·max loss < 1) took 8x more evaluations
    newton = NewtonSolver(system.f, system.lam, block=256)

    def rhsfn(t: float, y: np.ndarray, yp: np.ndarray) -> None:
        system.rhs(y, yp)

    def jt_setup(t: float, y: np.ndarray, fy: np.ndarray) -> None:
        system.setup_jv(y)

    def jt_solve(t: float, y: np.ndarray, fy: np.ndarray, v: np.ndarray, jv: np.ndarray) -> None:
        system.jvp(y, v, jv)

    def psetup(t, y, yp, jok, jnew, gamma) -> None:  # sksundae signature
        if jok:
            jnew[0] = 0
        else:
            u = np.array(y[:n])
            newton.setup(u, (system.lam * (system.f @ u)) @ system.f)
            jnew[0] = 1

    def psolve(t, y, yp, rvec, zvec, gamma, delta, lr) -> None:
        z = newton.solve(rvec[:n], gamma)
        zvec[:n] = z
        # the lost-mass row of I − γJ is −γ(−A · J z) with nothing above it: exact
        du = np.empty(m)
        system.jvp(y, np.r_[z, 0.0], du)
        zvec[n] = rvec[n] + gamma * du[n]

    def eventsfn(t: float, y: np.ndarray, events: np.ndarray) -> None:
        events[0] = y[m - 1] - LOSS_WARNING_LEVEL

    eventsfn.terminal = [False]  # type: ignore[attr-defined]
    eventsfn.direction = [1]  # type: ignore[attr-defined]
    tolerances = np.full(m, atol)
    tolerances[n] = atol * n  # the lost primaries: see solve_fast
    solver = CVODE(
        rhsfn,
        method="BDF" if bdf else "Adams",
        rtol=rtol,
        atol=tolerances,
        **({"max_order": max_order} if bdf else {}),
        linsolver="gmres",
        krylov_dim=int(krylov_dim),
        jactimes=CVODEJacTimes(jt_setup, jt_solve),
        precond=CVODEPrecond(psetup, psolve, side="left"),
        max_num_steps=int(max_steps),
        constraints_idx=np.arange(m),
        constraints_type=np.ones(m, dtype=int),
        eventsfn=eventsfn,
        num_events=1,
    )
    from smolagg.solvers import solve_at_output_times

    res, y, success, msg, s_loss = solve_at_output_times(solver, system.initial_state(), s_eval)
    return y, int(res.nfev), success, msg, s_loss


def _explicit(
    system: FastPBESystem, s_eval: np.ndarray, rtol: float, atol: float, integrator: str
) -> tuple[np.ndarray, int, bool, str, float | None]:
    import scipy.integrate as si

    m = system.n_states
    count = {"n": 0}

    def fun(s: float, y: np.ndarray) -> np.ndarray:
        count["n"] += 1
        out = np.empty(m)
        system.rhs(y, out)
        return out

    def event(s: float, y: np.ndarray) -> float:
        return float(y[m - 1] - LOSS_WARNING_LEVEL)

    event.direction = 1  # type: ignore[attr-defined]
    sol = si.solve_ivp(
        fun,
        (0.0, float(s_eval[-1])),
        system.initial_state(),
        method="RK45" if integrator == "rk45" else "DOP853",
        t_eval=s_eval,
        rtol=rtol,
        atol=atol,
        events=[event],
    )
    y = np.full((s_eval.size, m), np.nan)
    y[: sol.y.shape[1]] = sol.y.T
    s_loss = float(sol.t_events[0][0]) if sol.t_events[0].size else None
    ok = bool(sol.success) and sol.y.shape[1] == s_eval.size
    return y, count["n"], ok, ("reached the last output time" if ok else sol.message), s_loss
