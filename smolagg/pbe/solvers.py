"""Stiff integrators for the discrete Smoluchowski equation and their common result.

A small name → class registry (:data:`METHODS`, as in ``scipy.integrate``) so that every
integrator can be selected by name and covered by the same tests:

``cvode`` (default)
    SUNDIALS CVODE, variable-order BDF, through scikit-sundae, with the analytic dense
    Jacobian of :class:`smolagg.pbe.PBESystem`, non-negativity constraints on every state and
    no practical step limit. Below 100 states the Newton systems use SUNDIALS' dense LU; from
    100 on CVODE's GMRES with J v from the stored analytic J and the lower triangle of I − γJ
    as preconditioner (BLAS forward substitution, O(N²); see :class:`CVODESolver`). BDF
    order ≤ 3 for stiff kernels, Γ(N, 1)/Γ(1, 1) > 10⁴ (:data:`smolagg.pbe.STIFF_RATE_SPREAD`:
    at N = 10⁴ on the gelling kernel it halved the run), else ≤ 5. CVODE's internal step
    count is not exposed by scikit-sundae 1.2 in this mode: ``nsteps`` = −1.
``cvode-krylov``
    CVODE BDF with GMRES, analytic matrix-free Jacobian-vector products and a Jacobi
    preconditioner: no N×N Jacobian is formed or factorised (for large N).
``bdf``, ``radau``, ``lsoda``
    ``scipy.integrate`` with the analytic Jacobian.
``bdf-fd``
    scipy BDF with its own finite-difference Jacobian: the plain baseline of the benchmark.

:func:`solve_pbe` is the entry point; it returns a frozen :class:`PBEResult`.

Error estimate. Every integrator controls a local error per step (rtol, atol), which bounds
neither the global error nor the truncation error. With ``estimate_error=True`` the problem is
solved a second time at 10× tighter ``rtol`` and ``atol`` with the same method and
``error_estimate`` is max |n − n_ref|/n_s over all output times and sizes (n_s = Σ A n(A, 0)),
i.e. an estimate of the global integration error of the returned solution in units of the
primaries' concentration. It says nothing about the truncation error, which is reported
separately (``truncation_loss``).
"""

from __future__ import annotations

import abc
import logging
import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.integrate as si
from scipy.optimize import brentq

from smolagg._checks import choice, positive
from smolagg.pbe import (
    LOSS_WARNING_LEVEL,
    AccuracyWarning,
    GelationWarning,
    PBESystem,
    bdf_order_limit,
    check_kernel_matrix,
    check_output_times,
    initial_distribution,
    moments,
)

log = logging.getLogger(__name__)

#: Default relative tolerance and absolute tolerance (in units of n_s = Σ A n(A, 0)).
DEFAULT_RTOL: float = 1e-8
DEFAULT_ATOL: float = 1e-14
#: Total internal step limit of one solve.
DEFAULT_MAX_STEPS: int = 1_000_000


@dataclass(frozen=True)
class RawSolution:
    """What an integrator returns, in the scaled variables of :class:`PBESystem`."""

    s: np.ndarray
    y: np.ndarray
    nfev: int
    njev: int
    nsteps: int
    success: bool
    message: str
    s_loss: float | None  # scaled time when the beyond-N primaries pass LOSS_WARNING_LEVEL


class PBESolver(abc.ABC):
    """Base class: integrate a :class:`PBESystem` from s = 0 to the output times.

    Subclasses implement :meth:`_solve`; :meth:`solve` is the public call.
    """

    name: str = ""
    uses_jacobian: bool = True

    def __init__(self, system: PBESystem, rtol: float, atol: float, max_steps: int) -> None:
        self.system = system
        self.rtol = rtol
        # a system may weight the absolute tolerance per state (e.g. by the mass it carries)
        weights = getattr(system, "absolute_tolerance", None)
        self.atol = weights(atol) if weights is not None else atol
        self.max_steps = max_steps
        self.nfev = 0
        self.njev = 0

    def solve(self, s_eval: np.ndarray) -> RawSolution:
        """Integrate to every scaled output time ``s_eval`` (increasing, s_eval[-1] > 0)."""
        return self._solve(np.asarray(s_eval, dtype=float))

    @abc.abstractmethod
    def _solve(self, s_eval: np.ndarray) -> RawSolution:
        """Integrate in scaled time; return the states at ``s_eval``."""

    # shared callbacks ------------------------------------------------------------------------
    def _fun(self, s: float, y: np.ndarray) -> np.ndarray:
        self.nfev += 1
        out = np.empty_like(y)
        self.system.rhs(y, out)
        return out

    def _jac(self, s: float, y: np.ndarray) -> np.ndarray:
        self.njev += 1
        out = np.empty((y.size, y.size))
        self.system.jacobian(y, out)
        return out


