"""Former location of the compiled loops, now :mod:`smolagg.pbe.numba_kernels`. These
re-exports are kept for one release."""

from smolagg.pbe.numba_kernels import (
    BLAS_FROM,
    coagulation_gain,
    coagulation_gain_tangent,
    coagulation_jacobian,
    drop_rhs,
    drop_rhs_given_loss,
    lower_solve_block,
)

__all__ = [
    "BLAS_FROM",
    "coagulation_gain",
    "coagulation_gain_tangent",
    "coagulation_jacobian",
    "drop_rhs",
    "drop_rhs_given_loss",
    "lower_solve_block",
]
