"""Seed Table I: the statistics of dnsdem's forced isotropic turbulence at 128³.

Reads the committed time average (``dnsdem/data/table1_N128.json``: 150 samples over
t = 25.1–40 after the 5000-step spin-up) and compares each quantity with Table I.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import pandas as pd

from dnsdem.statistics import TABLE_I
from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.reference import DATA_DIR

TITLE = "Table I: fluid statistics of the 128³ turbulence"
LABELS = {"u_rms": "u′", "eps": "ε", "Re_lambda": "Re_λ", "eta": "η", "tau_k": "τ_k", "T_e": "T_e"}


@dataclass(frozen=True)
class Settings:
    tolerance: float = 0.05
    fast: bool = False


def run(settings: Settings = Settings()) -> CaseResult:
    data = json.loads((DATA_DIR / "table1_N128.json").read_text(encoding="utf-8"))
    mean, std = data["mean"], data["std"]
    rows = []
    checks = []
    for key, label in LABELS.items():
        paper = float(TABLE_I[key])
        rows.append(
            {
                "quantity": label,
                "paper": paper,
                "dnsdem": float(mean[key]),
                "dnsdem_std": float(std[key]),
                "deviation": float(mean[key]) / paper - 1.0,
            }
        )
        checks.append(Check(f"Table I {label}", float(mean[key]), paper, settings.tolerance))
    frame = pd.DataFrame(rows)
    fig, (ax,) = new_figure()
    ax.bar(frame["quantity"], 100 * frame["deviation"], color="tab:blue")
    ax.axhspan(-100 * settings.tolerance, 100 * settings.tolerance, color="0.9", zorder=0)
    ax.set_ylabel("dnsdem / Table I − 1 [%]")
    ax.set_title("128³ turbulence against Table I")
    text = (
        f"Time average over {data['n_samples']} samples, t = {data['t_start']:g}–{data['t_end']:g}"
        f" (the fluctuation is the standard deviation of the instantaneous values).\n\n"
        + markdown_table(frame.assign(deviation=[f"{d:+.1%}" for d in frame["deviation"]]))
    )
    return CaseResult("table1_fluid", TITLE, checks, {"table1": frame}, {"deviation": fig}, text)
