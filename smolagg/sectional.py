"""Former location of the sectional solver, now :mod:`smolagg.pbe.sectional` (schemes) and
:mod:`smolagg.pbe.grids` (grids). These re-exports are kept for one release; note that
:func:`solve_sectional` now defaults to the three-moment cell-average scheme
(``scheme="fixed-pivot"`` gives the former method)."""

from smolagg.pbe.analytic import golovin_solution
from smolagg.pbe.grids import (
    cell_edges,
    check_grid,
    discretize_density,
    geometric_grid,
    hybrid_grid,
)
from smolagg.pbe.result import PBEResult as SectionalResult
from smolagg.pbe.sectional import (
    CellAverageSystem,
    FixedPivotSystem,
    SectionalSystem,
    ThreeMomentSystem,
    solve_sectional,
)

__all__ = [
    "CellAverageSystem",
    "FixedPivotSystem",
    "SectionalResult",
    "SectionalSystem",
    "ThreeMomentSystem",
    "cell_edges",
    "check_grid",
    "discretize_density",
    "geometric_grid",
    "golovin_solution",
    "hybrid_grid",
    "solve_sectional",
]
