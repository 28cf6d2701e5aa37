"""Collision rates measured in a DNS-DEM run: Γ(i, j) by agglomerate sizes and by time window.

From the collision log (the sizes of the two agglomerates just before each collision) and the
size distribution (every unit time): Γ_ij = C_ij / (V ∫ n_i n_j s_ij dt), with C_ij the
collisions between sizes i and j in the window, n = N/V linear between the snapshots and
s_ij = 1/2 for i = j (unordered pairs). This is the Γ(i, j) that Eq. (11) needs.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from validation.reference import BOX_LENGTH, ReferenceRun

#: Window edges [T0] of the collision-rate history: fine where the rate changes fast.
HISTORY_EDGES = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 7.5, 10.0, 12.5, 15.0, 17.5, 20.0)


def pair_kernel_history(
    snapshot_times: np.ndarray,
    counts_i: np.ndarray,
    counts_j: np.ndarray | None,
    collision_times: np.ndarray,
    volume: float,
    edges: np.ndarray,
) -> pd.DataFrame:
    """Γ_ij per time window [volume/time]: the collisions C in [t_a, t_b) over the exposure
    V·∫ n_i n_j s dt, with n = N/V linear between the snapshots and s = 1/2 for like pairs
    (``counts_j=None``).

    ``snapshot_times`` [T0] and ``counts_i``/``counts_j`` (numbers in the box) come from the size
    distribution; ``collision_times`` [T0] are the i–j collisions.
    """
    t = np.asarray(snapshot_times, dtype=float)
    ni = np.asarray(counts_i, dtype=float) / volume
    like = counts_j is None
    nj = ni if like else np.asarray(counts_j, dtype=float) / volume
    edges = np.asarray(edges, dtype=float)
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("snapshot_times must hold at least two increasing times")
    if edges.size < 2 or np.any(np.diff(edges) <= 0):
        raise ValueError("edges must hold at least two increasing times")
    # exposure, exact: between consecutive knots (snapshots and edges) n_i and n_j are linear,
    # so ∫ n_i n_j dt = h (2 a0 b0 + a0 b1 + a1 b0 + 2 a1 b1)/6
    knots = np.union1d(edges, t)
    knots = knots[(knots >= t[0]) & (knots <= t[-1])]
    a, b = np.interp(knots, t, ni), np.interp(knots, t, nj)
    seg = (
        np.diff(knots)
        * (2 * a[:-1] * b[:-1] + a[:-1] * b[1:] + a[1:] * b[:-1] + 2 * a[1:] * b[1:])
        / 6.0
    )
    cum = np.concatenate([[0.0], np.cumsum(seg)]) * (0.5 if like else 1.0)
    exposure = volume * np.diff(np.interp(edges, knots, cum))
    hits = np.histogram(np.asarray(collision_times, dtype=float), bins=edges)[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        gamma = np.where(exposure > 0, hits / exposure, np.nan)
    return pd.DataFrame(
        {
            "t_from": edges[:-1],
            "t_to": edges[1:],
            "collisions": hits,
            "exposure": exposure,
            "gamma": gamma,
            "counting_error": 1.0 / np.sqrt(np.maximum(hits, 1)),
        }
    )


def measured_kernel(run: ReferenceRun, max_size: int, t_from: float) -> pd.DataFrame:
    """Γ(i, j)/Γ0 [-] and the collision count for 1 ≤ i ≤ j ≤ max_size over t_from ≤ t ≤ t_end."""
    times, x = run.distribution_matrix(max_size)
    counts = x * run.n_particles  # agglomerates of each size in the box
    c = run.primary_collisions(t_from)
    lo = np.minimum(c["size_i"], c["size_j"]).to_numpy()
    hi = np.maximum(c["size_i"], c["size_j"]).to_numpy()
    when = c["time"].to_numpy()
    edges = np.array([t_from, run.t_end])
    rows = []
    for i in range(1, max_size + 1):
        for j in range(i, max_size + 1):
            h = pair_kernel_history(
                times,
                counts[:, i - 1],
                None if i == j else counts[:, j - 1],
                when[(lo == i) & (hi == j)],
                BOX_LENGTH**3,
                edges,
            ).iloc[0]
            rows.append(
                {"i": i, "j": j, "collisions": int(h.collisions), "dns": h.gamma / run.gamma0}
            )
    return pd.DataFrame(rows)


def monomer_kernel_history(run: ReferenceRun, edges=HISTORY_EDGES) -> pd.DataFrame:
    """Γ(1,1)/Γ0 of a run per time window (windows past the run's end are dropped)."""
    edges = np.asarray([e for e in edges if e <= run.t_end + 1e-9], dtype=float)
    times, x = run.distribution_matrix(1)
    c = run.primary_collisions()
    mono = c[(c["size_i"] == 1) & (c["size_j"] == 1)]["time"].to_numpy()
    h = pair_kernel_history(times, x[:, 0] * run.n_particles, None, mono, BOX_LENGTH**3, edges)
    h["gamma_over_gamma0"] = h.pop("gamma") / run.gamma0
    return h
