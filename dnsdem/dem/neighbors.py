"""Periodic pair search with cell lists (``dnsdem-models.md`` §5, step 1).

The list holds every unordered pair (i < j) whose minimum-image centre distance is below a
search radius r_s = 2r_p + h_cut + 2 v_max dt_F + skin; it is built once per fluid step, and
contact histories are carried from one list to the next (:mod:`dnsdem.dem.state`). Pairs are
returned sorted by the key i·n + j, so that two lists can be merged with ``searchsorted``.

The compiled search bins the particles into an M³ grid of cells of side L/M ≥ r_s (M capped
near 1.5·n^{1/3}, so memory stays O(n)), then scans the 27 neighbouring cells of each particle.
For M < 3 it falls back to the all-pairs loop (tiny boxes in the tests).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from smolagg._checks import positive

__all__ = ["brute_force_pairs", "minimum_image", "pair_keys", "pair_list"]

_JIT = {"cache": True, "nogil": True, "fastmath": False}


@numba.extending.register_jitable
def minimum_image(d: float, box: float) -> float:
    """Minimum-image component of a displacement d [length] in a periodic box [length]."""
    return d - box * math.floor(d / box + 0.5)


@numba.extending.register_jitable
def _scan_cells(p, x, box, c2, m, cell, order, start, out, base, write):
    # Neighbours q > p of particle p in the 27 cells around it; written to out[base:] if
    # ``write``; returns their number.
    c = cell[p]
    cx = c // (m * m)
    cy = (c // m) % m
    cz = c % m
    k = 0
    for dx in range(-1, 2):
        for dy in range(-1, 2):
            for dz in range(-1, 2):
                nc = (((cx + dx) % m) * m + (cy + dy) % m) * m + (cz + dz) % m
                for s in range(start[nc], start[nc + 1]):
                    q = order[s]
                    if q <= p:
                        continue
                    ddx = minimum_image(x[q, 0] - x[p, 0], box)
                    ddy = minimum_image(x[q, 1] - x[p, 1], box)
                    ddz = minimum_image(x[q, 2] - x[p, 2], box)
                    if ddx * ddx + ddy * ddy + ddz * ddz < c2:
                        if write:
                            out[base + k] = q
                        k += 1
    return k


@numba.njit(**_JIT)
def _cell_pairs(x, box, cutoff, m):  # pragma: no cover - compiled
    n = x.shape[0]
    cell = np.empty(n, np.int64)
    cs = box / m
    for p in range(n):
        cx = int(math.floor((x[p, 0] % box) / cs)) % m  # noqa: RUF046
        cy = int(math.floor((x[p, 1] % box) / cs)) % m  # noqa: RUF046
        cz = int(math.floor((x[p, 2] % box) / cs)) % m  # noqa: RUF046
        cell[p] = (cx * m + cy) * m + cz
    order = np.argsort(cell, kind="mergesort")
    ncell = m * m * m
    start = np.zeros(ncell + 1, np.int64)
    for p in range(n):
        start[cell[p] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    c2 = cutoff * cutoff
    offs = np.zeros(n + 1, np.int64)
    dummy = np.empty(0, np.int64)
    for p in range(n):
        offs[p + 1] = offs[p] + _scan_cells(p, x, box, c2, m, cell, order, start, dummy, 0, False)
    pi = np.empty(offs[n], np.int64)
    pj = np.empty(offs[n], np.int64)
    for p in range(n):
        _scan_cells(p, x, box, c2, m, cell, order, start, pj, offs[p], True)
        a, b = offs[p], offs[p + 1]
        pi[a:b] = p
        if b - a > 1:
            pj[a:b] = np.sort(pj[a:b])
    return pi, pj


@numba.njit(**_JIT)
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
        (default ⌈1.5 n^{1/3}⌉).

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
    cap = max_cells if max_cells is not None else max(3, math.ceil(1.5 * n ** (1.0 / 3.0)))
    m = min(int(box / cutoff), int(cap))
    if m < 3:
        return _all_pairs(x, box, cutoff)
    return _cell_pairs(x, box, cutoff, m)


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
