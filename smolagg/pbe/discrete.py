"""The discrete Smoluchowski population balance, seed Eq. (11), for sizes 1..N.

    dn(A)/dt = ½ Σ_{i+j=A} Γ_a(i, j) n(i) n(j) − n(A) Σ_{i=1}^{N} Γ_a(i, A) n(i)      (11)

with an agglomeration kernel Γ_a = ΘΓ [m³/s] (seed Eq. 12) given as a symmetric, non-negative
N×N matrix (index 0 ↔ size 1) and concentrations n(A) [1/m³].

Truncation (what happens to collisions whose product is larger than N):

``"drop"``
    the paper's choice, n(i) = 0 for i > N: the products leave the system. The primaries they
    carry are integrated as one extra state, L(t) = ∫ Φ dt with the mass flux
    Φ = ½ Σ_{i+j>N} (i + j) Γ_a(i, j) n(i) n(j) [1/(m³ s)], so that Σ A n(A) + L = n0 holds to
    the integrator's accuracy and the loss L/n0 is reported, never hidden.
``"retain"``
    an overflow bin holds every agglomerate larger than N: its number density n_> and the
    primaries it carries m_> are two extra states. Overflow agglomerates keep colliding —
    with size A at the rate Γ_a(A, N) n(A) n_> (which moves A's primaries into the bin) and with
    each other at ½ Γ_a(N, N) n_>² (which lowers n_>) — i.e. the bin is treated as agglomerates
    of size N for their collision rate, a lower bound for kernels that grow with size. Mass is
    conserved exactly: Σ A n(A) + m_> = n0.

Gelation. A kernel homogeneous of degree λ > 1 (the paper's gyration-radius kernel has
λ = 3/D_f ≈ 1.8) gels in finite time: in the untruncated system mass escapes to infinite size,
in the truncated one it shows up as a truncation loss that grows without converging in N, and
the second moment M2 blows up. :mod:`smolagg.solvers` watches the loss and warns with a
:class:`GelationWarning` once it passes 1 %.

Internally the equation is solved in scaled variables u = n/n_s, s = t Γ_s n_s with n_s = M1(0)
(the primaries' concentration) and Γ_s the initial mean kernel, so the same code serves SI
inputs of any magnitude and nondimensional ones (n0 = 1, K = 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg.blas as blas
from scipy.special import gammaln, xlogy

from smolagg import _pbe_kernels as kern
from smolagg._checks import choice, positive

TRUNCATIONS: tuple[str, ...] = ("drop", "retain")
_SYMV = blas.dsymv

#: Truncation loss (fraction of the primaries) above which a result is flagged.
LOSS_WARNING_LEVEL: float = 0.01
#: Γ(N, 1)/Γ(1, 1) above which CVODE's BDF is limited to order 3 by default. BDF4 and BDF5
#: are not A-stable, and the monomer-capture chain of a kernel whose rates spread this much
#: is stiff and strongly non-normal. Gelling gyration kernel at N = 10⁴ (spread 1e6), dense
#: path: 478 evaluations and 137 s at order 3 against 907 and 242 s at order 5, same result;
#: the fast solver's measurements are in :mod:`smolagg.fastpbe`.
STIFF_RATE_SPREAD: float = 1e4


class GelationWarning(UserWarning):
    """The truncation hides a growing mass flux (gelation or too small N): the size
    distribution past the reported time is not that of the untruncated equation."""


class AccuracyWarning(UserWarning):
    """An integrator stopped early or its result is not trustworthy."""


# ---------------------------------------------------------------------------------------------
# input checks
def check_kernel_matrix(kernel_matrix: object, name: str = "kernel_matrix") -> np.ndarray:
    """Return the kernel as a float (N, N) array; ValueError unless square with N >= 2, finite,
    non-negative and symmetric (to 1e-12 of its largest entry)."""
    k = np.asarray(kernel_matrix, dtype=float)
    if k.ndim != 2 or k.shape[0] != k.shape[1]:
        raise ValueError(f"{name} must be a square (N, N) matrix, got shape {k.shape}")
    if k.shape[0] < 2:
        raise ValueError(f"{name} must have N >= 2 sizes, got N = {k.shape[0]}")
    if not np.all(np.isfinite(k)):
        raise ValueError(f"{name} must be finite")
    if np.any(k < 0):
        raise ValueError(
            f"{name} must be non-negative (a rate constant [m^3/s]), got min {k.min():g}"
        )
    kmax = float(k.max())
    step = 512  # compare in row blocks: no N×N temporaries for large N
    for r0 in range(0, k.shape[0], step):
        block = k[r0 : r0 + step]
        if float(np.max(np.abs(block - k[:, r0 : r0 + step].T))) > 1e-12 * kmax:
            raise ValueError(f"{name} must be symmetric, Γ(i, j) = Γ(j, i)")
    return np.ascontiguousarray(k)


def check_output_times(t_eval: object, name: str = "t_eval") -> np.ndarray:
    """Output times [s]: a 1-D array of >= 1 finite values >= 0, strictly increasing, with a
    last time > 0."""
    t = np.atleast_1d(np.asarray(t_eval, dtype=float))
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"{name} must be a 1-D array of output times")
    if not np.all(np.isfinite(t)):
        raise ValueError(f"{name} must be finite")
    if t[0] < 0:
        raise ValueError(f"{name} must be >= 0 (time since the start), got {t[0]:g}")
    if t[-1] <= 0:
        raise ValueError(f"{name}: the end time t_end must be > 0, got {t[-1]:g}")
    if t.size > 1 and np.any(np.diff(t) <= 0):
        raise ValueError(f"{name} must be strictly increasing (monotone output times)")
    return t


def initial_distribution(
    size_count: int, n0: float | None = None, n_init: object = None
) -> np.ndarray:
    """n(A, 0) [1/m³] for A = 1..N: monodisperse n(1) = n0, or the given ``n_init``.

    Exactly one of ``n0`` (> 0) and ``n_init`` (length N, finite, >= 0, not all zero) is used;
    ``n_init`` wins when both are given.
    """
    if n_init is not None:
        a = np.asarray(n_init, dtype=float)
        if a.shape != (size_count,):
            raise ValueError(f"n_init must have shape ({size_count},), got {a.shape}")
        if not np.all(np.isfinite(a)) or np.any(a < 0) or not np.any(a > 0):
            raise ValueError("n_init must be finite, >= 0 and not all zero [1/m^3]")
        return a.copy()
    if n0 is None:
        raise ValueError("give n0 (monodisperse start) or n_init")
    x = positive("n0", n0, "1/m^3")
    a = np.zeros(size_count)
    a[0] = x
    return a


# ---------------------------------------------------------------------------------------------
# plain numpy references of the compiled kernels (used by the tests)
def gain_reference(kernel: np.ndarray, u: np.ndarray) -> np.ndarray:
    """½ Σ_{i+j=A} K(i, j) u(i) u(j) for A = 1..N by anti-diagonal sums (numpy reference)."""
    n = u.shape[0]
    prod = 0.5 * kernel * np.outer(u, u)
    idx = np.add.outer(np.arange(n), np.arange(n)) + 1  # index of size (i+1)+(j+1)
    full = np.bincount(idx.ravel(), weights=prod.ravel(), minlength=2 * n + 1)
    return full[:n]


def jacobian_reference(kernel: np.ndarray, u: np.ndarray) -> np.ndarray:
    """∂f_A/∂u_k of f = gain − u (K u) (numpy reference, (N, N))."""
    n = u.shape[0]
    jac = -u[:, None] * kernel - np.diag(kernel @ u)
    a, k = np.tril_indices(n, -1)
    jac[a, k] += kernel[k, a - 1 - k] * u[a - 1 - k]
    return jac


# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class PBESystem:
    """Eq. (11) in scaled variables, ready for an ODE integrator.

    State y (length ``n_states``): u = n/n_s for sizes 1..N, then for ``"drop"`` the lost
    primaries L/n_s, for ``"retain"`` the overflow number n_>/n_s and its primaries m_>/n_s.
    Scaled time s = t/``time_scale``.

    Parameters
    ----------
    kernel : Γ_a [m³/s], symmetric (N, N), index 0 ↔ size 1
    n_init : n(A, 0) [1/m³], length N
    truncation : ``"drop"`` or ``"retain"``
    """

    kernel: np.ndarray
    n_init: np.ndarray
    truncation: str = "drop"
    n_scale: float = field(init=False)
    rate_scale: float = field(init=False)
    scaled_kernel: np.ndarray = field(init=False, repr=False)
    sizes: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        k = check_kernel_matrix(self.kernel)
        choice("truncation", self.truncation, TRUNCATIONS)
        n_init = initial_distribution(k.shape[0], n_init=self.n_init)
        sizes = np.arange(1, k.shape[0] + 1, dtype=float)
        n_scale = float(sizes @ n_init)
        p = n_init / n_init.sum()
        rate = float(p @ k @ p)
        if not rate > 0:
            rate = float(k.max()) if k.max() > 0 else 1.0
        object.__setattr__(self, "kernel", k)
        object.__setattr__(self, "n_init", n_init)
        object.__setattr__(self, "n_scale", n_scale)
        object.__setattr__(self, "rate_scale", rate)
        object.__setattr__(self, "scaled_kernel", np.ascontiguousarray(k / rate))
        object.__setattr__(self, "sizes", sizes)

    # --- layout -----------------------------------------------------------------------------
    @property
    def size_count(self) -> int:
        """N, the largest resolved size."""
        return self.kernel.shape[0]

    @property
    def n_states(self) -> int:
        """Length of the state vector: N + 1 (drop) or N + 2 (retain)."""
        return self.size_count + (1 if self.truncation == "drop" else 2)

    @property
    def time_scale(self) -> float:
        """1/(Γ_s n_s) [s]: one unit of scaled time."""
        return 1.0 / (self.rate_scale * self.n_scale)

    def initial_state(self) -> np.ndarray:
        """Scaled initial state y(0)."""
        y = np.zeros(self.n_states)
        y[: self.size_count] = self.n_init / self.n_scale
        return y

    # --- the equation -----------------------------------------------------------------------
    def rhs(self, y: np.ndarray, out: np.ndarray) -> None:
        """dy/ds into ``out`` (Eq. 11 plus the truncation states, scaled)."""
        n = self.size_count
        k = self.scaled_kernel
        if self.truncation == "drop":
            if n >= kern.BLAS_FROM:
                # K is symmetric: Kᵀ is a column-major view whose upper triangle dsymv reads
                loss = _SYMV(1.0, k.T, y[:n], lower=0)
                kern.drop_rhs_given_loss(k, y, loss, out)
            else:
                kern.drop_rhs(k, y, out)
            return
        u = y[:n]
        loss = k @ u
        gain = np.empty(n)
        kern.coagulation_gain(k, u, gain)
        du = gain - u * loss
        out[:n] = du
        # primaries leaving the resolved range: Σ A (u loss − gain) ≥ 0
        flux = float(self.sizes @ (u * loss) - self.sizes @ gain)
        o = y[n]
        kn = k[:, n - 1]
        absorbed = u * kn * o
        out[:n] -= absorbed
        # new overflow agglomerates = all collisions − those landing inside 1..N
        out[n] = 0.5 * float(u @ loss) - float(gain.sum()) - 0.5 * k[n - 1, n - 1] * o * o
        out[n + 1] = flux + float(self.sizes @ absorbed)

    def jacobian(self, y: np.ndarray, out: np.ndarray) -> None:
        """Dense ∂(dy/ds)/∂y into ``out`` (n_states × n_states), analytic."""
        n = self.size_count
        k = self.scaled_kernel
        u = np.ascontiguousarray(y[:n])
        loss = k @ u
        block = out[:n, :n]
        kern.coagulation_jacobian(k, u, loss, block)
        out[n:, :] = 0.0
        out[:n, n:] = 0.0
        if self.truncation == "drop":
            # d/dt of Σ A u + L is zero: the L row is −sizes · (block)
            out[n, :n] = -(self.sizes @ block)
        else:
            o = y[n]
            kn = k[:, n - 1]
            gain_part = block + u[:, None] * k + np.diag(loss)  # ∂gain/∂u
            flux_row = -(self.sizes @ block)
            block[np.diag_indices(n)] -= kn * o
            out[:n, n] = -u * kn
            out[n, :n] = loss - gain_part.sum(axis=0)
            out[n, n] = -k[n - 1, n - 1] * o
            out[n + 1, :n] = flux_row + o * self.sizes * kn
            out[n + 1, n] = float(self.sizes @ (u * kn))

    def jvp(self, y: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
        """Jacobian-vector product J(y) v into ``out`` without forming J (O(N²))."""
        n = self.size_count
        k = self.scaled_kernel
        u = y[:n]
        w = v[:n]
        loss = k @ u
        dloss = k @ w
        dgain = np.empty(n)
        kern.coagulation_gain_tangent(k, np.ascontiguousarray(u), np.ascontiguousarray(w), dgain)
        du = dgain - w * loss - u * dloss
        out[:n] = du
        dflux = -float(self.sizes @ du)
        if self.truncation == "drop":
            out[n] = dflux
        else:
            o, do = y[n], v[n]
            kn = k[:, n - 1]
            dabs = w * kn * o + u * kn * do
            out[:n] -= dabs
            out[n] = float(w @ loss) - float(dgain.sum()) - k[n - 1, n - 1] * o * do
            out[n + 1] = dflux + float(self.sizes @ dabs)

    def jacobian_diagonal(self, y: np.ndarray) -> np.ndarray:
        """diag J(y), for Jacobi preconditioning (the gain part is strictly lower triangular)."""
        n = self.size_count
        k = self.scaled_kernel
        u = y[:n]
        d = np.zeros(self.n_states)
        d[:n] = -(k @ u) - u * np.diag(k)
        if self.truncation == "retain":
            d[:n] -= k[:, n - 1] * y[n]
            d[n] = -k[n - 1, n - 1] * y[n]
        return d

    # --- diagnostics ------------------------------------------------------------------------
    def beyond(self, y: np.ndarray) -> np.ndarray:
        """Primaries beyond N, scaled (lost for drop, in the overflow bin for retain)."""
        y = np.atleast_2d(y)
        n = self.size_count
        return y[:, n] if self.truncation == "drop" else y[:, n + 1]

    def mass_defect(self, y: np.ndarray) -> np.ndarray:
        """1 − (Σ A u + beyond): the integrator's violation of mass conservation [-]."""
        y = np.atleast_2d(y)
        n = self.size_count
        return 1.0 - (y[:, :n] @ self.sizes + self.beyond(y))


