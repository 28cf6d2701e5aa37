"""Periodic pair search with cell lists (``docs/dem-models.md``, time stepping).

The list holds every unordered pair (i < j) whose minimum-image centre distance is below a
search radius r_s = 2r_p + h_cut + 2 v_max dt_F + skin; it is built once per fluid step, and
contact histories are carried from one list to the next (:mod:`dnsdem.dem.state`). Pairs are
returned sorted by the key i·n + j, so that two lists can be merged with ``searchsorted``.

The compiled search bins the particles into an M³ grid of cells of side L/M ≥ r_s (M capped
near 2·n^{1/3}, so memory stays O(n): 8n cell entries) by a counting sort, then scans the
cells in memory order, pairing each cell's particles among themselves and with those of the
13 cells of the half shell (each neighbouring pair of cells once), and sorts the pair keys.
For M < 3 it falls back to the all-pairs loop (tiny boxes in the tests).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from smolagg._checks import positive
from smolagg._jit import JIT, LOOP

__all__ = ["brute_force_pairs", "minimum_image", "pair_keys", "pair_list", "separation"]


@numba.extending.register_jitable(**LOOP)
def minimum_image(d: float, box: float) -> float:
    """Minimum-image component of a displacement d [length] in a periodic box [length]."""
    return d - box * math.floor(d / box + 0.5)


@numba.extending.register_jitable(**LOOP)
def separation(x, i, j, box):
    """Minimum-image x_j − x_i [length] of particles i, j (rows of x) in a periodic box."""
    return (
        minimum_image(x[j, 0] - x[i, 0], box),
        minimum_image(x[j, 1] - x[i, 1], box),
        minimum_image(x[j, 2] - x[i, 2], box),
    )


# The 13 "forward" neighbour cells of the half shell: with the cell itself they cover each
# unordered pair of neighbouring cells exactly once (distinct cells for M >= 3).
_HALF_SHELL = np.array(
    [
        (dx, dy, dz)
        for dx in (-1, 0, 1)
        for dy in (-1, 0, 1)
        for dz in (-1, 0, 1)
        if (dx, dy, dz) > (0, 0, 0)
    ],
    dtype=np.int64,
)


@numba.njit(**JIT)
def _cell_pairs(x, box, cutoff, m, shell):  # pragma: no cover - compiled
    n = x.shape[0]
    cs = box / m
    ncell = m * m * m
    cell = np.empty(n, np.int64)
    for p in range(n):
        c0 = int(math.floor((x[p, 0] % box) / cs)) % m  # noqa: RUF046 (numba typing)
        c1 = int(math.floor((x[p, 1] % box) / cs)) % m  # noqa: RUF046
        c2 = int(math.floor((x[p, 2] % box) / cs)) % m  # noqa: RUF046
        cell[p] = (c0 * m + c1) * m + c2
    # counting sort of the particles by cell, and their positions in that order (locality)
    start = np.zeros(ncell + 1, np.int64)
    for p in range(n):
        start[cell[p] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    for p in range(n):
        order[fill[cell[p]]] = p
        fill[cell[p]] += 1
    xs = np.empty((n, 3))
    for s in range(n):
        for a in range(3):
            xs[s, a] = x[order[s], a]
    wrap = np.empty(m + 2, np.int64)  # wrap[c + 1] = c mod m for c = −1 … m
    for c in range(m + 2):
        wrap[c] = (c - 1) % m
    c2 = cutoff * cutoff
    cap = 1024 + 2 * n
    while True:
        keys = np.empty(cap, np.int64)
        k = 0
        # cell by cell in memory order: the neighbour cells' entries of ``start`` and ``xs``
        # are read in sliding windows, not at random as in a loop over the particles
        for a0 in range(m):
            for a1 in range(m):
                for a2 in range(m):
                    c = (a0 * m + a1) * m + a2
                    lo = start[c]
                    hi = start[c + 1]
                    if lo == hi:
                        continue
                    for h in range(-1, shell.shape[0]):
                        if h < 0:  # own cell: each pair once
                            nlo, nhi = lo, hi
                        else:
                            nc = (
                                wrap[a0 + 1 + shell[h, 0]] * m + wrap[a1 + 1 + shell[h, 1]]
                            ) * m + wrap[a2 + 1 + shell[h, 2]]
                            nlo, nhi = start[nc], start[nc + 1]
                        for s in range(lo, hi):
                            for u in range(s + 1 if h < 0 else nlo, nhi):
                                ddx = minimum_image(xs[u, 0] - xs[s, 0], box)
                                ddy = minimum_image(xs[u, 1] - xs[s, 1], box)
                                ddz = minimum_image(xs[u, 2] - xs[s, 2], box)
                                if ddx * ddx + ddy * ddy + ddz * ddz < c2:
                                    if k < cap:
                                        p = order[s]
                                        q = order[u]
                                        keys[k] = min(p, q) * n + max(p, q)
                                    k += 1
        if k <= cap:
            break
        cap = k  # overflow: count known, run again with room for all
    keys = np.sort(keys[:k])
    return keys // n, keys % n


@numba.njit(**JIT)
def _all_pairs(x, box, cutoff):  # pragma: no cover - compiled
    n = x.shape[0]
    c2 = cutoff * cutoff
    hit = np.zeros((n, n), np.bool_)
    cnt = 0
    for p in range(n):
        for q in range(p + 1, n):
            ddx = minimum_image(x[q, 0] - x[p, 0], box)
            ddy = minimum_image(x[q, 1] - x[p, 1], box)
            ddz = minimum_image(x[q, 2] - x[p, 2], box)
            if ddx * ddx + ddy * ddy + ddz * ddz < c2:
                hit[p, q] = True
                cnt += 1
    pi = np.empty(cnt, np.int64)
    pj = np.empty(cnt, np.int64)
    k = 0
    for p in range(n):
        for q in range(p + 1, n):
            if hit[p, q]:
                pi[k] = p
                pj[k] = q
                k += 1
    return pi, pj


def pair_list(
    positions: np.ndarray, box: float, cutoff: float, *, max_cells: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """All pairs i < j with minimum-image distance < ``cutoff``, sorted by (i, j).

    Parameters
    ----------
    positions : (n, 3) [length] (any real values; wrapped); box : L [length];
    cutoff : search radius r_s [length], < L/2; max_cells : cap on cells per side
        (default ⌈2 n^{1/3}⌉).

    Returns
    -------
    (i, j) int64 arrays.
    """
    box = positive("box", box)
    cutoff = positive("cutoff", cutoff)
    if cutoff >= 0.5 * box:
        raise ValueError(f"cutoff must be < box/2 = {0.5 * box}, got {cutoff}")
    x = np.ascontiguousarray(positions, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"positions must have shape (n, 3), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("positions must be finite")
    n = x.shape[0]
    cap = max_cells if max_cells is not None else max(3, math.ceil(2.0 * n ** (1.0 / 3.0)))
    m = min(int(box / cutoff), int(cap))
    if m < 3:
        return _all_pairs(x, box, cutoff)
    return _cell_pairs(x, box, cutoff, m, _HALF_SHELL)


def pair_keys(i: np.ndarray, j: np.ndarray, n: int) -> np.ndarray:
    """Sort keys i·n + j of pairs (int64)."""
    return np.asarray(i, dtype=np.int64) * int(n) + np.asarray(j, dtype=np.int64)


def brute_force_pairs(
    positions: np.ndarray, box: float, cutoff: float
) -> tuple[np.ndarray, np.ndarray]:
    """Plain-numpy all-pairs twin of :func:`pair_list` (tests only; O(n²) memory)."""
    x = np.asarray(positions, dtype=float)
    d = x[None, :, :] - x[:, None, :]
    d -= box * np.floor(d / box + 0.5)
    r2 = np.sum(d * d, axis=-1)
    i, j = np.nonzero(np.triu(r2 < cutoff**2, k=1))
    return i.astype(np.int64), j.astype(np.int64)
