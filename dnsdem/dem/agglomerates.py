"""Agglomerates as connected components of the contact graph (seed Sec. III.A;
``docs/dem-models.md``, agglomerates).

* components: :func:`dnsdem.dem.components.component_labels` (union-find) on the pairs in
  contact; A = component size; n(A) = count/V, n0 = N/V, P(A) = A n(A)/n0.
* gyration radius (A ≥ 3): R_g = (Σ|X_i − X̄|²/A)^{1/2} of the centres after periodic unwrapping
  (breadth-first search over the contact bonds, adding minimum-image bond vectors); R_g(2) =
  √1.6 r_p and R_g(1) = r_p (seed).
* (χ, D_f) of seed Eq. (13) from :func:`smolagg.fractal.fit_fractal_structure` on 3 ≤ A ≤ 12;
  κ of seed Eq. (14) from :func:`smolagg.distribution.fit_kappa`.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from dnsdem.dem.components import component_labels
from smolagg.distribution import KappaFit, fit_kappa
from smolagg.fractal import FractalFit, fit_fractal_structure

__all__ = [
    "AgglomerateSnapshot",
    "component_labels",
    "gyration_radii",
    "snapshot",
    "unwrap_component",
]


def unwrap_component(
    members: np.ndarray, positions: np.ndarray, i: np.ndarray, j: np.ndarray, box: float
) -> np.ndarray:
    """Unwrapped positions (A, 3) of one component: breadth-first over its bonds from the first
    member, each neighbour placed at its parent plus the minimum-image bond vector."""
    members = np.asarray(members, dtype=np.int64)
    local = {int(q): k for k, q in enumerate(members)}
    adj: dict[int, list[int]] = {int(q): [] for q in members}
    for a, b in zip(i.tolist(), j.tolist(), strict=True):
        if a in local and b in local:
            adj[a].append(b)
            adj[b].append(a)
    out = np.empty((members.size, 3))
    seen = np.zeros(members.size, dtype=bool)
    root = int(members[0])
    out[0] = positions[root]
    seen[0] = True
    queue = deque([root])
    while queue:
        a = queue.popleft()
        xa = out[local[a]]
        for b in adj[a]:
            kb = local[b]
            if not seen[kb]:
                d = positions[b] - positions[a]
                d -= box * np.floor(d / box + 0.5)
                out[kb] = xa + d
                seen[kb] = True
                queue.append(b)
    if not np.all(seen):
        raise ValueError("members are not connected by the given bonds")
    return out


def gyration_radii(
    positions: np.ndarray,
    labels: np.ndarray,
    i: np.ndarray,
    j: np.ndarray,
    box: float,
    radius: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(size A, R_g) of every component; R_g(1) = r_p, R_g(2) = √1.6 r_p, else from the
    unwrapped centres [L0]."""
    labels = np.asarray(labels)
    counts = np.bincount(labels)
    rg = np.where(counts == 1, radius, math.sqrt(1.6) * radius).astype(float)
    big = np.nonzero(counts >= 3)[0]
    if big.size:
        i = np.asarray(i, dtype=np.int64)
        j = np.asarray(j, dtype=np.int64)
        order = np.argsort(labels, kind="stable")
        starts = np.concatenate([[0], np.cumsum(counts)])
        bond_label = labels[i] if i.size else np.zeros(0, dtype=np.int64)
        for c in big:
            members = order[starts[c] : starts[c + 1]]
            sel = bond_label == c
            xu = unwrap_component(members, positions, i[sel], j[sel], box)
            rg[c] = math.sqrt(np.mean(np.sum((xu - xu.mean(axis=0)) ** 2, axis=1)))
    return counts.astype(np.int64), rg


@dataclass(frozen=True)
class AgglomerateSnapshot:
    """Agglomerates at one time.

    Attributes
    ----------
    time : t [T0]; n_particles : N; volume : V [L0³]; radius : r_p [L0]
    sizes : A of every agglomerate (singlets included); gyration_radius : R_g [L0] of each
    """

    time: float
    n_particles: int
    volume: float
    radius: float
    sizes: np.ndarray
    gyration_radius: np.ndarray

    @property
    def largest(self) -> int:
        """Size of the largest agglomerate."""
        return int(self.sizes.max()) if self.sizes.size else 0

    def size_distribution(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, n(A)/n0, P(A)) for the sizes present; Σ P(A) = 1."""
        a, cnt = np.unique(self.sizes, return_counts=True)
        n_over_n0 = cnt / self.n_particles
        return a, n_over_n0, a * n_over_n0

    def kappa_fit(self, **kwargs) -> KappaFit | None:
        """κ of seed Eq. (14), n(A)/n0 = β(κ)e^{−A/κ}, by :func:`smolagg.distribution.fit_kappa`
        (keywords passed on); None if the fit is not defined (e.g. only singlets)."""
        a, n_over_n0, _ = self.size_distribution()
        try:
            return fit_kappa(n_over_n0, a, **kwargs)
        except ValueError:
            return None

    def fractal_fit(self, min_size: int = 3, max_size: int = 12) -> FractalFit | None:
        """(χ, D_f) of seed Eq. (13) on min_size ≤ A ≤ max_size, or None with too few samples."""
        sel = (self.sizes >= min_size) & (self.sizes <= max_size)
        a = self.sizes[sel]
        if np.unique(a).size < 2 or a.size < 3:
            return None
        return fit_fractal_structure(a, self.gyration_radius[sel], self.radius)


def snapshot(
    time: float,
    positions: np.ndarray,
    bonds_i: np.ndarray,
    bonds_j: np.ndarray,
    box: float,
    radius: float,
) -> AgglomerateSnapshot:
    """Agglomerates of the contact graph given by the bonds (pairs in contact)."""
    n = positions.shape[0]
    labels = component_labels(n, bonds_i, bonds_j)
    sizes, rg = gyration_radii(positions, labels, bonds_i, bonds_j, box, radius)
    return AgglomerateSnapshot(float(time), int(n), float(box) ** 3, float(radius), sizes, rg)
