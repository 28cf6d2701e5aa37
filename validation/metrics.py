"""The same estimators on both sides: κ by the Eq. (14) fit and from M0, the fraction of
primaries in agglomerates, Γ/Γ0, and the relative errors the cases report.

Both DNS-DEM tables and smolagg's n(t, A) go through :func:`distribution_metrics`, so a
difference between the two is a difference of the distributions, not of the estimators.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from smolagg.distribution import PAPER_THRESHOLD, fit_kappa, kappa_from_number
from validation.reference import ReferenceRun

#: Start of the comparison window [T0]. The DNS-DEM releases its particles at the fluid
#: velocity; their relative velocities need about τ_p (1.8 T0 at St_k = 5.8) to build up (Γ/Γ0
#: is half its plateau in the first unit of time), while the PBE's kernel is stationary from
#: t = 0. κ errors are taken over t ≥ T_TRANSIENT; the first output time is reported apart.
T_TRANSIENT = 2.0


def distribution_metrics(
    times: np.ndarray, n_over_n0: np.ndarray, threshold: float = PAPER_THRESHOLD
) -> pd.DataFrame:
    """Per time: κ (Eq. 14 fit, β tied), its fit's rms log residual, κ from M0, M0/n0 and the
    fraction of primaries in agglomerates (A ≥ 2), from n(A)/n0 rows (sizes 1..N)."""
    x = np.atleast_2d(np.asarray(n_over_n0, dtype=float))
    rows = []
    for t, row in zip(np.asarray(times, dtype=float), x, strict=True):
        m0 = float(row.sum())
        fit = fit_kappa(row, threshold=threshold) if np.any(row >= threshold) else None
        rows.append(
            {
                "t_T0": float(t),
                "kappa_fit": fit.kappa if fit is not None else np.nan,
                "rms_log_residual": fit.rms_log_residual if fit is not None else np.nan,
                "kappa_m0": float(kappa_from_number(m0)),
                "m0_over_n0": m0,
                "in_agglomerates": 1.0 - float(row[0]),
            }
        )
    return pd.DataFrame(rows)


def dns_metrics(run: ReferenceRun, times: np.ndarray | None = None) -> pd.DataFrame:
    """:func:`distribution_metrics` of a DNS-DEM run at its output times (or the given ones),
    with Γ/Γ0 of the unit time bin that ends at each time (NaN at t = 0)."""
    t, n = run.distribution_matrix()
    frame = distribution_metrics(t, n)
    frame["gamma_over_gamma0"] = _kernel_at(run, frame["t_T0"].to_numpy())
    if times is not None:
        keep = np.isin(np.round(frame["t_T0"], 9), np.round(np.asarray(times, float), 9))
        frame = frame[keep].reset_index(drop=True)
    return frame


def _kernel_at(run: ReferenceRun, times: np.ndarray) -> np.ndarray:
    """Γ/Γ0 of the kernel table's bin whose right edge is at each time (NaN if none)."""
    k = run.kernel
    centre = k["time"].to_numpy()
    width = float(np.median(np.diff(centre))) if centre.size > 1 else 1.0
    right = centre + 0.5 * width
    out = np.full(times.size, np.nan)
    for i, t in enumerate(times):
        j = np.flatnonzero(np.isclose(right, t, atol=1e-6 * width))
        if j.size:
            out[i] = float(k["gamma_over_gamma0"].to_numpy()[j[0]])
    return out


def kernel_mean(run: ReferenceRun, t_from: float = 1.0, t_to: float | None = None) -> float:
    """Γ/Γ0 averaged over the kernel table's bins in [t_from, t_to] (collision-count weighted:
    the bins are of equal width, so the plain mean)."""
    k = run.kernel
    t_to = run.t_end if t_to is None else t_to
    sel = (k["time"] > t_from) & (k["time"] < t_to)
    return float(k.loc[sel, "gamma_over_gamma0"].mean())


def relative_error(predicted, reference) -> np.ndarray:
    """(predicted − reference)/reference, elementwise [-]."""
    p = np.asarray(predicted, dtype=float)
    r = np.asarray(reference, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return (p - r) / r


def max_abs_relative_error(predicted, reference) -> float:
    """max |(p − r)/r| over the finite entries [-] (NaN if there are none)."""
    e = np.abs(relative_error(predicted, reference))
    e = e[np.isfinite(e)]
    return float(e.max()) if e.size else float("nan")


def kappa_errors(predicted: pd.DataFrame, reference: pd.DataFrame, window) -> dict[str, float]:
    """The largest relative κ errors of a prediction's metrics against a run's over the rows
    ``window`` (a boolean mask): ``max_err_kappa_fit`` (Eq. 14 fit) and ``max_err_kappa_m0``."""
    return {
        f"max_err_{col}": max_abs_relative_error(predicted[col][window], reference[col][window])
        for col in ("kappa_fit", "kappa_m0")
    }
