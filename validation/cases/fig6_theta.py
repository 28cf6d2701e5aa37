"""Seed Figs. 5(b) and 6: Θ(Ad) by Eq. (16) per run, against Ad_n (Eq. 20, measured ⟨v_cn⟩),
with the fitted slope of the linear regime against the paper's 0.017 (Eq. 21) and the DEM's
directly measured per-collision sticking fraction beside the Eq. (16) Θ. Eq. (16) reads Θ off
the PBE's κ(t; Θ) curves, so its Θ carries the kernel's error: it is given with the paper's
kernel (the paper's method) and with the calibrated one, and with the calibrated one on the
DNS-DEM's collision clock (:mod:`validation.transient`); the saturation Θ = 1 at Ad_n > 50 is
checked on the per-collision sticking fraction and on that last Θ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.predict import KERNELS, eq16_theta, measured_mean_normal_velocity, theta_sources
from validation.reference import paper_runs, smolagg_scene

TITLE = "Figs. 5(b), 6: Θ by Eq. (16) against Ad and Ad_n; the Θ = 0.017 Ad_n law"
PAPER_SLOPE = 0.017
LINEAR_RANGE = (1.0, 30.0)


@dataclass(frozen=True)
class Settings:
    slope_tolerance: float = 0.20
    fast: bool = False


def run(settings: Settings = Settings()) -> CaseResult:
    rows = []
    for r in paper_runs():
        if r.contact == "ghost":
            continue
        th = theta_sources(r)
        th_cal = theta_sources(r, KERNELS["calibrated"])
        scene = smolagg_scene(r)
        ad_n = float(scene.adhesion_normal(measured_mean_normal_velocity(r)))
        rows.append(
            {
                "run": r.label,
                "St_k": r.stokes,
                "Ad": r.adhesion,
                "Ad_n": ad_n,
                "theta_eq16": th["eq16"],
                "theta_eq16_calibrated": th_cal["eq16"],
                "theta_eq16_calibrated_dns_clock": eq16_theta(
                    r, KERNELS["calibrated"], dns_clock=True
                ),
                "dem_sticking": th["dem-sticking"],
                "theta_eq21": th["eq21-measured"],
            }
        )
    frame = pd.DataFrame(rows)
    lin = frame[(frame["Ad_n"] > LINEAR_RANGE[0]) & (frame["Ad_n"] < LINEAR_RANGE[1])]
    checks = []
    text = ""
    if len(lin):
        # least squares through the origin, Θ = s Ad_n
        x, y = lin["Ad_n"].to_numpy(), lin["theta_eq16"].to_numpy()
        slope = float(x @ y / (x @ x))
        ys = lin["dem_sticking"].to_numpy()
        slope_direct = float(x @ ys / (x @ x))
        checks.append(
            Check(
                f"Θ–Ad_n slope (Eq. 16 Θ, {len(lin)} run(s) with 1 < Ad_n < 30) vs paper's 0.017",
                slope,
                PAPER_SLOPE,
                settings.slope_tolerance,
                required=False,
                note="dnsdem's DEM sticks more often than the paper's at weak adhesion",
            )
        )
        text += (
            f"Slope through the origin of the linear regime: {slope:.4f} from Eq. (16), "
            f"{slope_direct:.4f} from the per-collision sticking fraction "
            f"(paper: {PAPER_SLOPE}).\n\n"
        )
    strong = frame[frame["Ad_n"] > 50]
    for row in strong.itertuples():
        where = f"St_k = {row.St_k:g}, Ad = {row.Ad:g}"
        checks.append(
            Check(
                f"per-collision sticking fraction 1 for Ad_n > 50 ({where})",
                row.dem_sticking,
                1.0,
                0.05,
                note="the saturated regime of Eq. (21), measured collision by collision",
            )
        )
        checks.append(
            Check(
                f"Θ of Eq. (16) with the calibrated kernel 1 for Ad_n > 50 ({where})",
                row.theta_eq16_calibrated,
                1.0,
                0.05,
                required=False,
                note="below 1 where the PBE over-predicts κ at Θ = 1: the DNS-DEM's start-up "
                "(next row), not the sticking",
            )
        )
        checks.append(
            Check(
                f"Θ of Eq. (16), calibrated kernel, on the DNS-DEM's collision clock 1 for "
                f"Ad_n > 50 ({where})",
                row.theta_eq16_calibrated_dns_clock,
                1.0,
                0.05,
                note="the PBE read at τ(t) = ∫ f dt of the measured monomer collision rate "
                "(case kernel_transient)",
            )
        )
    fig, axes = new_figure(ncols=2, width=4.6)
    # one colour per St_k; the marker says which Θ: Eq. 16 with the paper's kernel (the paper's
    # method), Eq. 16 with the calibrated kernel on the DNS-DEM's clock, per collision
    markers = (
        ("theta_eq16", "o", "Eq. 16, paper kernel"),
        ("theta_eq16_calibrated_dns_clock", "s", "Eq. 16, calibrated kernel, DNS clock"),
        ("dem_sticking", "x", "per collision"),
    )
    for k, (st, sub) in enumerate(frame.groupby("St_k")):
        for col, mk, _what in markers:
            style = {"color": f"C{k}", "mfc": "none" if mk == "s" else None}
            axes[0].semilogx(sub["Ad"], sub[col], mk, **style)
            axes[1].loglog(sub["Ad_n"], sub[col], mk, **style)
        axes[0].plot([], [], "-", color=f"C{k}", label=f"St_k = {st:g}")
    for _col, mk, what in markers:
        axes[0].plot([], [], mk, color="0.3", mfc="none" if mk == "s" else None, label=what)
    x = np.logspace(0, np.log10(30), 20)
    axes[1].loglog(x, PAPER_SLOPE * x, "k-", label="Θ = 0.017 Ad_n")
    for ax in axes:
        ax.axhline(1.0, color="k", ls="--", lw=0.8)
        ax.set_ylabel("Θ")
        ax.legend(fontsize=7)
    axes[0].set_xlabel("Ad")
    axes[1].set_xlabel("Ad_n (measured ⟨v_cn⟩)")
    text += markdown_table(frame)
    return CaseResult("fig6_theta", TITLE, checks, {"fig6": frame}, {"theta": fig}, text)
