"""Seed Fig. 4: the exponential collapse n(A)/(n0 β) = e^{−A/κ} (Eq. 14) of the DNS-DEM size
distributions, and the PBE's n(A) against the DNS-DEM's at t = 5, 10, 15, 20.

The collapse is measured as the rms of ln(n/(n0β)) + A/κ over the sizes with n/n0 ≥ 0.3 %
(the paper's tail cut); the PBE–DNS distance as the rms of ln(n_PBE/n_DNS) over the same sizes.
The PBE uses Θ of Eq. (16) for each run, so the comparison tests the kernel's shape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from smolagg.distribution import PAPER_THRESHOLD, beta_of_kappa
from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.metrics import dns_metrics
from validation.predict import predict, theta_sources
from validation.reference import paper_runs, smolagg_scene

TITLE = "Fig. 4: exponential collapse of n(A) and the PBE's n(A) against the DNS-DEM's"
TIMES = (5.0, 10.0, 15.0, 20.0)


@dataclass(frozen=True)
class Settings:
    stokes: float = 5.8
    collapse_tolerance: float = 0.35
    fast: bool = False


def run(settings: Settings = Settings()) -> CaseResult:
    runs = [r for r in paper_runs() if r.stokes == settings.stokes and r.contact != "ghost"]
    rows, checks, panels = [], [], []
    for r in runs:
        t, x = r.distribution_matrix(50)
        d = dns_metrics(r)
        theta = theta_sources(r)["eq16"]
        p = predict(smolagg_scene(r), theta, t)
        for tk in TIMES:
            k = int(np.flatnonzero(np.isclose(t, tk))[0])
            row = x[k]
            use = row >= PAPER_THRESHOLD
            a = np.arange(1, row.size + 1)[use]
            kappa = float(d["kappa_fit"].iloc[k])
            collapse = np.log(row[use] / beta_of_kappa(kappa)) + a / kappa
            pbe = p.n_over_n0[k][use]
            rows.append(
                {
                    "run": r.label,
                    "Ad": r.adhesion,
                    "t_T0": tk,
                    "kappa": kappa,
                    "sizes_used": int(use.sum()),
                    "collapse_rms": float(np.sqrt(np.mean(collapse**2))),
                    "pbe_vs_dns_rms_log": float(np.sqrt(np.mean(np.log(pbe / row[use]) ** 2))),
                }
            )
        panels.append((r, t, x, d, p))
    frame = pd.DataFrame(rows)
    for (_name, ad), sub in frame.groupby(["run", "Ad"], sort=False):
        early = sub[sub["t_T0"] <= 15]
        checks.append(
            Check(
                f"exponential collapse, rms log residual at t ≤ 15 (Ad = {ad:g})",
                float(early["collapse_rms"].max()),
                0.0,
                settings.collapse_tolerance,
                kind="at-most",
                note="Eq. (14) with β tied to κ",
            )
        )
    fig, axes = new_figure(ncols=2, width=4.6)
    for ax, (r, t, x, _d, p) in zip(axes, panels, strict=False):
        for i, tk in enumerate(TIMES):
            k = int(np.flatnonzero(np.isclose(t, tk))[0])
            a = np.arange(1, x.shape[1] + 1)
            use = x[k] > 0
            ax.semilogy(a[use], x[k][use], "o", color=f"C{i}", ms=3, label=f"DNS t = {tk:g}")
            ax.semilogy(a, p.n_over_n0[k], "-", color=f"C{i}", lw=1)
        ax.set_xlim(0, 25)
        ax.set_ylim(1e-5, 1.5)
        ax.set_xlabel("A")
        ax.set_ylabel("n(A)/n0")
        ax.set_title(f"Ad = {r.adhesion:g} (lines: PBE, Θ of Eq. 16)", fontsize=9)
        ax.legend(fontsize=7)
    text = markdown_table(frame)
    return CaseResult("fig4_collapse", TITLE, checks, {"fig4": frame}, {"distributions": fig}, text)