def solve_at_output_times(solver, y0: np.ndarray, s_eval: np.ndarray):
    """Run a scikit-sundae CVODE ``solver`` from s = 0 with output exactly at ``s_eval``.

    CVODE starts at tspan[0] and returns exact outputs only for more than two times, so s = 0
    is prepended (and a midpoint added) when needed and removed again. Returns (raw result,
    y (len(s_eval), m) with NaN rows past a failure, success, message, time of the first event
    or None).
    """
    m = y0.size
    tspan = s_eval if s_eval[0] == 0.0 else np.concatenate(([0.0], s_eval))
    extra = 0
    if tspan.size == 2:
        tspan = np.array([0.0, 0.5 * tspan[1], tspan[1]])
        extra = 1
    res = solver.solve(tspan, y0)
    y = np.full((tspan.size, m), np.nan)
    got = np.asarray(res.y, dtype=float).reshape(-1, m)[: tspan.size]
    y[: got.shape[0]] = got
    if extra:
        y = y[[0, 2]]
    if s_eval[0] != 0.0:
        y = y[1:]
    success = bool(res.success) and got.shape[0] == tspan.size
    message = "reached the last output time" if success else f"CVODE: {res.message}"
    s_event = None
    if res.t_events is not None and np.size(res.t_events):
        s_event = float(np.ravel(res.t_events)[0])
    return res, y, success, message, s_event


