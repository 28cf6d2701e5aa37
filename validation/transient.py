"""The start-up of the DNS-DEM's collision rate, and the PBE on the DNS-DEM's collision clock.

dnsdem releases its particles uniformly at the fluid velocity; preferential concentration and
the relative velocities of inertial particles need a few τ_p to build up, so the monomer
collision rate Γ(1,1) starts at about half its later value and, for heavier particles,
overshoots before it settles (docs/validation.md, "Start-up of the collision rate"). The PBE's
kernel is stationary from t = 0, so it collides more (or less) than the DNS-DEM in the first
T0 and carries that offset in κ(t) to the end.

A kernel modulated in time by a scalar, Γ(i, j; t) = f(t)·Γ(i, j), changes Eq. (11) only by
its clock: n(t) = n_stationary(τ(t)) with τ(t) = ∫₀ᵗ f(s) ds. With f measured from the
DNS-DEM's monomer collisions (:func:`validation.collision_rates.monomer_kernel_history`),
normalised to its mean over t ≥ t_ref (the window the kernel calibration uses), solving the
stationary PBE at τ(t) shows how much of the κ error is the start-up and how much the model.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

#: Start [T0] of the window the kernel calibration averages over (f = 1 there on average).
CLOCK_REFERENCE_FROM = 1.0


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
