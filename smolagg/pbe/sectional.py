"""Sectional population balances: seed Eq. (11) on a coarse grid of sizes.

Agglomerates are counted per cell [e_i, e_{i+1}) and represented at its pivot x_i (sizes in
primaries, need not be integers; geometric grids fit 10⁶–10⁹ primaries in 100–300 cells,
:mod:`smolagg.pbe.grids`). A collision of pivots j ≤ k forms v = x_j + x_k at the rate
(1 − ½δ_jk) Γ(x_j, x_k) N_j N_k; each agglomerate dies at the rate N_i Σ_k Γ(x_i, x_k) N_k.
The schemes differ in where a product that falls between pivots goes:

``"three-moment"`` (default)
    the cell-average technique below, with the births of each cell c shared over the three
    pivots x_{c−1}, x_c, x_{c+1} so that their number, mass and second moment are all kept.
    With the moments of the births about the pivot, m_q = Σ rate (v − x_c)^q, and the
    distances d₋ = x_{c−1} − x_c < 0 < d₊ = x_{c+1} − x_c, the pivot c + 1 gets
    (m₂ − d₋ m₁)/(d₊(d₊ − d₋)), c − 1 gets (m₂ − d₊ m₁)/(d₋(d₋ − d₊)) and c the rest of m₀
    (the two end cells share number and mass only, as the cell-average scheme). Why: on a
    geometric grid most growth of a large agglomerate is by many small ones, so the products
    of cell c lie just above x_c; the two-pivot share then spreads them over x_c and x_{c+1}
    with a variance ≈ (v − x_c)(x_{c+1} − x_c) instead of ≈ (v − x_c)², a numerical diffusion
    first order in the cell width that over-predicts the large tail (on the Golovin test
    below: 4.1e-2 at 150 cells for the cell-average scheme, 1.0e-3 for this one). Keeping the
    second moment removes that term; the price is a negative weight on one neighbour (x_{c−1}
    for such births). Where that neighbour holds few agglomerates — a front moving into
    empty cells — a limiter blends towards the two-pivot share: weights two-pivot +
    θ (three-pivot − two-pivot), θ = u L/(u L + taken) with u L the neighbour's collision
    rate and ``taken`` what the three-pivot share would remove from it, so that no state is
    driven below zero and θ ≈ 1 wherever the distribution is resolved. Number and mass are
    kept exactly for any θ. The Jacobian is analytic with θ and the branches held.
``"cell-average"`` (Kumar et al. 2006, Chem. Eng. Sci. 61, 3327)
    the products born in cell c are first summed — number B_c and primaries V_c — and their
    average size v̄_c = V_c/B_c is then shared between x_c and the neighbouring pivot on v̄'s
    side so that number and mass are kept: for v̄_c ≥ x_c the pivot c gets
    (x_{c+1} B_c − V_c)/(x_{c+1} − x_c) and c + 1 gets (V_c − x_c B_c)/(x_{c+1} − x_c), for
    v̄_c < x_c likewise with c − 1. Sharing the cell's average, not each product, removes the
    fixed-pivot method's systematic over-prediction of the large tail on geometric grids:
    second order in the cell width. The right-hand side is piecewise quadratic in N (the
    branch flips where v̄_c crosses x_c, continuously) and its Jacobian is analytic.
``"fixed-pivot"`` (Kumar & Ramkrishna 1996)
    every product is shared between the two pivots around v, η_i = (x_{i+1} − v)/(x_{i+1} −
    x_i) to x_i and 1 − η_i to x_{i+1}. First order on geometric grids (the tail is
    over-predicted), exact Eq. (11) on the pivots 1, 2, …, N.

All keep number and mass of every collision inside the grid. Products beyond the grid (past
the last pivot for fixed-pivot, past the last edge for the cell-average schemes) leave; their
primaries are integrated as the last state (``drop`` truncation, as
:mod:`smolagg.pbe.discrete`). With the pivots 1, 2, …, N (cells A ± ½) every scheme is
Eq. (11) itself. The sums run over precomputed pair → cell maps (``np.bincount``); the
cell-average schemes sum the pairs whose product stays in the larger partner's cell as prefix
sums (O(M R) for a kernel of rank R), see :mod:`smolagg.pbe.cellaverage`.

The Golovin test (additive kernel b(u + v), exponential start, b N0 X0 t = 5, relative L2
error of dM/d ln R on 20 bins per decade of radius; pivots 1e-3 … 1e7, rtol 1e-5; the bench
``benchmarks/bench_pbe_workprecision.py`` measures it): three-moment 3.8e-3 at 100 cells,
1.0e-3 at 150, 4.6e-4 at 200, 2.1e-4 at 300; cell-average 4.1e-2 (150), 8.1e-3 (300),
3.5e-3 (600); fixed-pivot 0.124 (150).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from smolagg._checks import choice, positive
from smolagg.pbe.cellaverage import CellAverageSystem, ThreeMomentSystem, low_rank_factors
from smolagg.pbe.grids import check_grid, discretize_density, midpoints
from smolagg.pbe.result import PBEResult
from smolagg.pbe.sections import FixedPivotSystem, SectionalSystem
from smolagg.pbe.solvers import (
    DEFAULT_ATOL,
    DEFAULT_MAX_STEPS,
    DEFAULT_RTOL,
    check_solver_options,
    integrate,
)
from smolagg.pbe.system import check_output_times

__all__ = [
    "SCHEMES",
    "SYSTEMS",
    "CellAverageSystem",
    "FixedPivotSystem",
    "SectionalSystem",
    "ThreeMomentSystem",
    "low_rank_factors",
    "solve_sectional",
]

KernelFunction = Callable[[np.ndarray, np.ndarray], np.ndarray]
SCHEMES: tuple[str, ...] = ("three-moment", "cell-average", "fixed-pivot")


SYSTEMS: dict[str, type[SectionalSystem]] = {
    "three-moment": ThreeMomentSystem,
    "cell-average": CellAverageSystem,
    "fixed-pivot": FixedPivotSystem,
}


def solve_sectional(
    kernel: KernelFunction,
    pivots: object,
    t_eval: object,
    *,
    edges: object = None,
    scheme: str = "three-moment",
    n0: float | None = None,
    n_init: object = None,
    density: Callable[[np.ndarray], np.ndarray] | None = None,
    method: str = "cvode",
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    max_steps: int = DEFAULT_MAX_STEPS,
    max_order: int | None = None,
    progress: bool = False,
) -> PBEResult:
    """Integrate a sectional scheme of Eq. (11).

    Parameters
    ----------
    kernel : Γ(u, v) [m³/s], a callable on (broadcast) arrays of sizes [primaries]
    pivots : increasing sizes [primaries] (:func:`~smolagg.pbe.grids.geometric_grid`,
        :func:`~smolagg.pbe.grids.hybrid_grid`), or None with ``edges`` (pivots at the
        cells' centres)
    t_eval : output times [s]
    edges : cell boundaries [primaries] (default: geometric means between the pivots)
    scheme : ``"three-moment"`` (default), ``"cell-average"`` or ``"fixed-pivot"`` (module
        docstring)
    n0 : monodisperse start, n0 [1/m³] of primaries placed at a pivot x = 1 (must exist)
    n_init : or N_i(0) [1/m³] per cell
    density : or a continuous f(v) [1/(m³ · primary)], placed by
        :func:`~smolagg.pbe.grids.discretize_density` (number and mass kept)
    method, rtol, atol, max_steps, max_order, progress : as in
        :func:`smolagg.pbe.discrete.solve_pbe`

    Returns
    -------
    PBEResult
        ``n`` per cell, ``sizes`` the pivots, ``edges`` the cells; distributions on any bins
        with :meth:`~smolagg.pbe.result.PBEResult.bin_number`, ``bin_mass`` and
        ``mass_per_log_radius``.
    """
    choice("scheme", scheme, SCHEMES)
    if pivots is None:
        if edges is None:
            raise ValueError("give pivots or edges")
        x = midpoints(edges)
    else:
        x = check_grid(pivots)
    t = check_output_times(t_eval)
    rtol, atol = check_solver_options(method, rtol, atol, max_steps, max_order, progress=progress)
    given = [a is not None for a in (n0, n_init, density)]
    if sum(given) != 1:
        raise ValueError("give exactly one of n0, n_init, density")
    if n0 is not None:
        x0 = positive("n0", n0, "1/m^3")
        hit = np.flatnonzero(np.isclose(x, 1.0, rtol=1e-12, atol=0))
        if hit.size != 1:
            raise ValueError("a monodisperse start (n0) needs a pivot at size 1")
        start = np.zeros(x.size)
        start[hit[0]] = x0
    elif n_init is not None:
        start = np.asarray(n_init, dtype=float)
    else:
        start = discretize_density(density, x)  # type: ignore[arg-type]
    t0 = time.perf_counter()
    kmat = np.asarray(kernel(x[:, None], x[None, :]), dtype=float)
    kmat = np.broadcast_to(kmat, (x.size, x.size)).copy()
    system = SYSTEMS[scheme](kmat, x, start, edges)
    setup = time.perf_counter() - t0
    return integrate(
        system,
        t,
        method,
        rtol,
        atol,
        max_steps,
        max_order=max_order,
        progress=progress,
        scheme=scheme,
        edges=system.edges.copy(),
        setup_time=setup,
    )
