"""The integrator base class: integrate a :class:`~smolagg.pbe.system.PopulationSystem` from
s = 0 to the scaled output times (as ``scipy.integrate``'s ``OdeSolver``, a public
:meth:`PBESolver.solve` over a private ``_solve``)."""

from __future__ import annotations

import abc

import numpy as np

from smolagg.pbe.result import RawSolution
from smolagg.pbe.system import PopulationSystem, bdf_order_limit

__all__ = ["PBESolver", "solve_at_output_times"]


class PBESolver(abc.ABC):
    """Base class of the integrators of :data:`smolagg.pbe.solvers.METHODS`.

    Parameters
    ----------
    system : the population balance
    rtol : relative tolerance
    atol : absolute tolerance in units of n_s; the system weights it per state
        (:meth:`~smolagg.pbe.system.ScaledSystem.absolute_tolerance`)
    max_steps : internal step limit
    """

    name: str = ""
    uses_jacobian: bool = True
    #: whether ``max_order`` applies (BDF methods of CVODE)
    has_order_limit: bool = False

    def __init__(self, system: PopulationSystem, rtol: float, atol: float, max_steps: int) -> None:
        self.system = system
        self.rtol = rtol
        self.atol = system.absolute_tolerance(atol)
        self.max_steps = max_steps
        self.nfev = 0
        self.njev = 0
        #: Highest BDF order; None: :func:`~smolagg.pbe.system.bdf_order_limit` of the
        #: system's rate spread (3 for stiff, e.g. gelling, kernels; else 5).
        self.max_order: int | None = None

    def bdf_max_order(self) -> int:
        """The BDF order limit this solve uses."""
        if self.max_order is not None:
            return int(self.max_order)
        return bdf_order_limit(self.system.rate_spread, 1.0)

    #: a progress bar (tqdm) over the scaled time, or None: see :meth:`_tick`
    progress: object | None = None
    #: ticks of a full bar
    PROGRESS_TICKS: int = 1000

    def solve(self, s_eval: np.ndarray) -> RawSolution:
        """Integrate to every scaled output time ``s_eval`` (increasing, s_eval[-1] > 0)."""
        s_eval = np.asarray(s_eval, dtype=float)
        self._s_end = float(s_eval[-1])
        return self._solve(s_eval)

    def _tick(self, s: float) -> None:
        """Move the progress bar to the scaled time s (called from the integrators' loops; one
        attribute test when there is no bar)."""
        bar = self.progress
        if bar is None:
            return
        done = int(min(s / self._s_end, 1.0) * self.PROGRESS_TICKS)
        if done > bar.n:  # type: ignore[attr-defined]
            bar.update(done - bar.n)  # type: ignore[attr-defined]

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
