"""Ablation of one adhesion-controlled scene: what each numerical shortcut and physics term changes.

The base is the committed St_k = 5.8, Ad = 13 run (seed 1); each ablation run
(``validation.matrix.ABLATIONS``) switches one thing: the full JKR stiffness with the paper's
dt_C instead of the reduced stiffness, interpolation of the fluid every particle step instead
of once per fluid step, one exact step per fluid step for particles with no neighbour in reach
instead of the particle steps, hit-and-stick rigid agglomerates instead of JKR contacts, one-way
instead of two-way coupling, no lift, no lubrication. For each: the change of Γ/Γ0 (t ≥ 2), κ
at t_end (Eq. 14 fit and from M0), the fraction in agglomerates, the per-collision sticking
fraction, Θ of Eq. (16), in units of the seed ensemble's run-to-run spread σ of the same
quantity (case ``seed_spread``), and the wall time against the base run's.

A numerical shortcut is justified when it changes nothing beyond 3σ; a physics term whose
removal changes nothing beyond 3σ is one that this scene need not compute.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.ensemble import ensembles, seed_table, spread
from validation.matrix import ABLATION_BASE, ABLATIONS
from validation.reference import ReferenceRun, paper_runs

TITLE = "Ablation at St_k = 5.8, Ad = 13: each shortcut and physics term against the seed spread"
#: The compared quantities: column of :func:`seed_table` → label.
QUANTITIES = {
    "gamma_over_gamma0": "Γ/Γ0",
    "kappa_fit_t20": "κ fit (t = 20)",
    "kappa_m0_t20": "κ from M0 (t = 20)",
    "in_agglomerates_t20": "in agglomerates (t = 20)",
    "sticking": "sticking fraction",
    "theta_eq16": "Θ of Eq. (16)",
}
SHORTCUTS = ("full_stiffness", "interpolate_every_step", "exact_flight", "hit_and_stick")


def _verdict(kind: str, sigmas: float, settings) -> str:
    within = sigmas <= settings.sigmas
    if kind == "shortcut":
        return "the shortcut is justified" if within else "the shortcut changes the result"
    return "the scene could do without the term" if within else "the scene needs the term"


@dataclass(frozen=True)
class Settings:
    sigmas: float = 3.0
    fast: bool = False


def _base_and_noise(fast: bool) -> tuple[ReferenceRun | None, pd.Series]:
    """The base run (seed 1) and the seed ensemble's std of every quantity."""
    key = (*ABLATION_BASE, "jkr")
    group = ensembles().get(key, [])
    base = next((r for r in group if r.seed == 1), None)
    if base is None:
        base = next(
            (
                r
                for r in paper_runs(contacts=("jkr",))
                if (r.stokes, r.adhesion) == tuple(ABLATION_BASE)
            ),
            None,
        )
    if len(group) >= 2:
        s = spread(seed_table(group, fast=fast)).set_index("quantity")["std"]
    else:
        s = pd.Series({q: math.nan for q in QUANTITIES})
    return base, s


def compare(
    run: ReferenceRun, base_row: pd.Series, base_wall: float, noise: pd.Series, fast: bool
) -> dict:
    """One ablation run against the base: values, differences and their size in σ."""
    row_v = seed_table([run], fast=fast).iloc[0]
    out = {"switch": run.ablation, "run": run.name}
    for q in QUANTITIES:
        v, b, s = float(row_v[q]), float(base_row[q]), float(noise.get(q, math.nan))
        out[q] = v
        out[f"{q}_change"] = v / b - 1.0 if b else math.nan
        out[f"{q}_sigmas"] = (v - b) / s if s > 0 else math.nan
    out["wall_time_ratio"] = run.wall_time / base_wall if base_wall > 0 else math.nan
    out["wall_min"] = run.wall_time / 60.0
    return out


def run(settings: Settings = Settings()) -> CaseResult:
    base, noise = _base_and_noise(settings.fast)
    variants = {
        r.ablation: r for r in paper_runs(contacts=("jkr", "hit-and-stick"), ablations=True)
    }
    checks: list[Check] = []
    rows: list[dict] = []
    if base is not None:
        base_row = seed_table([base], fast=settings.fast).iloc[0]
        for switch in ABLATIONS:
            r = variants.get(switch)
            if r is None:
                continue
            rows.append(compare(r, base_row, base.wall_time, noise, settings.fast))
    frame = pd.DataFrame(rows)
    for row in rows:
        kind = "shortcut" if row["switch"] in SHORTCUTS else "physics term"
        for q in ("gamma_over_gamma0", "kappa_m0_t20"):
            z = row[f"{q}_sigmas"]
            checks.append(
                Check(
                    f"{QUANTITIES[q]} with {row['switch'].replace('_', ' ')} within "
                    f"{settings.sigmas:g}σ of the base run ({kind})",
                    abs(z),
                    0.0,
                    settings.sigmas,
                    kind="at-most",
                    required=False,
                    note=f"change {row[f'{q}_change']:+.1%}; " + _verdict(kind, abs(z), settings),
                )
            )
    done = set(frame["switch"]) if rows else set()
    for switch in ABLATIONS:
        if switch not in done:
            checks.append(
                Check(
                    f"ablation run committed: {switch.replace('_', ' ')}",
                    0.0,
                    1.0,
                    0.0,
                    kind="absolute",
                    required=False,
                    note=f"python -m validation refresh paper128_St5.8_Ad13_ablation_{switch}",
                )
            )
    checks.append(
        Check(
            "seed spread σ of Γ/Γ0 known for the base scene (≥ 2 seeds)",
            float(np.isfinite(noise.get("gamma_over_gamma0", math.nan))),
            1.0,
            0.0,
            kind="absolute",
            note="the error bar every ablation difference is measured in",
        )
    )
    fig, (ax,) = new_figure(width=6.0)
    if rows:
        qs = list(QUANTITIES)
        width = 0.8 / len(qs)
        x = np.arange(len(rows))
        for k, q in enumerate(qs):
            ax.bar(x + k * width, [r[f"{q}_sigmas"] for r in rows], width, label=QUANTITIES[q])
        ax.axhspan(-settings.sigmas, settings.sigmas, color="0.9", zorder=0)
        ax.set_xticks(x + 0.4 - width / 2, [r["switch"].replace("_", "\n") for r in rows])
        ax.set_ylabel("change against the base run [seed σ]")
        ax.legend(fontsize=6)
    else:
        ax.text(0.5, 0.5, "no ablation run committed yet", ha="center", transform=ax.transAxes)
        ax.set_axis_off()
    text = (
        f"Base: {base.label if base else 'missing'}, wall time "
        f"{base.wall_time / 60.0 if base else math.nan:.0f} min. The grey band is "
        f"±{settings.sigmas:g} seed σ.\n\n"
    )
    text += markdown_table(frame) if rows else "No ablation run is committed yet.\n"
    return CaseResult("ablation", TITLE, checks, {"ablation": frame}, {"ablation": fig}, text)
