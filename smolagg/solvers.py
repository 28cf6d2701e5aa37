"""Former location of the integrators, now :mod:`smolagg.pbe.solvers` (registry and scipy
drivers), :mod:`smolagg.pbe.cvode` (the CVODE driver), :mod:`smolagg.pbe.base` (the base
class), :mod:`smolagg.pbe.result` (the result) and :func:`smolagg.pbe.discrete.solve_pbe`.
These re-exports are kept for one release."""

from smolagg.pbe import base, cvode, solvers
from smolagg.pbe.base import *  # noqa: F403
from smolagg.pbe.cvode import *  # noqa: F403
from smolagg.pbe.discrete import solve_pbe
from smolagg.pbe.result import PBEResult, RawSolution
from smolagg.pbe.solvers import *  # noqa: F403

__all__ = [
    *base.__all__,
    *cvode.__all__,
    *solvers.__all__,
    "PBEResult",
    "RawSolution",
    "solve_pbe",
]
