"""The one SUNDIALS CVODE driver (scikit-sundae) for every population system.

The linear solver of the Newton iterations is picked from what the system offers:

1. a system with its own :meth:`~smolagg.pbe.system.PopulationSystem.newton_preconditioner`
   (the low-rank FFT form): GMRES with the system's matrix-free J·v and that preconditioner;
2. a system with a dense Jacobian and fewer than :attr:`CVODESolver.krylov_from` states:
   SUNDIALS' dense LU with the analytic J;
3. a dense Jacobian and more states: GMRES with J·v from the stored analytic J and, as
   preconditioner, the lower triangle of I − γJ (exact for the gain part, which only feeds
   larger sizes), solved by single-precision BLAS forward substitution, O(N²);
4. ``cvode-krylov``: GMRES with the system's matrix-free J·v and a Jacobi preconditioner (no
   N×N matrix formed).

Every state carries CVODE's non-negativity constraint; an event records when the primaries
beyond the range pass :data:`~smolagg.pbe.result.LOSS_WARNING_LEVEL`. BDF order ≤ 3 for stiff
kernels, Γ(N, 1)/Γ(1, 1) > :data:`~smolagg.pbe.system.STIFF_RATE_SPREAD` (at N = 10⁴ on the
gelling kernel it halved the run), else ≤ 5. CVODE's internal step count is not exposed by
scikit-sundae 1.2 in this mode: ``nsteps`` = −1.
"""

from __future__ import annotations

import math

import numpy as np

from smolagg.pbe.base import PBESolver, solve_at_output_times
from smolagg.pbe.result import LOSS_WARNING_LEVEL, RawSolution

__all__ = ["CVODEAdamsSolver", "CVODEKrylovSolver", "CVODESolver"]


class CVODESolver(PBESolver):
    """SUNDIALS CVODE BDF; the linear solver chosen from the system (module docstring)."""

    name = "cvode"
    has_order_limit = True
    cvode_method = "BDF"

    #: From this many states on, a dense-Jacobian system's Newton systems go through GMRES
    #: with the triangular preconditioner (``preconditioner = "triangular"``) or the full LU
    #: of I − γJ (``"lu"``). Measured at N = 1000 on the gelling kernel: triangular 0.9 s,
    #: LU 2 s, SUNDIALS' dense LU 6.4 s (scikit-sundae's "lapackdense" was slower).
    krylov_from: int = 100
    preconditioner: str = "triangular"
    #: Relative change of γ (step size × BDF coefficient) that triggers a new preconditioner.
    refactor_band: float = 1.0
    #: GMRES subspace dimension with a system's own (exact) preconditioner
    krylov_dim: int = 10

    def _options(self) -> dict:
        system = self.system
        own = system.newton_preconditioner()
        if own is not None:
            return self._matrix_free_options(own)
        if system.n_states < self.krylov_from and system.dense_jacobian:

            def jacfn(t: float, y: np.ndarray, yp: np.ndarray, jj: np.ndarray) -> None:
                system.jacobian(y, jj)

            return {"linsolver": "dense", "jacfn": jacfn}
        if not system.dense_jacobian:
            return CVODEKrylovSolver._options(self)  # type: ignore[arg-type]
        return self._krylov_dense_options()

    def _matrix_free_options(self, precond) -> dict:
        from sksundae.cvode import CVODEJacTimes, CVODEPrecond

        system = self.system
        setup_jv = getattr(system, "setup_jv", None)

        def jt_setup(t: float, y: np.ndarray, fy: np.ndarray) -> None:
            if setup_jv is not None:
                setup_jv(y)

        def jt_solve(t, y, fy, v, jv) -> None:
            system.jvp(y, v, jv)

        def psetup(t, y, yp, jok, jnew, gamma) -> None:  # sksundae signature
            if jok:
                jnew[0] = 0
            else:
                precond.setup(y)
                self.njev += 1
                jnew[0] = 1

        def psolve(t, y, yp, rvec, zvec, gamma, delta, lr) -> None:
            precond.solve(y, rvec, gamma, zvec)

        return {
            "linsolver": "gmres",
            "krylov_dim": int(self.krylov_dim),
            "jactimes": CVODEJacTimes(jt_setup, jt_solve),
            "precond": CVODEPrecond(psetup, psolve, side="left"),
        }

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

        def psetup(t, y, yp, jok, jnew, gamma) -> None:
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

        def jtimes(t, y, yp, v, jv) -> None:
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
        last = m - 1  # the primaries beyond the range are the last state of every system

        tick = self._tick

        def rhsfn(t: float, y: np.ndarray, yp: np.ndarray) -> None:
            tick(t)
            system.rhs(y, yp)

        def eventsfn(t: float, y: np.ndarray, events: np.ndarray) -> None:
            events[0] = y[last] - LOSS_WARNING_LEVEL

        eventsfn.terminal = [False]  # type: ignore[attr-defined]
        eventsfn.direction = [1]  # type: ignore[attr-defined]
        order = {"max_order": self.bdf_max_order()} if self.has_order_limit else {}
        solver = CVODE(
            rhsfn,
            method=self.cvode_method,
            rtol=self.rtol,
            atol=self.atol,
            max_num_steps=self.max_steps,
            constraints_idx=np.arange(m),
            constraints_type=np.ones(m, dtype=int),
            eventsfn=eventsfn,
            num_events=1,
            **order,
            **self._options(),
        )
        res, y, success, message, s_loss = solve_at_output_times(
            solver, system.initial_state(), s_eval
        )
        njev = int(res.njev) if self.njev == 0 else self.njev
        return RawSolution(s_eval, y, int(res.nfev), njev, -1, success, message, s_loss)


class CVODEKrylovSolver(CVODESolver):
    """CVODE BDF + GMRES with the system's matrix-free J·v and a Jacobi preconditioner."""

    name = "cvode-krylov"

    def _options(self) -> dict:
        from sksundae.cvode import CVODEJacTimes, CVODEPrecond

        system = self.system
        diag = {"d": np.zeros(system.n_states)}

        def jtimes(t, y, yp, v, jv) -> None:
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


class CVODEAdamsSolver(CVODESolver):
    """CVODE Adams–Moulton (orders 1–12, non-stiff problems) with the same linear solvers."""

    name = "cvode-adams"
    has_order_limit = False
    cvode_method = "Adams"
