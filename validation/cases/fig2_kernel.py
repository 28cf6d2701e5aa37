"""Seed Fig. 2: Γ/Γ0(t) per Ad at St_k = 5.8 (11.1 at weak adhesion), and χ, D_f of Eq. (13).

DNS-DEM: the collision kernel Γ = 2ṅ_c/n0² of every collision between two agglomerates, in
unit time bins, over Γ0 of the run's ε at t = 0; the fractal fit of R_g(A) for 3 ≤ A ≤ 12 at
t = 15 (the paper's Fig. 2c). smolagg: Γ_eff/Γ0 = Σ Γ(i, j) n_i n_j/(n0² Γ0) of its own n(t)
with the default kernel and Θ of Eq. (21).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from smolagg.fractal import fit_fractal_structure
from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.metrics import kernel_mean
from validation.predict import KERNELS, predict, theta_sources
from validation.reference import paper_runs, smolagg_scene

TITLE = "Fig. 2: collision kernel Γ/Γ0(t) and agglomerate structure at St_k = 5.8"
PAPER_WEAK_KERNEL = 11.1
PAPER_CHI = 1.64
PAPER_FRACTAL_DIMENSION = 1.64
WEAK_ADHESION = 2.0  # runs with Ad ≤ this are the paper's weak-adhesion plateau


@dataclass(frozen=True)
class Settings:
    stokes: float = 5.8
    fit_time: float = 15.0
    fit_sizes: tuple[int, int] = (3, 12)
    tolerance: float = 0.10
    fast: bool = False


def fractal_fit(run, t: float, sizes: tuple[int, int]):
    a = run.agglomerates
    sel = np.isclose(a["time"], t) & (a["size"] >= sizes[0]) & (a["size"] <= sizes[1])
    return fit_fractal_structure(
        a.loc[sel, "size"].to_numpy(), a.loc[sel, "gyration_radius"].to_numpy(), run.radius
    )


def run(settings: Settings = Settings()) -> CaseResult:
    runs = [r for r in paper_runs() if r.stokes == settings.stokes and r.contact != "ghost"]
    checks, rows, series = [], [], []
    for r in runs:
        mean = kernel_mean(r, 1.0)
        row = {"run": r.label, "Ad": r.adhesion, "gamma_over_gamma0_t1_20": mean}
        k = r.kernel
        t_out = np.arange(0.0, r.t_end + 0.5)
        late = k["time"] > 1.0
        preds = {}
        for kname, kernel in KERNELS.items():
            theta = theta_sources(r, kernel)["eq21-measured"]
            p = predict(smolagg_scene(r), theta, t_out, kernel=kernel)
            # smolagg's Γ_eff at the bin centres, against the DNS bins
            preds[kname] = np.interp(k["time"], t_out, p.metrics["gamma_over_gamma0"])
            row[f"{kname}_t1_20"] = float(np.mean(preds[kname][late]))
            row[f"{kname}_error"] = row[f"{kname}_t1_20"] / mean - 1.0
        series.append((r, k, preds))
        if r.adhesion <= WEAK_ADHESION:
            checks.append(
                Check(
                    f"weak-adhesion Γ/Γ0 (Ad = {r.adhesion:g}) vs paper's 11.1",
                    mean,
                    PAPER_WEAK_KERNEL,
                    settings.tolerance,
                )
            )
        for kname in KERNELS:
            checks.append(
                Check(
                    f"smolagg Γ_eff/Γ0 t = 1–20 vs DNS-DEM (Ad = {r.adhesion:g}, {kname} kernel)",
                    row[f"{kname}_t1_20"],
                    mean,
                    settings.tolerance,
                    required=kname == "calibrated",
                    note="Θ of Eq. (21) with the measured ⟨v_cn⟩",
                )
            )
        try:
            ff = fractal_fit(r, settings.fit_time, settings.fit_sizes)
        except ValueError:
            ff = None
        if ff is not None and ff.n_samples >= 50:
            row |= {"chi": ff.chi, "D_f": ff.fractal_dimension, "fit_samples": ff.n_samples}
            for nm, val, tgt in (
                ("χ", ff.chi, PAPER_CHI),
                ("D_f", ff.fractal_dimension, PAPER_FRACTAL_DIMENSION),
            ):
                checks.append(
                    Check(
                        f"{nm} at t = {settings.fit_time:g} (Ad = {r.adhesion:g}) vs paper",
                        val,
                        tgt,
                        settings.tolerance,
                        required=False,
                        note=f"{ff.n_samples} agglomerates, "
                        f"{settings.fit_sizes[0]} ≤ A ≤ {settings.fit_sizes[1]}",
                    )
                )
        rows.append(row)
    frame = pd.DataFrame(rows)
    fig, (ax,) = new_figure(width=6.0)
    for i, (r, k, preds) in enumerate(series):
        c = f"C{i}"
        ax.plot(
            k["time"],
            k["gamma_over_gamma0"],
            "o",
            color=c,
            ms=4,
            label=f"DNS-DEM Ad = {r.adhesion:g}",
        )
        for (kname, pred), ls in zip(preds.items(), ("--", "-"), strict=False):
            ax.plot(k["time"], pred, ls, color=c, label=f"smolagg {kname}, Ad = {r.adhesion:g}")
    ax.axhline(PAPER_WEAK_KERNEL, color="k", ls=":", label="paper, weak adhesion")
    ax.set_xlabel("t [T0]")
    ax.set_ylabel("Γ/Γ0")
    ax.legend(fontsize=7)
    text = markdown_table(frame)
    return CaseResult("fig2_kernel", TITLE, checks, {"fig2": frame}, {"kernel": fig}, text)