class CVODESolver(PBESolver):
    """SUNDIALS CVODE BDF with the analytic dense Jacobian (scikit-sundae)."""

    name = "cvode"

    #: From this many states on, the Newton systems (I − γJ) x = r go through CVODE's GMRES
    #: with the analytic dense J: J v from the stored J and, as preconditioner, the lower
    #: triangle of I − γJ (exact for the gain part, which only feeds larger sizes) solved by
    #: forward substitution, or its full LU (``preconditioner = "lu"``). Measured at N = 1000
    #: on the gelling kernel: triangular 0.9 s, LU 2 s, SUNDIALS' dense LU 6.4 s
    #: (scikit-sundae's "lapackdense" was slower than its "dense").
    krylov_from: int = 100
    preconditioner: str = "triangular"
    #: Relative change of γ (step size × BDF coefficient) that triggers a new preconditioner.
    refactor_band: float = 1.0

    #: Highest BDF order; None: :func:`smolagg.pbe.bdf_order_limit` of the kernel's spread
    #: Γ(N, 1)/Γ(1, 1) (3 for stiff, e.g. gelling, kernels; else 5).
    max_order: int | None = None

    def bdf_max_order(self) -> int:
        """The BDF order limit this solve uses."""
        if self.max_order is not None:
            return int(self.max_order)
        k = self.system.kernel
        return bdf_order_limit(float(k[-1, 0]), float(k[0, 0]))

    def _options(self) -> dict:
        system = self.system
        if system.n_states < self.krylov_from:

            def jacfn(t: float, y: np.ndarray, yp: np.ndarray, jj: np.ndarray) -> None:
                system.jacobian(y, jj)

            return {"linsolver": "dense", "jacfn": jacfn}
        return self._krylov_dense_options()

    def _krylov_dense_options(self) -> dict:
        import scipy.linalg as sl
        from sksundae.cvode import CVODEJacTimes, CVODEPrecond

        system = self.system
        m = system.n_states
        store: dict = {"J": np.zeros((m, m)), "gamma": math.nan, "P": None}
        eye = np.eye(m)
        triangular = self.preconditioner == "triangular"

        def factor(gamma: float) -> None:
            if triangular:
                p = store.get("buf")
                if p is None:  # single precision: a preconditioner needs no more
                    p = store["buf"] = np.empty((m, m), dtype=np.float32)
                np.multiply(store["J"], -gamma, out=p, casting="same_kind")
                p[np.diag_indices(m)] += 1.0
                store["P"] = p  # only the lower triangle is read
            else:
                store["P"] = sl.lu_factor(eye - gamma * store["J"], check_finite=False)
            store["gamma"] = gamma

        def psetup(t, y, yp, jok, jnew, gamma) -> None:  # sksundae signature
            if jok:
                jnew[0] = 0
                if abs(gamma / store["gamma"] - 1.0) > self.refactor_band:
                    factor(gamma)
            else:
                system.jacobian(y, store["J"])
                self.njev += 1
                jnew[0] = 1
                factor(gamma)

        # BLAS level 2 (strsv on the single-precision triangle, dgemv; the Makefile pins
        # OpenBLAS to one thread): at N = 1000 0.10 ms and 0.15–0.3 ms against 0.24 ms and
        # 0.43 ms for the scalar numba loops
        trsv = sl.get_blas_funcs("trsv", dtype=np.float32)

        def psolve(t, y, yp, rvec, zvec, gamma, delta, lr) -> None:
            if triangular:
                # lower(P) z = r as upper(Pᵀ)ᵀ z = r: Pᵀ is a column-major view of P
                r32 = np.asarray(rvec, dtype=np.float32)
                zvec[:] = trsv(store["P"].T, r32, lower=0, trans=1)
            else:
                zvec[:] = sl.lu_solve(store["P"], rvec, check_finite=False)

        def jtimes(t: float, y: np.ndarray, yp: np.ndarray, v: np.ndarray, jv: np.ndarray) -> None:
            jv[:] = store["J"] @ np.asarray(v)

        return {
            "linsolver": "gmres",
            "krylov_dim": 10,
            "jactimes": CVODEJacTimes(None, jtimes),
            "precond": CVODEPrecond(psetup, psolve, side="left"),
        }

    def _solve(self, s_eval: np.ndarray) -> RawSolution:
        from sksundae.cvode import CVODE

        system = self.system
        m = system.n_states
        last = m - 1  # primaries beyond N are the last state for both truncations

        def rhsfn(t: float, y: np.ndarray, yp: np.ndarray) -> None:
            system.rhs(y, yp)

        def eventsfn(t: float, y: np.ndarray, events: np.ndarray) -> None:
            events[0] = y[last] - LOSS_WARNING_LEVEL

        eventsfn.terminal = [False]  # type: ignore[attr-defined]
        eventsfn.direction = [1]  # type: ignore[attr-defined]
        solver = CVODE(
            rhsfn,
            method="BDF",
            rtol=self.rtol,
            atol=self.atol,
            max_num_steps=self.max_steps,
            constraints_idx=np.arange(m),
            constraints_type=np.ones(m, dtype=int),
            eventsfn=eventsfn,
            num_events=1,
            max_order=self.bdf_max_order(),
            **self._options(),
        )
        res, y, success, message, s_loss = solve_at_output_times(
            solver, system.initial_state(), s_eval
        )
        njev = int(res.njev) if self.njev == 0 else self.njev
        return RawSolution(s_eval, y, int(res.nfev), njev, -1, success, message, s_loss)


class CVODEKrylovSolver(CVODESolver):
    """CVODE BDF + GMRES with analytic Jacobian-vector products and a Jacobi preconditioner."""

    name = "cvode-krylov"

    def _options(self) -> dict:
        from sksundae.cvode import CVODEJacTimes, CVODEPrecond

        system = self.system
        diag = {"d": np.zeros(system.n_states)}

        def jtimes(t: float, y: np.ndarray, yp: np.ndarray, v: np.ndarray, jv: np.ndarray) -> None:
            system.jvp(y, v, jv)

        def psetup(t, y, yp, jok, jnew, gamma) -> None:
            if jok:
                jnew[0] = 0
            else:
                diag["d"] = system.jacobian_diagonal(y)
                jnew[0] = 1

        def psolve(t, y, yp, rvec, zvec, gamma, delta, lr) -> None:
            zvec[:] = rvec / (1.0 - gamma * diag["d"])

        return {
            "linsolver": "gmres",
            "krylov_dim": 20,
            "jactimes": CVODEJacTimes(None, jtimes),
            "precond": CVODEPrecond(psetup, psolve, side="left"),
        }


