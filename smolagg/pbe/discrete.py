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
the second moment M2 blows up. :func:`smolagg.pbe.result.make_result` watches the loss and warns
with a :class:`~smolagg.pbe.result.GelationWarning` once it passes 1 %.

Breakage (optional, :mod:`smolagg.pbe.breakage`): collision-induced and spontaneous binary
breakage of agglomerates adds −r(i) n(i) + Σ_{A>i} (2/(A − 1)) r(A) n(A) to dn(i)/dt. It
conserves mass inside 1..N and is offered with the ``"drop"`` truncation.

Internally the equation is solved in the scaled variables of :mod:`smolagg.pbe.system`
(u = n/n_s, s = t Γ_s n_s with n_s = M1(0) and Γ_s the initial mean kernel).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg.blas as blas

from smolagg._checks import choice
from smolagg.pbe import numba_kernels as kern
from smolagg.pbe.breakage import Breakage, ScaledBreakage
from smolagg.pbe.result import PBEResult
from smolagg.pbe.solvers import (
    DEFAULT_ATOL,
    DEFAULT_MAX_STEPS,
    DEFAULT_RTOL,
    check_solver_options,
    integrate,
)
from smolagg.pbe.system import ScaledSystem, check_output_times, initial_distribution

__all__ = [
    "TRUNCATIONS",
    "PBESystem",
    "check_kernel_matrix",
    "gain_reference",
    "jacobian_reference",
    "solve_pbe",
]

TRUNCATIONS: tuple[str, ...] = ("drop", "retain")
_SYMV = blas.dsymv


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
class PBESystem(ScaledSystem):
    """Eq. (11) in scaled variables, ready for an ODE integrator.

    State y (length ``n_states``): u = n/n_s for sizes 1..N, then for ``"drop"`` the lost
    primaries L/n_s, for ``"retain"`` the overflow number n_>/n_s and its primaries m_>/n_s.
    Scaled time s = t/``time_scale`` (:class:`~smolagg.pbe.system.ScaledSystem`).

    Parameters
    ----------
    kernel : Γ_a [m³/s], symmetric (N, N), index 0 ↔ size 1
    n_init : n(A, 0) [1/m³], length N
    truncation : ``"drop"`` or ``"retain"``
    breakage : optional :class:`~smolagg.pbe.breakage.Breakage` (``"drop"`` only)
    """

    kernel: np.ndarray
    n_init: np.ndarray
    truncation: str = "drop"
    breakage: Breakage | None = None
    scaled_breakage: ScaledBreakage | None = field(init=False, repr=False)
    n_scale: float = field(init=False)
    rate_scale: float = field(init=False)
    scaled_kernel: np.ndarray = field(init=False, repr=False)
    sizes: np.ndarray = field(init=False, repr=False)

    dense_jacobian = True

    def __post_init__(self) -> None:
        k = check_kernel_matrix(self.kernel)
        choice("truncation", self.truncation, TRUNCATIONS)
        n_init = initial_distribution(k.shape[0], n_init=self.n_init)
        p = n_init / n_init.sum()
        self._set_scaling(np.arange(1.0, k.shape[0] + 1), n_init, p @ k @ p, k.max())
        object.__setattr__(self, "kernel", k)
        object.__setattr__(self, "scaled_kernel", np.ascontiguousarray(k / self.rate_scale))
        scaled = None
        if self.breakage is not None and self.breakage.active:
            if self.truncation != "drop":
                raise ValueError(
                    "breakage is offered with truncation = 'drop' only "
                    f"(got truncation = {self.truncation!r})"
                )
            scaled = self.breakage.scaled(k.shape[0], self.rate_scale, self.n_scale)
        object.__setattr__(self, "scaled_breakage", scaled)

    @property
    def extra_states(self) -> int:  # type: ignore[override]
        """1 (drop: the lost primaries) or 2 (retain: overflow number and primaries)."""
        return 1 if self.truncation == "drop" else 2

    @property
    def loss_phrase(self) -> str:
        """Where the primaries past N go."""
        where = "lost past N" if self.truncation == "drop" else "in the overflow bin past N"
        return f"{where} = {self.size_count}"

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
            if self.scaled_breakage is not None:  # mass-conserving: the L state is unchanged
                self.scaled_breakage.add_rhs(y[:n], out[:n])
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
            if self.scaled_breakage is not None:  # Σ A (breakage) = 0: the L row is unchanged
                self.scaled_breakage.add_jacobian(u, block)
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
            if self.scaled_breakage is not None:
                self.scaled_breakage.add_jvp(np.ascontiguousarray(u), w, out[:n])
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
        if self.scaled_breakage is not None:
            d[:n] += self.scaled_breakage.diagonal(np.ascontiguousarray(u))
        return d


def solve_pbe(
    kernel_matrix: object,
    n0: float | None,
    t_eval: object,
    *,
    method: str = "cvode",
    truncation: str = "drop",
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    n_init: object = None,
    estimate_error: bool = False,
    max_steps: int = DEFAULT_MAX_STEPS,
    max_order: int | None = None,
    progress: bool = False,
    breakage: Breakage | None = None,
) -> PBEResult:
    """Integrate the discrete Smoluchowski equation, seed Eq. (11), for sizes 1..N.

    Parameters
    ----------
    kernel_matrix : Γ_a(i, j) [m³/s], symmetric non-negative (N, N), N >= 2, index 0 ↔ size 1
        (seed Eq. 12: include the sticking probability Θ)
    n0 : monomer concentration n(1, 0) [1/m³] of a monodisperse start (ignored if n_init given)
    t_eval : output times [s], strictly increasing, >= 0, last > 0
    method : a key of :data:`smolagg.pbe.solvers.METHODS` (default ``"cvode"``)
    truncation : ``"drop"`` (the paper) or ``"retain"`` (overflow bin), see the module docstring
    rtol : relative tolerance; atol : absolute tolerance in units of n_s = Σ A n(A, 0)
    n_init : n(A, 0) [1/m³], length N, instead of the monodisperse start
    estimate_error : also solve at 10× tighter tolerances and report the difference
    max_steps : total internal step limit
    max_order : highest BDF order of the ``cvode`` BDF methods (1 … 5); default: 3 for stiff
        kernels, Γ(N, 1)/Γ(1, 1) > :data:`smolagg.pbe.system.STIFF_RATE_SPREAD`, else 5
    progress : show a tqdm bar over the simulated time (for long solves)
    breakage : collision-induced and spontaneous breakage of agglomerates
        (:class:`~smolagg.pbe.breakage.Breakage`, SI; with ``truncation = "drop"``)

    Returns
    -------
    PBEResult
        Issues :class:`~smolagg.pbe.result.GelationWarning` when the primaries beyond N pass
        1 % and :class:`~smolagg.pbe.result.AccuracyWarning` when the integrator stops early.

    Any consistent units work, e.g. nondimensional n0 = 1, K = 1, t = τ.
    """
    kernel = check_kernel_matrix(kernel_matrix)
    n_start = initial_distribution(kernel.shape[0], n0=n0, n_init=n_init)
    t = check_output_times(t_eval)
    rtol, atol = check_solver_options(method, rtol, atol, max_steps, max_order, progress=progress)
    t0 = time.perf_counter()
    system = PBESystem(kernel, n_start, truncation, breakage)
    setup = time.perf_counter() - t0
    return integrate(
        system,
        t,
        method,
        rtol,
        atol,
        max_steps,
        max_order=max_order,
        progress=progress,
        estimate_error=estimate_error,
        setup_time=setup,
    )
