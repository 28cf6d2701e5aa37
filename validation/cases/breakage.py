"""Breakage and restructuring in the DNS-DEM: the paper's first explanation for its t = 20
deviation (Sec. III C), measured.

From the collision log: how many collisions stuck (the contact outlived ``stick_time``), how
many of those bonds broke later and after how long, and how many re-contacts happened inside
an agglomerate (restructuring). Where bonds never break, breakage cannot explain a κ error;
where they do, the PBE's Θ (which counts net growth) is below the per-collision sticking
fraction by about the broken share.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.reference import paper_runs

TITLE = "Breakage and restructuring of agglomerates in the DNS-DEM"


@dataclass(frozen=True)
class Settings:
    strong_adhesion: float = 50.0
    fast: bool = False


def run(settings: Settings = Settings()) -> CaseResult:
    rows, checks, lifetimes = [], [], []
    for r in paper_runs():
        if r.contact == "ghost":
            continue
        c = r.collisions
        x = c[~c["intra"]]
        stuck = x[x["stuck"]]
        broken = stuck[stuck["t_break"].notna()]
        life = broken["duration"].to_numpy(dtype=float)
        rows.append(
            {
                "run": r.label,
                "Ad": r.adhesion,
                "collisions": len(x),
                "stuck": len(stuck),
                "stuck_then_broken": len(broken),
                "broken_share": len(broken) / max(len(stuck), 1),
                "median_bond_life_T0": float(np.median(life)) if life.size else np.nan,
                "intra_recontacts": int(c["intra"].sum()),
                "all_breaks": int(r.metadata["counters"]["breaks"]),
            }
        )
        lifetimes.append((r, life))
        if r.adhesion >= settings.strong_adhesion:
            checks.append(
                Check(
                    f"no bond breaks at Ad = {r.adhesion:g} (strong adhesion)",
                    float(r.metadata["counters"]["breaks"]),
                    0.0,
                    0.0,
                    kind="at-most",
                    note="so breakage cannot explain the κ error there",
                )
            )
        else:
            checks.append(
                Check(
                    f"share of stuck bonds that break later, Ad = {r.adhesion:g}",
                    len(broken) / max(len(stuck), 1),
                    0.0,
                    0.10,
                    kind="at-most",
                    required=False,
                    note="a PBE without breakage counts these as agglomerates",
                )
            )
    frame = pd.DataFrame(rows)
    fig, (ax,) = new_figure()
    for r, life in lifetimes:
        if life.size:
            ax.hist(life, bins=np.logspace(-2, 1.5, 30), alpha=0.6, label=f"Ad = {r.adhesion:g}")
    ax.set_xscale("log")
    ax.set_xlabel("life of a stuck bond that broke [T0]")
    ax.set_ylabel("bonds")
    ax.legend(fontsize=7)
    text = ""
    weak = frame[frame["Ad"] < settings.strong_adhesion]
    for row in weak.itertuples():
        run = next(r for r, _ in lifetimes if r.label == row.run)
        net = float(run.summary["sticking_fraction"]) * (1.0 - row.broken_share)
        text += (
            f"{row.run}: per-collision sticking {run.summary['sticking_fraction']:.3f} × "
            f"(1 − {row.broken_share:.2f} broken later) = {net:.3f} net — the Θ that Eq. (16) "
            "infers from κ(t) is of this size (case fig6_theta).\n\n"
        )
    text += markdown_table(frame)
    return CaseResult("breakage", TITLE, checks, {"breakage": frame}, {"bond_life": fig}, text)