class ScipySolver(PBESolver):
    """A ``scipy.integrate`` OdeSolver driven step by step (counts steps, finds the loss time
    on the dense output)."""

    name = ""
    scipy_method: type = si.BDF

    def _solver(self, y0: np.ndarray, s_end: float) -> si.OdeSolver:
        return self.scipy_method(
            self._fun, 0.0, y0, s_end, rtol=self.rtol, atol=self.atol, jac=self._jac
        )

    def _solve(self, s_eval: np.ndarray) -> RawSolution:
        system = self.system
        y0 = system.initial_state()
        ode = self._solver(y0, float(s_eval[-1]))
        ys = np.empty((s_eval.size, y0.size))
        k = 0
        while k < s_eval.size and s_eval[k] <= 0.0:
            ys[k] = y0
            k += 1
        b_prev, nsteps, s_loss = 0.0, 0, None
        success, message = True, "reached the last output time"
        while k < s_eval.size:
            msg = ode.step()
            nsteps += 1
            if ode.status == "failed" or not np.all(np.isfinite(ode.y)):
                success, message = False, f"{self.name} failed at s = {ode.t:.6g}: {msg}"
                ys[k:] = np.nan
                break
            dense = ode.dense_output()
            b_now = float(system.beyond(ode.y)[0])
            if s_loss is None and b_now >= LOSS_WARNING_LEVEL > b_prev:

                def g(s: float, dense=dense) -> float:
                    return float(system.beyond(dense(s))[0]) - LOSS_WARNING_LEVEL

                s_loss = brentq(g, ode.t_old, ode.t) if g(ode.t_old) < 0 < g(ode.t) else ode.t
            b_prev = b_now
            while k < s_eval.size and s_eval[k] <= ode.t:
                ys[k] = dense(s_eval[k]) if s_eval[k] < ode.t else ode.y
                k += 1
            if nsteps >= self.max_steps and k < s_eval.size:
                success, message = False, f"step limit {self.max_steps} reached at s = {ode.t:.6g}"
                ys[k:] = np.nan
                break
        njev = self.njev if self.uses_jacobian else int(getattr(ode, "njev", 0))
        return RawSolution(s_eval, ys, self.nfev, njev, nsteps, success, message, s_loss)


class BDFSolver(ScipySolver):
    """scipy BDF with the analytic Jacobian."""

    name = "bdf"
    scipy_method = si.BDF


class RadauSolver(ScipySolver):
    """scipy Radau IIA (order 5) with the analytic Jacobian."""

    name = "radau"
    scipy_method = si.Radau


class LSODASolver(ScipySolver):
    """scipy LSODA (automatic Adams/BDF switching) with the analytic Jacobian."""

    name = "lsoda"
    scipy_method = si.LSODA


class BDFFDSolver(ScipySolver):
    """scipy BDF with its finite-difference Jacobian: the benchmark's plain baseline."""

    name = "bdf-fd"
    uses_jacobian = False
    scipy_method = si.BDF

    def _solver(self, y0: np.ndarray, s_end: float) -> si.OdeSolver:
        return si.BDF(self._fun, 0.0, y0, s_end, rtol=self.rtol, atol=self.atol)


#: Integrators by name.
METHODS: dict[str, type[PBESolver]] = {
    c.name: c
    for c in (CVODESolver, CVODEKrylovSolver, BDFSolver, RadauSolver, LSODASolver, BDFFDSolver)
}


# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PBEResult:
    """The solution of Eq. (11) at the output times, with its bookkeeping.

    Attributes
    ----------
    t : output times [s], (nt,)
    n : n(t, A) [1/m³], (nt, N), column 0 ↔ size 1
    sizes : 1..N
    n_scale : n_s = Σ A n(A, 0) [1/m³] (= n0 for a monodisperse start)
    moments : M0, M1, M2 [1/m³] = Σ A^k n(A) over the resolved sizes, (nt, 3)
    mass_defect : 1 − (M1 + primaries beyond N)/n_s, the integrator's mass error [-], (nt,)
    truncation : ``"drop"`` or ``"retain"``
    truncation_loss : primaries beyond N as a fraction of n_s (lost for drop, in the overflow bin
        for retain) [-], (nt,)
    truncation_flux : rate at which primaries cross past N [1/(m³ s)], (nt,)
    overflow_number : number density of the overflow bin [1/m³] (retain; zeros for drop), (nt,)
    loss_time : time at which truncation_loss passes 1 % [s], or None
    second_moment_growth : max_t M2(t)/M2(0) [-] over the resolved sizes (the peak: after
        gelation the resolved M2 falls as mass leaves past N)
    gelation_suspected : truncation_loss passed 1 % (see :class:`smolagg.pbe.GelationWarning`)
    min_concentration : min n/n_s over all outputs [-] (tiny negatives are integration error)
    method, rtol, atol : integrator and tolerances (atol in units of n_s)
    nfev, njev, nsteps : right-hand-side and Jacobian evaluations, internal steps
    wall_time : seconds spent in the integrator (the error-estimate solve excluded)
    error_estimate : max |n − n_ref|/n_s against a 10× tighter solve, NaN unless requested
    error_method : how error_estimate was obtained
    success, message : whether the integrator reached the last output time
    warnings : messages of the warnings issued
    time_scale : 1/(Γ_s n_s) [s], the collision time the solver scales with
    """

    t: np.ndarray
    n: np.ndarray
    sizes: np.ndarray
    n_scale: float
    moments: np.ndarray
    mass_defect: np.ndarray
    truncation: str
    truncation_loss: np.ndarray
    truncation_flux: np.ndarray
    overflow_number: np.ndarray
    loss_time: float | None
    second_moment_growth: float
    gelation_suspected: bool
    min_concentration: float
    method: str
    rtol: float
    atol: float
    nfev: int
    njev: int
    nsteps: int
    wall_time: float
    error_estimate: float
    error_method: str
    success: bool
    message: str
    warnings: tuple[str, ...] = field(default=())
    time_scale: float = math.nan

    @property
    def M0(self) -> np.ndarray:
        """Σ n(A) [1/m³]."""
        return self.moments[:, 0]

    @property
    def M1(self) -> np.ndarray:
        """Σ A n(A) [1/m³] over the resolved sizes."""
        return self.moments[:, 1]

    @property
    def M2(self) -> np.ndarray:
        """Σ A² n(A) [1/m³] over the resolved sizes."""
        return self.moments[:, 2]

    @property
    def size_count(self) -> int:
        """N."""
        return self.sizes.size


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
) -> PBEResult:
    """Integrate the discrete Smoluchowski equation, seed Eq. (11), for sizes 1..N.

    Parameters
    ----------
    kernel_matrix : Γ_a(i, j) [m³/s], symmetric non-negative (N, N), N >= 2, index 0 ↔ size 1
        (seed Eq. 12: include the sticking probability Θ)
    n0 : monomer concentration n(1, 0) [1/m³] of a monodisperse start (ignored if n_init given)
    t_eval : output times [s], strictly increasing, >= 0, last > 0
    method : a key of :data:`METHODS` (default ``"cvode"``)
    truncation : ``"drop"`` (the paper) or ``"retain"`` (overflow bin), see :mod:`smolagg.pbe`
    rtol : relative tolerance; atol : absolute tolerance in units of n_s = Σ A n(A, 0)
    n_init : n(A, 0) [1/m³], length N, instead of the monodisperse start
    estimate_error : also solve at 10× tighter tolerances and report the difference
    max_steps : total internal step limit
    max_order : highest BDF order of the ``cvode`` methods (1 … 5); default: 3 for stiff
        kernels, Γ(N, 1)/Γ(1, 1) > :data:`smolagg.pbe.STIFF_RATE_SPREAD`, else 5

    Returns
    -------
    PBEResult
        Issues :class:`GelationWarning` when the primaries beyond N pass 1 % and
        :class:`AccuracyWarning` when the integrator stops early.

    Any consistent units work, e.g. nondimensional n0 = 1, K = 1, t = τ.
    """
    kernel = check_kernel_matrix(kernel_matrix)
    n_start = initial_distribution(kernel.shape[0], n0=n0, n_init=n_init)
    t = check_output_times(t_eval)
    choice("method", method, METHODS)
    rtol = positive("rtol", rtol)
    atol = positive("atol", atol)
    if int(max_steps) < 1:
        raise ValueError(f"max_steps must be >= 1, got {max_steps!r}")
    if max_order is not None:
        if not issubclass(METHODS[method], CVODESolver):
            raise ValueError(f"max_order applies to the cvode methods only, not {method!r}")
        if not 1 <= int(max_order) <= 5:
            raise ValueError(f"max_order must be in [1, 5], got {max_order!r}")
    system = PBESystem(kernel, n_start, truncation)
    s_eval = t / system.time_scale

    def make(rtol: float, atol: float) -> PBESolver:
        solver = METHODS[method](system, rtol, atol, int(max_steps))
        if max_order is not None:
            solver.max_order = int(max_order)
        return solver

    solver = make(rtol, atol)
    t0 = time.perf_counter()
    raw = solver.solve(s_eval)
    wall = time.perf_counter() - t0

    err, err_method = math.nan, "not requested (estimate_error=False)"
    if estimate_error:
        ref = make(rtol / 10, atol / 10).solve(s_eval)
        n_sz = system.size_count
        err = float(np.nanmax(np.abs(raw.y[:, :n_sz] - ref.y[:, :n_sz])))
        err_method = f"max |n - n_ref|/n_s vs {method} at rtol={rtol / 10:g}, atol={atol / 10:g}"
    return _make_result(system, t, raw, method, rtol, atol, wall, err, err_method)


