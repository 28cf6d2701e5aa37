"""The integrators of every population system, one registry naming them, one driver call.

:data:`METHODS` maps a name to an integrator class (as ``scipy.integrate`` does), so that each
solver front end — :func:`smolagg.pbe.discrete.solve_pbe`, :func:`smolagg.pbe.sectional.
solve_sectional`, :func:`smolagg.pbe.lowrank.solve_fast` — selects by name and the tests
cover every method:

``cvode`` (default)
    SUNDIALS CVODE, variable-order BDF, with the linear solver picked from what the system
    offers (:mod:`smolagg.pbe.cvode`).
``cvode-krylov``
    CVODE BDF with GMRES, matrix-free Jacobian-vector products and a Jacobi preconditioner.
``cvode-adams``
    CVODE Adams–Moulton, for non-stiff kernels.
``bdf``, ``radau``, ``lsoda``
    ``scipy.integrate`` with the analytic dense Jacobian (systems with ``dense_jacobian``).
``bdf-fd``
    scipy BDF with its own finite-difference Jacobian: the plain baseline of the benchmark.
``rk45``, ``dop853``
    scipy's error-controlled explicit Runge–Kutta methods (order 5 and 8): no Jacobian, the
    fastest choice for non-stiff kernels such as the constant one.

:func:`integrate` runs one of them on a system and returns the :class:`~smolagg.pbe.result.
PBEResult`, with an optional global-error estimate: the problem solved again at 10× tighter
``rtol`` and ``atol`` with the same method, ``error_estimate`` = max |n − n_ref|/n_s over all
output times and sizes. That bounds the integration error only, not the truncation error,
which is reported separately (``truncation_loss``).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.integrate as si
from scipy.optimize import brentq

from smolagg._checks import boolean, choice, in_open_interval, integer, positive
from smolagg.pbe.base import PBESolver
from smolagg.pbe.cvode import CVODEAdamsSolver, CVODEKrylovSolver, CVODESolver
from smolagg.pbe.result import LOSS_WARNING_LEVEL, PBEResult, RawSolution, make_result
from smolagg.pbe.system import (
    MIN_COLLISION_TIMES,
    PopulationSystem,
    StretchedTime,
    check_horizon,
)

__all__ = [
    "DEFAULT_ATOL",
    "DEFAULT_MAX_STEPS",
    "DEFAULT_RTOL",
    "MAX_RTOL",
    "METHODS",
    "BDFFDSolver",
    "BDFSolver",
    "DOP853Solver",
    "LSODASolver",
    "RK45Solver",
    "RadauSolver",
    "ScipySolver",
    "check_solver_options",
    "integrate",
]

#: Default relative tolerance and absolute tolerance (in units of n_s = Σ x_i n_i(0)).
DEFAULT_RTOL: float = 1e-8
DEFAULT_ATOL: float = 1e-14
#: Total internal step limit of one solve.
DEFAULT_MAX_STEPS: int = 1_000_000
#: rtol must lie in (0, MAX_RTOL).
MAX_RTOL: float = 0.1


class ScipySolver(PBESolver):
    """A ``scipy.integrate`` OdeSolver driven step by step (counts steps; builds the dense
    output only for steps that hold an output time or the loss crossing)."""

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
            self._tick(ode.t)
            if ode.status == "failed" or not np.all(np.isfinite(ode.y)):
                success, message = False, f"{self.name} failed at s = {ode.t:.6g}: {msg}"
                ys[k:] = np.nan
                break
            dense = None
            b_now = float(system.beyond(ode.y)[0])
            if s_loss is None and b_now >= LOSS_WARNING_LEVEL > b_prev:
                dense = ode.dense_output()

                def g(s: float, dense=dense) -> float:
                    return float(system.beyond(dense(s))[0]) - LOSS_WARNING_LEVEL

                s_loss = brentq(g, ode.t_old, ode.t) if g(ode.t_old) < 0 < g(ode.t) else ode.t
            b_prev = b_now
            while k < s_eval.size and s_eval[k] <= ode.t:
                if s_eval[k] < ode.t:
                    if dense is None:
                        dense = ode.dense_output()
                    ys[k] = dense(s_eval[k])
                else:
                    ys[k] = ode.y
                k += 1
            if nsteps >= self.max_steps and k < s_eval.size:
                success, message = False, f"step limit {self.max_steps} reached at s = {ode.t:.6g}"
                ys[k:] = np.nan
                break
        njev = self.njev if self.uses_jacobian else int(getattr(ode, "njev", 0) or 0)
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


class RK45Solver(BDFFDSolver):
    """scipy's explicit Dormand–Prince 5(4) (non-stiff kernels)."""

    name = "rk45"
    scipy_method = si.RK45

    def _solver(self, y0: np.ndarray, s_end: float) -> si.OdeSolver:
        return self.scipy_method(self._fun, 0.0, y0, s_end, rtol=self.rtol, atol=self.atol)