def moments(n: np.ndarray, orders: tuple[int, ...] = (0, 1, 2)) -> np.ndarray:
    """Moments M_k = Σ_A A^k n(A) [1/m³] of a discrete distribution (..., N) for sizes 1..N."""
    n = np.asarray(n, dtype=float)
    sizes = np.arange(1, n.shape[-1] + 1, dtype=float)
    return np.stack([n @ sizes**p for p in orders], axis=-1)


def constant_kernel_solution(sizes: np.ndarray, tau: object, n0: float = 1.0) -> np.ndarray:
    """Exact n(A, t) [1/m³] of Eq. (11) with Γ = K, monodisperse start, τ = K n0 t:
    n(A)/n0 = (τ/2)^{A−1} / (1 + τ/2)^{A+1}. ``tau`` (…, 1) broadcasts against ``sizes``."""
    a = np.asarray(sizes, dtype=float)
    h = 0.5 * np.asarray(tau, dtype=float)
    return n0 * np.exp(xlogy(a - 1.0, h) - (a + 1.0) * np.log1p(h))


def additive_kernel_solution(sizes: np.ndarray, tau: float, n0: float = 1.0) -> np.ndarray:
    """Exact n(A, t) [1/m³] for Γ = b (i + j), monodisperse start, τ = b n0 t:
    n(A)/n0 = e^{−τ} (A T)^{A−1} e^{−A T} / A!, T = 1 − e^{−τ}."""
    a = np.asarray(sizes, dtype=float)
    big_t = -math.expm1(-tau)
    logn = -tau + xlogy(a - 1, a * big_t) - a * big_t - gammaln(a + 1)
    return n0 * np.exp(logn)


def product_kernel_solution(sizes: np.ndarray, tau: float, n0: float = 1.0) -> np.ndarray:
    """Exact n(A, t) [1/m³] for Γ = b i j, monodisperse start, τ = b n0 t < 1 (pre-gelation):
    n(A)/n0 = (A τ)^{A−1} e^{−A τ} / (A · A!)."""
    if not 0 <= tau < 1:
        raise ValueError(f"tau must be in [0, 1) (before gelation), got {tau!r}")
    a = np.asarray(sizes, dtype=float)
    if tau == 0:
        return n0 * (a == 1).astype(float)
    logn = (a - 1) * np.log(a * tau) - a * tau - np.log(a) - gammaln(a + 1)
    return n0 * np.exp(logn)


def bdf_order_limit(gamma_n1: float, gamma_11: float) -> int:
    """Default highest BDF order for a kernel with Γ(N, 1) = ``gamma_n1`` and Γ(1, 1) =
    ``gamma_11`` [m³/s]: 3 if their ratio exceeds :data:`STIFF_RATE_SPREAD`, else 5."""
    spread = abs(gamma_n1 / gamma_11) if gamma_11 != 0 else math.inf
    return 3 if not spread <= STIFF_RATE_SPREAD else 5