def _make_result(
    system: PBESystem,
    t: np.ndarray,
    raw: RawSolution,
    method: str,
    rtol: float,
    atol: float,
    wall: float,
    err: float,
    err_method: str,
) -> PBEResult:
    n_sz = system.size_count
    ns = system.n_scale
    y = raw.y
    n = y[:, :n_sz] * ns
    mom = moments(n)
    beyond = system.beyond(y)
    defect = system.mass_defect(y)
    flux = np.full(t.size, np.nan)
    rate_unit = ns / system.time_scale
    last = n_sz if system.truncation == "drop" else n_sz + 1
    out = np.empty(system.n_states)
    for i in range(t.size):
        if np.all(np.isfinite(y[i])):
            system.rhs(y[i], out)
            flux[i] = out[last] * rate_unit
    overflow = y[:, n_sz] * ns if system.truncation == "retain" else np.zeros(t.size)
    # Peak, not final, growth: past gelation the resolved M2 falls as mass leaves past N.
    finite = np.isfinite(mom[:, 2])
    m2_peak = float(np.max(mom[finite, 2])) if np.any(finite) else math.nan
    m2_growth = m2_peak / mom[0, 2] if mom[0, 2] > 0 else math.nan
    loss_time = None if raw.s_loss is None else float(raw.s_loss * system.time_scale)
    gel = loss_time is not None
    msgs: list[str] = []
    if gel:
        where = "lost past N" if system.truncation == "drop" else "in the overflow bin"
        msg = (
            f"primaries {where} passed {LOSS_WARNING_LEVEL:.0%} at t = {loss_time:.4g} "
            f"(= {raw.s_loss:.4g} collision times 1/(Γ_s n_s)) with N = {n_sz}; "
            f"at t_end = {t[-1]:.4g} they are {np.nanmax(beyond):.2%}, and M2 grew up to "
            f"{m2_growth:.4g}x its value at t = {t[0]:.4g}: past that time the result is not the "
            "untruncated Eq. (11)'s (gelation or N too small)"
        )
        msgs.append(msg)
        warnings.warn(msg, GelationWarning, stacklevel=3)
    if not raw.success:
        msgs.append(raw.message)
        warnings.warn(f"{method}: {raw.message}", AccuracyWarning, stacklevel=3)
    log.debug(
        "solve_pbe %s N=%d: %d steps, %d fev, %.3g s", method, n_sz, raw.nsteps, raw.nfev, wall
    )
    return PBEResult(
        t=t,
        n=n,
        sizes=system.sizes.copy(),
        n_scale=ns,
        moments=mom,
        mass_defect=defect,
        truncation=system.truncation,
        truncation_loss=beyond,
        truncation_flux=flux,
        overflow_number=overflow,
        loss_time=loss_time,
        second_moment_growth=m2_growth,
        gelation_suspected=gel,
        min_concentration=float(np.nanmin(y[:, :n_sz])) if np.any(np.isfinite(y)) else math.nan,
        method=method,
        rtol=rtol,
        atol=atol,
        nfev=raw.nfev,
        njev=raw.njev,
        nsteps=raw.nsteps,
        wall_time=wall,
        error_estimate=err,
        error_method=err_method,
        success=raw.success,
        message=raw.message,
        warnings=tuple(msgs),
        time_scale=system.time_scale,
    )
