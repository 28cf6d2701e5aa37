"""Uncertainty and sensitivity of a sweep's outputs.

- :func:`output_quantiles`: mean, standard deviation and quantiles of every output over the
  design points (the output distribution induced by the input distributions of a sampled
  sweep).
- :func:`sobol_indices`: first-order S_i and total-order S_Ti Sobol indices with bootstrap
  confidence intervals from Saltelli's sample (``method = "saltelli"``), estimated with SALib
  (Saltelli et al. 2010 for S_i, Jansen 1999 for S_Ti). For a model y = f(x) with
  independent inputs, S_i = V[E(y|x_i)]/V(y) is the share of the output variance explained by
  x_i alone, S_Ti = E[V(y|x_~i)]/V(y) the share in which x_i takes part, interactions
  included; Σ S_i ≤ 1 ≤ Σ S_Ti, equal for an additive model.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from smolagg.sweep.spec import SweepSpec

#: Quantile levels reported for every output.
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)


def output_quantiles(
    results: pd.DataFrame, columns: Sequence[str], levels: Sequence[float] = QUANTILES
) -> pd.DataFrame:
    """One row per output column: count (finite values), mean, std, min, the ``levels``
    quantiles (columns ``q05``, ``q50``, …) and max, over the points with status ``ok``."""
    ok = results[results["status"] == "ok"] if "status" in results else results
    rows = []
    for col in columns:
        x = ok[col].to_numpy(dtype=float)
        x = x[np.isfinite(x)]
        row: dict[str, float | str | int] = {"output": col, "count": int(x.size)}
        if x.size:
            row.update(mean=float(x.mean()), std=float(x.std(ddof=1)) if x.size > 1 else 0.0)
            row["min"] = float(x.min())
            for q, v in zip(levels, np.quantile(x, levels), strict=True):
                row[f"q{round(100 * q):02d}"] = float(v)
            row["max"] = float(x.max())
        rows.append(row)
    return pd.DataFrame(rows)


def sobol_indices(
    spec: SweepSpec,
    results: pd.DataFrame,
    columns: Sequence[str] | None = None,
    *,
    confidence: float = 0.95,
    resamples: int = 200,
    seed: int = 0,
) -> pd.DataFrame:
    """Sobol indices of each output for each parameter of a Saltelli sweep.

    Returns a tidy DataFrame: output, parameter, S1, S1_conf, ST, ST_conf (half-widths of the
    ``confidence`` bootstrap intervals) and note (why an output has NaN indices: a failed or
    undefined point, or no variance; "" otherwise). Needs every point of the sweep.
    """
    if spec.method != "saltelli":
        raise ValueError("Sobol indices need a sweep with sample.method = 'saltelli'")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1); got {confidence!r}")
    results = results.sort_values("point_id")
    ids = results["point_id"].to_numpy()
    if len(ids) != spec.n_points or not np.array_equal(ids, np.arange(spec.n_points)):
        raise ValueError(f"Sobol indices need all {spec.n_points} points; the sweep has {len(ids)}")
    columns = spec.outputs.columns if columns is None else list(columns)
    frames = [
        saltelli_indices(
            results[col].to_numpy(dtype=float),
            spec.names,
            confidence=confidence,
            resamples=resamples,
            seed=seed,
        ).assign(output=col)
        for col in columns
    ]
    out = pd.concat(frames, ignore_index=True)
    return out[["output", "parameter", "S1", "S1_conf", "ST", "ST_conf", "note"]]


def unusable_reason(y: np.ndarray) -> str:
    """Why Sobol indices of outputs ``y`` cannot be estimated ("" when they can): an output
    not defined at some points (e.g. κ once a scene has gelled) or constant over the sample
    (no variance to apportion)."""
    y = np.asarray(y, dtype=float)
    bad = int(np.count_nonzero(~np.isfinite(y)))
    if bad:
        return f"not defined at {bad} of {y.size} points"
    if not np.ptp(y) > 1e-14 * max(1.0, float(np.max(np.abs(y)))):
        return "constant over the sample"
    return ""


def saltelli_indices(
    y: np.ndarray,
    names: Sequence[str],
    *,
    confidence: float = 0.95,
    resamples: int = 200,
    seed: int = 0,
) -> pd.DataFrame:
    """S1, S1_conf, ST, ST_conf per parameter from outputs ``y`` on Saltelli's sample
    (ordered as :func:`smolagg.sweep.spec.saltelli_unit_sample`); NaN, with the reason in
    ``note`` (:func:`unusable_reason`), when ``y`` has a non-finite value or no variance."""
    from SALib.analyze import sobol

    d = len(names)
    y = np.asarray(y, dtype=float)
    if y.size % (d + 2):
        raise ValueError(f"Saltelli's sample has n (d + 2) points; got {y.size} for d = {d}")
    keys = ("S1", "S1_conf", "ST", "ST_conf")
    note = unusable_reason(y)
    if not note:
        problem = {"num_vars": d, "names": list(names), "bounds": [[0.0, 1.0]] * d}
        si = sobol.analyze(
            problem,
            y,
            calc_second_order=False,
            num_resamples=resamples,
            conf_level=confidence,
            print_to_console=False,
            seed=seed,
        )
        values = {k: np.asarray(si[k], dtype=float) for k in keys}
    else:
        values = {k: np.full(d, np.nan) for k in keys}
    return pd.DataFrame({"parameter": list(names), **values, "note": note})
