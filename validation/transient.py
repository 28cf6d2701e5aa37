"""The start-up of the DNS-DEM's collision rate, and the PBE on the DNS-DEM's collision clock.

dnsdem releases its particles uniformly at the fluid velocity; preferential concentration and
the relative velocities of inertial particles need a few τ_p to build up, so the monomer
collision rate Γ(1,1) starts at about half its later value and, for heavier particles,
overshoots before it settles (docs/validation.md, "Start-up of the collision rate"). The PBE's
kernel is stationary from t = 0, so it collides more (or less) than the DNS-DEM in the first
T0 and carries that offset in κ(t) to the end.

A kernel modulated in time by a scalar, Γ(i, j; t) = f(t)·Γ(i, j), changes Eq. (11) only by
its clock: n(t) = n_stationary(τ(t)) with τ(t) = ∫₀ᵗ f(s) ds. With f measured from the
DNS-DEM's monomer collisions (normalised to its mean over t ≥ t_ref, the window the kernel
calibration uses), solving the stationary PBE at τ(t) shows how much of the κ error is the
start-up and how much the model.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from validation.reference import BOX_LENGTH, ReferenceRun

#: Window edges [T0] of the collision-rate history: fine where the rate changes fast.
HISTORY_EDGES = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 7.5, 10.0, 12.5, 15.0, 17.5, 20.0)
#: Start [T0] of the window the kernel calibration averages over (f = 1 there on average).
CLOCK_REFERENCE_FROM = 1.0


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
    # exposure on a fine grid: n_i and n_j are linear between snapshots, their product is not
    fine = np.union1d(np.linspace(edges[0], edges[-1], 40 * edges.size), edges)
    fine = fine[(fine >= t[0]) & (fine <= t[-1])]
    prod = np.interp(fine, t, ni) * np.interp(fine, t, nj) * (0.5 if like else 1.0)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (prod[1:] + prod[:-1]) * np.diff(fine))])
    exposure = volume * np.diff(np.interp(edges, fine, cum))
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


def monomer_kernel_history(run: ReferenceRun, edges=HISTORY_EDGES) -> pd.DataFrame:
    """Γ(1,1)/Γ0 of a run per time window (windows past the run's end are dropped)."""
    edges = np.asarray([e for e in edges if e <= run.t_end + 1e-9], dtype=float)
    times, x = run.distribution_matrix(1)
    c = run.primary_collisions()
    mono = c[(c["size_i"] == 1) & (c["size_j"] == 1)]["time"].to_numpy()
    h = pair_kernel_history(times, x[:, 0] * run.n_particles, None, mono, BOX_LENGTH**3, edges)
    h["gamma_over_gamma0"] = h.pop("gamma") / run.gamma0
    return h


def rate_factor(history: pd.DataFrame, t_ref: float = CLOCK_REFERENCE_FROM) -> np.ndarray:
    """f per window: its Γ over the mean Γ of the windows from ``t_ref`` on (all their
    collisions over all their exposure)."""
    hits = history["collisions"].to_numpy()
    exposure = history["exposure"].to_numpy()
    late = history["t_from"].to_numpy() >= t_ref - 1e-12
    if hits[late].sum() == 0:
        raise ValueError(f"no collisions at t ≥ t_ref = {t_ref} to normalise the rate by")
    mean_rate = hits[late].sum() / exposure[late].sum()  # total collisions over total exposure
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(exposure > 0, hits / exposure, np.nan) / mean_rate


def collision_clock(
    history: pd.DataFrame, times: np.ndarray, t_ref: float = CLOCK_REFERENCE_FROM
) -> np.ndarray:
    """τ(t) = ∫₀ᵗ f ds [T0] at ``times`` [T0], f piecewise constant on the history's windows
    (f = 1 past the last window)."""
    f = rate_factor(history, t_ref)
    f = np.where(np.isfinite(f) & (f > 0), f, 1.0)
    lo, hi = history["t_from"].to_numpy(), history["t_to"].to_numpy()
    t = np.asarray(times, dtype=float)
    tau = np.zeros_like(t)
    for a, b, fk in zip(lo, hi, f, strict=True):
        tau += fk * np.clip(np.minimum(t, b) - a, 0.0, None)
    return tau + np.clip(t - hi[-1], 0.0, None)
