"""Former location of the low-rank FFT solver, now :mod:`smolagg.pbe.lowrank` (and
:mod:`smolagg.pbe.newton`). These re-exports are kept for one release."""

from smolagg.pbe.lowrank import (
    INTEGRATORS,
    FastPBESystem,
    LowRankKernel,
    default_max_order,
    low_rank_kernel,
    solve_fast,
)
from smolagg.pbe.newton import LowerSolver, NewtonSolver
from smolagg.pbe.result import PBEResult as FastPBEResult

__all__ = [
    "INTEGRATORS",
    "FastPBEResult",
    "FastPBESystem",
    "LowRankKernel",
    "LowerSolver",
    "NewtonSolver",
    "default_max_order",
    "low_rank_kernel",
    "solve_fast",
]
