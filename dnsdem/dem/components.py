"""Connected components of the contact graph: one union-find for the whole DEM.

The agglomerates of a snapshot (:mod:`dnsdem.dem.agglomerates`), the agglomerate sizes of the
collision log (:mod:`dnsdem.dem.collisions`) and the rigid bodies of the ``"hit-and-stick"``
kernel (:mod:`dnsdem.dem.rigid`) are all components of the graph whose edges are the pairs in
contact. Each component is represented by its smallest member (the union links the larger root
to the smaller one), so labels numbered by first appearance in index order do not depend on the
order of the bonds.
"""

from __future__ import annotations

import numba
import numpy as np

from smolagg._jit import JIT, LOOP

__all__ = ["component_labels", "find", "link", "union_bonds"]


@numba.extending.register_jitable(**LOOP)
def find(parent, a):
    """Root of element a in the forest ``parent`` (int64 array), with path halving."""
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = parent[a]
    return a


@numba.extending.register_jitable(**LOOP)
def link(parent, a, b):
    """Union of the sets of a and b: the larger root points to the smaller. Returns the root."""
    ra = find(parent, a)
    rb = find(parent, b)
    if ra != rb:
        parent[max(ra, rb)] = min(ra, rb)
    return min(ra, rb)


@numba.extending.register_jitable(**LOOP)
def union_bonds(parent, i, j, bonded):
    """Link the pairs (i[k], j[k]) with ``bonded[k] != 0`` into the forest ``parent``."""
    for k in range(i.shape[0]):
        if bonded[k] != 0:
            link(parent, i[k], j[k])


@numba.njit(**JIT)
def _labels(n, i, j):  # pragma: no cover - compiled
    parent = np.arange(n)
    union_bonds(parent, i, j, np.ones(i.shape[0], np.int8))
    labels = np.empty(n, np.int64)
    label_of_root = np.full(n, -1, np.int64)
    count = 0
    for q in range(n):
        r = find(parent, q)
        if label_of_root[r] < 0:
            label_of_root[r] = count
            count += 1
        labels[q] = label_of_root[r]
    return labels


def component_labels(n: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Component label of each of n particles, given bonds (i, j): 0 … n_components − 1,
    numbered in the order of each component's smallest member."""
    i = np.ascontiguousarray(i, dtype=np.int64)
    j = np.ascontiguousarray(j, dtype=np.int64)
    if i.shape != j.shape or i.ndim != 1:
        raise ValueError("i and j must be 1-D arrays of the same length")
    if i.size and (min(i.min(), j.min()) < 0 or max(i.max(), j.max()) >= n):
        raise ValueError(f"bond indices must be in [0, {n})")
    return _labels(int(n), i, j)
