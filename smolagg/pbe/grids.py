"""Size grids of the sectional schemes and the placing of continuous distributions on them.

Sizes are in primaries (volume v in units of the primary's volume; need not be integers).
A sectional scheme keeps one state per cell [e_i, e_{i+1}): the number N_i [1/m³] of the
agglomerates in the cell, represented at its pivot x_i (e_i ≤ x_i < e_{i+1}).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from smolagg._checks import positive

__all__ = [
    "cell_edges",
    "check_edges",
    "check_grid",
    "discretize_density",
    "geometric_grid",
    "hybrid_grid",
    "integrate_density",
    "midpoints",
]

Density = Callable[[np.ndarray], np.ndarray]
_GAUSS = np.polynomial.legendre.leggauss(16)


def geometric_grid(x_max: float, sections: int, x_min: float = 1.0) -> np.ndarray:
    """Pivots x_min · r^i, i = 0..sections−1, ending at x_max [primaries]."""
    lo = positive("x_min", x_min)
    hi = positive("x_max", x_max)
    if hi <= lo or int(sections) < 2:
        raise ValueError("need x_max > x_min and sections >= 2")
    return np.geomspace(lo, hi, int(sections))


def hybrid_grid(x_max: float, ratio: float = 2**0.25, discrete_up_to: int = 16) -> np.ndarray:
    """Pivots 1, 2, …, ``discrete_up_to`` (exact discrete sizes), then geometric with the given
    ``ratio`` (> 1) up to at least x_max [primaries]."""
    r = positive("ratio", ratio)
    if r <= 1.0:
        raise ValueError(f"ratio must be > 1, got {ratio!r}")
    nd = int(discrete_up_to)
    if nd < 1:
        raise ValueError("discrete_up_to must be >= 1")
    hi = positive("x_max", x_max)
    pts = list(np.arange(1.0, nd + 1.0))
    x = float(nd)
    while x < hi:
        x = max(x * r, x + 1.0)
        pts.append(x)
    return np.asarray(pts)


def check_grid(pivots: object) -> np.ndarray:
    """Pivots [primaries]: 1-D, finite, > 0, strictly increasing, at least 2."""
    x = np.asarray(pivots, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise ValueError("pivots must be a 1-D array of >= 2 sizes")
    if not np.all(np.isfinite(x)) or np.any(x <= 0) or np.any(np.diff(x) <= 0):
        raise ValueError("pivots must be finite, > 0 and strictly increasing")
    return x


def cell_edges(pivots: np.ndarray) -> np.ndarray:
    """Cell boundaries [primaries]: A ± ½ between pivots one primary apart (the exact sizes of
    a hybrid grid), geometric means between the others; the end cells extend as far outward
    as their inner half."""
    x = np.asarray(pivots, dtype=float)
    unit = np.abs(np.diff(x) - 1.0) <= 1e-12
    mid = np.where(unit, 0.5 * (x[1:] + x[:-1]), np.sqrt(x[1:] * x[:-1]))
    first = x[0] - 0.5 if unit[0] else x[0] ** 2 / mid[0]
    last = x[-1] + 0.5 if unit[-1] else x[-1] ** 2 / mid[-1]
    return np.concatenate(([first], mid, [last]))


def check_edges(edges: object, name: str = "edges") -> np.ndarray:
    """Cell boundaries [primaries]: 1-D, finite, > 0, strictly increasing, at least 3."""
    e = np.asarray(edges, dtype=float)
    if e.ndim != 1 or e.size < 3:
        raise ValueError(f"{name} must be a 1-D array of >= 3 cell boundaries [primaries]")
    if not np.all(np.isfinite(e)) or np.any(e <= 0) or np.any(np.diff(e) <= 0):
        raise ValueError(f"{name} must be finite, > 0 and strictly increasing")
    return e


def midpoints(edges: object) -> np.ndarray:
    """Pivots at the cells' centres (e_i + e_{i+1})/2 [primaries]."""
    e = check_edges(edges)
    return 0.5 * (e[1:] + e[:-1])


def integrate_density(density: Density, edges: object, power: int = 0) -> np.ndarray:
    """∫ v^power f(v) dv over each bin [e_k, e_{k+1}) of a density f(v) [1/(m³ · primary)]:
    number (power 0, [1/m³]) or primaries (power 1) per bin. Gauss–Legendre with 16 nodes in
    ln v per bin (exact to round-off for smooth f on bins up to a factor ~2 wide)."""
    e = np.asarray(edges, dtype=float)
    g, wg = _GAUSS
    la, lb = np.log(e[:-1])[:, None], np.log(e[1:])[:, None]
    v = np.exp(0.5 * (lb - la) * g + 0.5 * (lb + la))
    f = np.asarray(density(v), dtype=float)
    return np.sum(0.5 * (lb - la) * wg * v ** (power + 1) * f, axis=1)


def discretize_density(
    density: Density, pivots: np.ndarray, v_max: float | None = None
) -> np.ndarray:
    """Number per pivot [1/m³] from a continuous number density f(v) [1/(m³ · primary)],
    conserving the number and the mass of each interval [x_i, x_{i+1}] by the two-pivot split
    (Gauss–Legendre, 16 nodes per interval, on a log scale). Mass below x_0 goes to x_0 with
    its mass conserved; beyond the last pivot up to ``v_max`` (default 10·x_{M−1}) to the last
    pivot likewise."""
    x = check_grid(pivots)
    g, wg = _GAUSS
    out = np.zeros(x.size)

    def integrate(a: float, b: float) -> tuple[np.ndarray, np.ndarray]:
        la, lb = math.log(a), math.log(b)
        s = 0.5 * (lb - la) * g + 0.5 * (lb + la)
        v = np.exp(s)
        return v, 0.5 * (lb - la) * wg * v * np.asarray(density(v), dtype=float)

    for i in range(x.size - 1):
        v, w = integrate(x[i], x[i + 1])
        eta = (x[i + 1] - v) / (x[i + 1] - x[i])
        out[i] += float(w @ eta)
        out[i + 1] += float(w @ (1.0 - eta))
    v, w = integrate(x[0] * 1e-8, x[0])
    out[0] += float(w @ v) / x[0]
    vmax = 10 * x[-1] if v_max is None else v_max
    v, w = integrate(x[-1], vmax)
    out[-1] += float(w @ v) / x[-1]
    if np.any(out < 0) or not np.all(np.isfinite(out)):
        raise ValueError("density must be finite and >= 0 on the grid")
    return out
