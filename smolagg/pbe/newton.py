"""The exact Newton solve of the low-rank Smoluchowski equation (:mod:`smolagg.pbe.lowrank`).

With Γ̃ = Fᵀ Λ F of rank R, the Jacobian of seed Eq. (11) in scaled variables is
J = G_L − diag(loss) − diag(u) Γ̃, with the gain part G_L strictly lower triangular (a gain
only feeds larger sizes). :class:`LowerSolver` inverts the lower-triangular part
I + γ diag(loss) − γ G_L in O(N R log² N); :class:`NewtonSolver` adds the rank-R rest by the
Woodbury identity; :class:`LowRankPreconditioner` is the system's preconditioner for CVODE's
GMRES (:mod:`smolagg.pbe.cvode`), so that one Krylov iteration per Newton iteration suffices.
"""

from __future__ import annotations

import numpy as np
import scipy.fft as sfft

from smolagg.pbe import numba_kernels as kern

__all__ = ["LowRankPreconditioner", "LowerSolver", "NewtonSolver"]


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


class LowRankPreconditioner:
    """The :class:`~smolagg.pbe.system.NewtonPreconditioner` of a low-rank system: the exact
    (I − γJ)⁻¹ of :class:`NewtonSolver` on the sizes, and the lost-primaries row, which has
    nothing above it, by one more J·v. Measured on the gelling kernel at N = 1000: block 256
    took half the time of 64; a Jacobi preconditioner in "non-stiff" phases (γ·max loss < 1)
    took 8x more evaluations."""

    def __init__(self, system, block: int = 256) -> None:
        self.system = system
        self.newton = NewtonSolver(system.f, system.lam, block=block)

    def setup(self, y: np.ndarray) -> None:
        """Linearise at the scaled state y."""
        n = self.system.size_count
        u = np.array(y[:n])
        self.newton.setup(u, self.system.loss_rates(u))

    def solve(self, y: np.ndarray, r: np.ndarray, gamma: float, out: np.ndarray) -> None:
        """out = (I − γJ)⁻¹ r."""
        n = self.system.size_count
        z = self.newton.solve(r[:n], gamma)
        out[:n] = z
        # the lost-mass row of I − γJ is −γ(−A · J z) with nothing above it: exact
        du = np.empty(n + 1)
        self.system.jvp(y, np.r_[z, 0.0], du)
        out[n] = r[n] + gamma * du[n]
