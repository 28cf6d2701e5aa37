"""Seed ensembles of the DNS-DEM reference: runs of one scene with different particle seeds,
their per-seed table and their spread (the reference's own error bar)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from validation.metrics import T_TRANSIENT, dns_metrics, kernel_mean
from validation.predict import theta_sources
from validation.reference import ReferenceRun, paper_runs

#: Times of the per-seed κ and agglomerated fraction [T0].
TIMES = (5.0, 10.0, 15.0, 20.0)
#: The (St_k, Ad) whose ensemble gives :func:`reference_spread` among ensembles of as many
#: seeds (the intermediate adhesion, where both sticking and breakage matter).
REFERENCE_SPREAD_SCENE = (5.8, 13.0)


def ensembles(runs: list[ReferenceRun] | None = None) -> dict[tuple, list[ReferenceRun]]:
    """Runs of the same scene (St_k, Ad, contact) with different seeds, two or more each."""
    runs = paper_runs(contacts=("jkr",), seeds=None) if runs is None else runs
    groups: dict[tuple, list[ReferenceRun]] = {}
    for r in runs:
        groups.setdefault((r.stokes, r.adhesion, r.contact), []).append(r)
    return {k: sorted(v, key=lambda r: r.seed) for k, v in groups.items() if len(v) >= 2}


def seed_table(runs: list[ReferenceRun], fast: bool = False) -> pd.DataFrame:
    """One row per seed: Γ/Γ0 (t ≥ 2), its counting error, sticking, ⟨v_cn⟩, Θ (Eq. 16, not
    in fast mode), and κ fit, κ from M0, fraction in agglomerates at :data:`TIMES`."""
    rows = []
    for r in runs:
        m = dns_metrics(r, np.array(TIMES))
        n_coll = len(r.primary_collisions(T_TRANSIENT))
        row = {
            "seed": r.seed,
            "gamma_over_gamma0": kernel_mean(r, T_TRANSIENT),
            "counting_error": 1.0 / math.sqrt(max(n_coll, 1)),
            "sticking": float(r.summary["sticking_fraction"]),
            "mean_v_cn": float(r.summary["mean_v_cn"]),
            "theta_eq16": math.nan if fast else theta_sources(r)["eq16"],
        }
        for t, kf, km, fa in zip(
            m["t_T0"], m["kappa_fit"], m["kappa_m0"], m["in_agglomerates"], strict=True
        ):
            row[f"kappa_fit_t{t:g}"] = kf
            row[f"kappa_m0_t{t:g}"] = km
            row[f"in_agglomerates_t{t:g}"] = fa
        rows.append(row)
    return pd.DataFrame(rows)


def spread(table: pd.DataFrame) -> pd.DataFrame:
    """Mean, sample standard deviation and relative spread (std/mean) of every column."""
    cols = [c for c in table.columns if c != "seed"]
    mean = table[cols].mean()
    std = table[cols].std(ddof=1)
    return pd.DataFrame(
        {"quantity": cols, "mean": mean.values, "std": std.values, "relative": (std / mean).values}
    )


def reference_spread(runs: list[ReferenceRun] | None = None) -> dict:
    """The relative seed-to-seed spread (std/mean) of the largest committed ensemble (ties:
    :data:`REFERENCE_SPREAD_SCENE`), in the
    terms of a model error: κ (Eq. 14 fit) and κ from M0 as their largest over :data:`TIMES`,
    the agglomerated fraction at the last time and Γ/Γ0 (t ≥ 2), with the ensemble it comes
    from; empty without an ensemble."""
    groups = ensembles(runs)
    if not groups:
        return {}
    # the most seeds; among equals the intermediate adhesion of the ablation base
    (st, ad, contact), members = max(
        groups.items(), key=lambda kv: (len(kv[1]), kv[0][:2] == REFERENCE_SPREAD_SCENE)
    )
    rel = spread(seed_table(members, fast=True)).set_index("quantity")["relative"]
    return {
        "kappa_fit": float(max(rel[f"kappa_fit_t{t:g}"] for t in TIMES)),
        "kappa_m0": float(max(rel[f"kappa_m0_t{t:g}"] for t in TIMES)),
        "agglomerated": float(rel[f"in_agglomerates_t{TIMES[-1]:g}"]),
        "gamma": float(rel["gamma_over_gamma0"]),
        "basis": f"{len(members)} seeds of St_k = {st:g}, Ad = {ad:g} ({contact})",
    }
