"""The statistical error bar of the DNS-DEM reference: one scene run with several particle seeds.

The seeds change the particles' random initial positions (the fluid starts from the same
spun-up field and then evolves with the two-way coupling). The run-to-run spread of Γ/Γ0,
κ(t) (Eq. 14 fit and from M0), the fraction in agglomerates, the per-collision sticking
fraction, ⟨v_cn⟩ and Θ of Eq. (16) is the noise floor of every comparison with a single run:
a smolagg error smaller than it is not resolved by the reference. The spread of Γ/Γ0 is set
beside its Poisson counting error 1/√(collisions), which a single run can estimate by itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.ensemble import TIMES, ensembles, seed_table, spread
from validation.metrics import dns_metrics
from validation.reference import ReferenceRun

TITLE = "Seed ensemble: the run-to-run spread of Γ/Γ0, κ(t) and Θ (the reference's error bar)"
MIN_SEEDS = 3
__all__ = ["MIN_SEEDS", "TIMES", "Settings", "assess", "ensembles", "run", "seed_table", "spread"]


@dataclass(frozen=True)
class Settings:
    fast: bool = False


def assess(
    runs: list[ReferenceRun], settings: Settings = Settings()
) -> tuple[list[Check], pd.DataFrame, pd.DataFrame]:
    """The checks, the per-seed table and the spread of one ensemble."""
    table = seed_table(runs, settings.fast)
    sp = spread(table).set_index("quantity")
    r0 = runs[0]
    tag = f"St_k = {r0.stokes:g}, Ad = {r0.adhesion:g}"
    g_rel = float(sp.loc["gamma_over_gamma0", "relative"])
    noise = float(table["counting_error"].mean())
    k_rel = max(float(sp.loc[f"kappa_fit_t{t:g}", "relative"]) for t in TIMES)
    checks = [
        Check(
            f"seeds missing for a {MIN_SEEDS}-seed ensemble, {tag}",
            max(MIN_SEEDS - len(runs), 0),
            0.0,
            0.0,
            kind="at-most",
            required=False,
        ),
        Check(
            f"seed spread of Γ/Γ0 within 3× its counting error, {tag}",
            g_rel / noise,
            0.0,
            3.0,
            kind="at-most",
            note=f"spread {g_rel:.1%}, counting error {noise:.1%}",
        ),
        Check(
            f"seed spread of κ(t) (Eq. 14 fit, max over t = 5–20) below 5 %, {tag}",
            k_rel,
            0.0,
            0.05,
            kind="at-most",
            required=False,
            note="the smallest κ error a single reference run resolves",
        ),
    ]
    return checks, table, sp


def run(settings: Settings = Settings()) -> CaseResult:
    checks, tables, texts = [], {}, []
    fig, axes = new_figure(ncols=2, width=4.6)
    groups = ensembles()
    for (st, ad, _contact), runs in groups.items():
        c, table, sp = assess(runs, settings)
        checks += c
        tag = f"St_k = {st:g}, Ad = {ad:g}"
        tables[f"St{st:g}_Ad{ad:g}_seeds"] = table
        tables[f"St{st:g}_Ad{ad:g}_spread"] = sp.reset_index()
        for s in runs:
            k = dns_metrics(s)
            axes[0].plot(k["t_T0"], k["kappa_fit"], "-", lw=1, label=f"{tag}, seed {s.seed}")
        axes[1].errorbar(
            table["seed"],
            table["gamma_over_gamma0"],
            yerr=table["counting_error"] * table["gamma_over_gamma0"],
            fmt="o",
            capsize=3,
            label=tag,
        )
        texts.append(f"### {tag}: {len(runs)} seeds\n\n{markdown_table(table)}\n")
        texts.append(f"Spread over the seeds:\n\n{markdown_table(sp.reset_index())}\n")
    if not groups:
        checks.append(
            Check("a seed ensemble committed", 0.0, 1.0, 0.0, kind="absolute", required=False)
        )
        texts.append("No scene has more than one seed committed yet.\n")
    axes[0].set_xlabel("t [T0]")
    axes[0].set_ylabel("κ (Eq. 14 fit)")
    axes[1].set_xlabel("seed")
    axes[1].set_ylabel("Γ/Γ0 (t ≥ 2) ± counting error")
    if groups:
        axes[0].legend(fontsize=6)
        axes[1].legend(fontsize=6)
    return CaseResult("seed_spread", TITLE, checks, tables, {"seeds": fig}, "\n".join(texts))
