"""Former location of the integrators, now :mod:`smolagg.pbe.solvers` (registry and scipy
drivers), :mod:`smolagg.pbe.cvode` (the CVODE driver), :mod:`smolagg.pbe.result` (the result)
and :func:`smolagg.pbe.discrete.solve_pbe`. These re-exports are kept for one release."""

from smolagg.pbe.base import PBESolver, solve_at_output_times
from smolagg.pbe.cvode import CVODEKrylovSolver, CVODESolver
from smolagg.pbe.discrete import solve_pbe
from smolagg.pbe.result import PBEResult, RawSolution
from smolagg.pbe.solvers import (
    DEFAULT_ATOL,
    DEFAULT_MAX_STEPS,
    DEFAULT_RTOL,
    METHODS,
    BDFFDSolver,
    BDFSolver,
    LSODASolver,
    RadauSolver,
    ScipySolver,
)

__all__ = [
    "DEFAULT_ATOL",
    "DEFAULT_MAX_STEPS",
    "DEFAULT_RTOL",
    "METHODS",
    "BDFFDSolver",
    "BDFSolver",
    "CVODEKrylovSolver",
    "CVODESolver",
    "LSODASolver",
    "PBEResult",
    "PBESolver",
    "RadauSolver",
    "RawSolution",
    "ScipySolver",
    "solve_at_output_times",
    "solve_pbe",
]