class DOP853Solver(RK45Solver):
    """scipy's explicit Dormand–Prince 8(5,3) (non-stiff kernels, tight tolerances)."""

    name = "dop853"
    scipy_method = si.DOP853


#: Integrators by name.
METHODS: dict[str, type[PBESolver]] = {
    c.name: c
    for c in (
        CVODESolver,
        CVODEKrylovSolver,
        CVODEAdamsSolver,
        BDFSolver,
        RadauSolver,
        LSODASolver,
        BDFFDSolver,
        RK45Solver,
        DOP853Solver,
    )
}


def check_solver_options(
    method: str,
    rtol: float,
    atol: float,
    max_steps: int,
    max_order: int | None,
    methods: object = None,
    name: str = "method",
    progress: bool = False,
) -> tuple[float, float]:
    """Validate the integrator options shared by every front end; return (rtol, atol).

    ``methods``: the method names this front end accepts (default: all of :data:`METHODS`).
    """
    choice(name, method, METHODS if methods is None else methods)  # type: ignore[arg-type]
    boolean("progress", progress)
    # above 0.1 the step-size control has nothing to hold on to (rtol = 10 gave NaN)
    rtol = in_open_interval("rtol", rtol, 0.0, MAX_RTOL)
    atol = positive("atol", atol)
    integer("max_steps", max_steps, 1)  # 2.5 is refused, not truncated
    if max_order is not None:
        if not METHODS[method].has_order_limit:
            raise ValueError(f"max_order applies to the BDF cvode methods only, not {method!r}")
        try:
            integer("max_order", max_order, 1, 5)
        except ValueError:
            raise ValueError(
                f"max_order must be in [1, 5], an integer; got {max_order!r}"
            ) from None
    return rtol, atol


def _with_progress(solver: PBESolver, s_eval: np.ndarray, progress: bool, label: str):
    """``solver.solve(s_eval)``, with a tqdm bar over the simulated time if ``progress``."""
    if not progress:
        return solver.solve(s_eval)
    from tqdm.auto import tqdm

    with tqdm(
        total=solver.PROGRESS_TICKS,
        desc=label,
        leave=False,
        bar_format="{desc}: {percentage:3.0f}% of t_end|{bar}| {elapsed}<{remaining}",
    ) as bar:
        solver.progress = bar
        try:
            return solver.solve(s_eval)
        finally:
            solver.progress = None


def integrate(
    system: PopulationSystem,
    t: np.ndarray,
    method: str,
    rtol: float,
    atol: float,
    max_steps: int = DEFAULT_MAX_STEPS,
    *,
    max_order: int | None = None,
    estimate_error: bool = False,
    solver_options: dict | None = None,
    progress: bool = False,
    stacklevel: int = 4,
    **extra: object,
) -> PBEResult:
    """Integrate ``system`` to the output times ``t`` [s] with ``METHODS[method]`` and build
    its result (options checked by the caller with :func:`check_solver_options`).

    ``solver_options``: attributes set on the integrator (e.g. ``krylov_dim``); ``progress``:
    a tqdm bar over the simulated time of each solve; ``extra``: further result fields;
    ``stacklevel`` points the warnings at the user's call.
    """
    horizon = check_horizon(system, float(t[-1]))
    if horizon < MIN_COLLISION_TIMES:
        system = StretchedTime(system, float(t[-1]))  # type: ignore[assignment]
    s_eval = t / system.time_scale

    def make(rtol: float, atol: float) -> PBESolver:
        solver = METHODS[method](system, rtol, atol, int(max_steps))
        solver.max_order = None if max_order is None else int(max_order)
        for key, value in (solver_options or {}).items():
            setattr(solver, key, value)
        return solver

    solver = make(rtol, atol)
    t0 = time.perf_counter()
    raw = _with_progress(solver, s_eval, progress, f"{method} M={system.size_count}")
    wall = time.perf_counter() - t0
    err = {}
    if estimate_error:
        ref = _with_progress(make(rtol / 10, atol / 10), s_eval, progress, "error estimate")
        m = system.size_count
        err = {
            "error_estimate": float(np.nanmax(np.abs(raw.y[:, :m] - ref.y[:, :m]))),
            "error_method": (
                f"max |n - n_ref|/n_s vs {method} at rtol={rtol / 10:g}, atol={atol / 10:g}"
            ),
        }
    order = solver.bdf_max_order() if solver.has_order_limit else None
    return make_result(
        system,
        t,
        raw,
        method,
        rtol,
        atol,
        wall,
        stacklevel=stacklevel,
        max_order=order,
        **err,
        **extra,
    )
