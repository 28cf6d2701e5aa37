"""Fast discrete Smoluchowski solver for 10³ … 2²⁰ sizes: low-rank kernel + FFT convolutions.

With a symmetric low-rank approximation of the agglomeration kernel (seed Eq. 12),

    Γ_a(i, j) ≈ Σ_{r=1}^{R} λ_r f_r(i) f_r(j),

seed Eq. (11) becomes, with w_r = f_r ⊙ n,

    gain(A) = ½ Σ_r λ_r (w_r ∗ w_r)(A),     loss(A) = n(A) Σ_r λ_r f_r(A) ⟨f_r, n⟩,

i.e. R real FFTs of length 2N and one inverse per evaluation (the spectra are summed before the
inverse): O(N R log N) instead of O(N²). Gain and loss use the *same* approximate kernel, so
the number of primaries is conserved exactly up to the flux past N (``drop`` truncation,
integrated as an extra state as in :mod:`smolagg.pbe.discrete`).

The factors come from :func:`smolagg.pbe.lowrank_kernel.low_rank_kernel` (cross
approximation on the diagonally scaled kernel, accuracy measured on sampled pairs).

Integrators (:data:`smolagg.pbe.solvers.METHODS`): ``cvode`` (default), CVODE BDF with GMRES,
matrix-free Jacobian-vector products through the same FFTs, preconditioned by the exact
inverse of I − γJ: its lower-triangular part (gain and loss; :class:`~smolagg.pbe.newton.
LowerSolver`, O(N R log² N)) plus the rank-R rest by the Woodbury identity
(:class:`~smolagg.pbe.newton.NewtonSolver`), so that GMRES converges in one iteration; every state
carries CVODE's non-negativity constraint (on the gelling kernel at N = 10⁴ this also cut the
evaluations from 1570 to 934). This is what keeps gelling kernels affordable (at N = 1000
the triangular part alone took 1.3k evaluations, against 62k with a Jacobi preconditioner
and 68k with RK45). ``cvode-adams``, and
``rk45``/``dop853`` (scipy's error-controlled explicit methods), are cheaper for non-stiff
kernels such as the constant one (``dop853`` is the fastest there). The transforms use
measured FFTW plans whose wisdom persists on disk (:mod:`smolagg.fftplan`). Keep ``atol`` ≥ 1e-14:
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
  a monomer bath spread by more than :data:`smolagg.pbe.system.STIFF_RATE_SPREAD`, Γ̃(N, 1)/Γ̃(1, 1)
  > 10⁴, and 5 otherwise (``dop853`` is faster still for smooth kernels). Measured evaluations,
  order 3 against 5: gyration kernel, spread 1.7e4 at N = 1000, 932 against 1021; spread
  7e4 at N = 3000, 826 against 1789; ZWW paper kernel, spread 2e3 at N = 1000, 646 against
  520.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from smolagg.fftplan import RealConvolutionPlan
from smolagg.pbe import numba_kernels as kern
from smolagg.pbe.lowrank_kernel import (
    KernelFunction,
    LowRankKernel,
    check_size_count,
    low_rank_kernel,
)
from smolagg.pbe.newton import LowerSolver, LowRankPreconditioner, NewtonSolver
from smolagg.pbe.result import PBEResult
from smolagg.pbe.solvers import check_solver_options, integrate
from smolagg.pbe.system import (
    ScaledSystem,
    bdf_order_limit,
    check_output_times,
    initial_distribution,
)

__all__ = [
    "INTEGRATORS",
    "FastPBESystem",
    "LowRankKernel",
    "LowerSolver",
    "NewtonSolver",
    "default_max_order",
    "low_rank_kernel",
    "solve_fast",
]

#: The methods of :data:`smolagg.pbe.solvers.METHODS` that need no dense Jacobian.
INTEGRATORS: tuple[str, ...] = ("cvode", "cvode-adams", "cvode-krylov", "rk45", "dop853")


@dataclass(eq=False)
class FastPBESystem(ScaledSystem):
    """Eq. (11) with a low-rank kernel, ``drop`` truncation, scaled like
    :class:`smolagg.pbe.discrete.PBESystem` (:mod:`smolagg.pbe.system`; the last state: the
    lost primaries). FFTs through :class:`smolagg.fftplan.RealConvolutionPlan`."""

    kernel: LowRankKernel
    n_init: np.ndarray
    threads: int = 1
    planner_effort: str = "auto"
    n_scale: float = field(init=False)
    rate_scale: float = field(init=False)
    nfft: int = field(init=False, default=0)

    def __post_init__(self) -> None:
        n = self.kernel.size_count
        if self.n_init.shape != (n,):
            raise ValueError(f"n_init must have shape ({n},)")
        p = self.n_init / self.n_init.sum()
        fp = self.kernel.factors.T @ p
        mean_rate = float(np.sum(self.kernel.weights * fp * fp))
        max_rate = float(np.max(np.abs(self.kernel.weights)))
        self._set_scaling(np.arange(1.0, n + 1), self.n_init, mean_rate, max_rate)
        # scaled factors f_r/√Γ_s with the weights: Γ̃/Γ_s = Σ λ_r f_r f_rᵀ / Γ_s
        self.f = np.ascontiguousarray(self.kernel.factors.T / math.sqrt(self.rate_scale))
        self.lam = self.kernel.weights.copy()
        self.conv = RealConvolutionPlan(n, self.kernel.rank, self.threads, self.planner_effort)
        self._cache: dict = {}

    @property
    def rate_spread(self) -> float:
        """Γ̃(N, 1)/Γ̃(1, 1)."""
        k11 = float(self.kernel(1, 1))
        return float(self.kernel(self.size_count, 1)) / k11 if k11 != 0 else math.inf

    def absolute_tolerance(self, atol: float) -> np.ndarray:
        """``atol`` on every size, N · atol on the lost primaries: an error atol in n(A) near
        A = N is a mass error N · atol, and that is where they come from."""
        tol = np.full(self.n_states, atol)
        tol[-1] = atol * self.size_count
        return tol

    def newton_preconditioner(self) -> LowRankPreconditioner:
        """The exact inverse of I − γJ (:class:`~smolagg.pbe.newton.LowRankPreconditioner`)."""
        return LowRankPreconditioner(self)

    def loss_rates(self, u: np.ndarray) -> np.ndarray:
        """(Γ̃ u)/Γ_s, the scaled loss rate of every size."""
        return (self.lam * (self.f @ u)) @ self.f

    def _parts(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = self.f * u  # (R, N)
        spec = self.conv.forward(w)  # (R, N+1)
        self.nfft += self.kernel.rank
        moments = self.f @ u  # ⟨f_r, u⟩
        return w, spec, moments

    def rhs(self, y: np.ndarray, out: np.ndarray) -> None:
        """dy/ds into ``out``, in the plan's buffers (no N-sized temporaries but the loss)."""
        n = self.size_count
        u = y[:n]
        w = self.conv.rows
        np.multiply(self.f, u, out=w)
        spec = self.conv.transform_rows()
        self.nfft += self.kernel.rank
        kern.spectra_product_sum(0.5 * self.lam, spec, spec, self.conv.spectrum)
        conv = self.conv.transform_spectrum()
        self.nfft += 1
        coef = self.lam * (self.f @ u)
        kern.shifted_gain_minus_loss(conv, self.conv.inverse_scale, u, self.f, coef, out)
        out[n] = self._flux_past_end(w, w)

    def _flux_past_end(self, w: np.ndarray, v: np.ndarray) -> float:
        """Σ_r λ_r Σ_i i w_r(i) Σ_{j > N−i} v_r(j): with v = w = f ⊙ u the flux of primaries
        past N, Σ_{i+j>N} i Γ̃(i, j) u_i u_j, from suffix sums in O(N R).

        In exact arithmetic it equals −Σ_A A du_A, but that sum weights the FFT round-off of
        every size by A: at N = 10⁵ before gelation (true flux ~1e-100) it read 4e-6 ± 3e-7,
        a spurious loss whose noise, through this state's error test, cut CVODE's steps to
        1e-10 s. Here only the states themselves enter."""
        return float(kern.flux_past_end(self.lam, w, v))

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
        total = np.empty(zs.shape[1], dtype=complex)
        kern.spectra_product_sum(self.lam, c["spec"], zs, total)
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
    planner_effort: str = "auto",
    progress: bool = False,
) -> PBEResult:
    """Integrate Eq. (11) for sizes 1..N (``drop`` truncation) with the low-rank FFT method.

    Parameters
    ----------
    kernel : Γ_a(i, j) [m³/s] as a callable on arrays of sizes, or a :class:`LowRankKernel`
    size_count : N (10³ … 2²⁰)
    n0 : monodisperse start n(1) = n0 [1/m³] (or ``n_init`` of length N)
    t_eval : output times [s]
    integrator : one of :data:`INTEGRATORS`: ``"cvode"`` (BDF + GMRES, matrix-free, exact
        Newton preconditioner), ``"cvode-adams"``, ``"cvode-krylov"`` (Jacobi
        preconditioner), ``"rk45"`` or ``"dop853"`` (explicit)
    rtol, atol : tolerances (atol in units of n_s; N · atol on the lost primaries)
    tol, max_rank : low-rank truncation (ignored when a LowRankKernel is given)
    threads : FFT threads (default 1)
    krylov_dim : GMRES subspace of the ``cvode`` methods
    max_order : highest BDF order of ``cvode`` (1 … 5). Default: 3 if Γ̃(N, 1)/Γ̃(1, 1) >
        :data:`smolagg.pbe.system.STIFF_RATE_SPREAD` (stiff, e.g. gelling kernels), else 5;
        see the module docstring
    planner_effort : FFTW planner flag of the transforms, or ``"auto"`` (default): measured
        plans from the wisdom, measured and stored for long transforms without wisdom
        (:class:`smolagg.fftplan.RealConvolutionPlan`)
    progress : show a tqdm bar over the simulated time (N = 4096 and more take minutes)

    Returns
    -------
    PBEResult
        with ``scheme = "low-rank"``, the kernel's ``rank`` and ``kernel_rel_error``, the
        FFT count ``nfft`` and ``fft_backend``.
    """
    n = check_size_count(size_count)
    t = check_output_times(t_eval)
    rtol, atol = check_solver_options(
        integrator,
        rtol,
        atol,
        max_steps,
        max_order,
        INTEGRATORS,
        name="integrator",
        progress=progress,
    )
    start = initial_distribution(n, n0=n0, n_init=n_init)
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
    system = FastPBESystem(lr, start, threads=th, planner_effort=planner_effort)
    setup = time.perf_counter() - t_setup
    res = integrate(
        system,
        t,
        integrator,
        rtol,
        atol,
        max_steps,
        max_order=max_order,
        progress=progress,
        solver_options={"krylov_dim": int(krylov_dim)},
        scheme="low-rank",
        setup_time=setup,
        rank=lr.rank,
        kernel_rel_error=lr.max_rel_error,
        fft_backend=system.conv.backend,
    )
    return dataclasses.replace(res, nfft=system.nfft)


def default_max_order(kernel: LowRankKernel) -> int:
    """3 if the monomer loss rates spread by more than
    :data:`smolagg.pbe.system.STIFF_RATE_SPREAD`, else 5."""
    return bdf_order_limit(float(kernel(kernel.size_count, 1)), float(kernel(1, 1)))
