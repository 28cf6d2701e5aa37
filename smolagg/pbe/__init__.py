"""Population balances of agglomeration: seed Eq. (11) and its solvers.

The modules, in the order they build on each other:

``system``
    the :class:`PopulationSystem` protocol between equations and integrators, and the one
    scaling (:class:`ScaledSystem`)
``discrete``
    Eq. (11) for sizes 1..N with a dense kernel matrix (:func:`solve_pbe`)
``sectional``, ``sections``, ``cellaverage``, ``grids``
    sections on geometric grids: the front end :func:`solve_sectional` and its schemes
    (fixed-pivot; cell-average with two-pivot or three-moment sharing), grids and the
    placing of continuous starts
``lowrank_kernel``, ``lowrank``, ``newton``
    Eq. (11) for 10³ … 2²⁰ sizes: the low-rank approximation of the kernel
    (:func:`low_rank_kernel`), the FFT-convolution system and its solver (:func:`solve_fast`),
    and the exact Newton preconditioner of that form
``base``, ``cvode``, ``solvers``
    the integrators: the one CVODE driver, the scipy drivers, the registry :data:`METHODS`
``result``
    the one result type :class:`PBEResult` and the one place that warns
``analytic``
    exact solutions (constant, additive, product, Golovin)
``numba_kernels``
    the compiled loops of the discrete equation and of the triangular solve

The former modules ``smolagg.solvers``, ``smolagg.sectional``, ``smolagg.fastpbe`` and
``smolagg._pbe_kernels`` re-export these names for one release.
"""

from smolagg.pbe.analytic import (
    additive_kernel_solution,
    constant_kernel_solution,
    golovin_solution,
    product_kernel_solution,
)
from smolagg.pbe.discrete import (
    TRUNCATIONS,
    PBESystem,
    check_kernel_matrix,
    gain_reference,
    jacobian_reference,
    solve_pbe,
)
from smolagg.pbe.result import (
    LOSS_WARNING_LEVEL,
    AccuracyWarning,
    GelationWarning,
    PBEResult,
)
from smolagg.pbe.solvers import METHODS, integrate
from smolagg.pbe.system import (
    STIFF_RATE_SPREAD,
    PopulationSystem,
    ScaledSystem,
    bdf_order_limit,
    check_output_times,
    initial_distribution,
    moments,
)

__all__ = [
    "LOSS_WARNING_LEVEL",
    "METHODS",
    "STIFF_RATE_SPREAD",
    "TRUNCATIONS",
    "AccuracyWarning",
    "GelationWarning",
    "PBEResult",
    "PBESystem",
    "PopulationSystem",
    "ScaledSystem",
    "additive_kernel_solution",
    "bdf_order_limit",
    "check_kernel_matrix",
    "check_output_times",
    "constant_kernel_solution",
    "gain_reference",
    "golovin_solution",
    "initial_distribution",
    "integrate",
    "jacobian_reference",
    "moments",
    "product_kernel_solution",
    "solve_pbe",
]
