"""Seed Fig. 3: Γ/Γ0(t), P(A) and R_g(A) at t = 15 for each Stokes number, and the fractal fit
of Eq. (13) against the paper's (χ, D_f) pairs: 1.80/1.54 at St_k = 0.72, 1.70/1.60 at 12,
1.49/1.71 at 23 (Fig. 3c, f, i), and 1.64/1.64 at 5.8 (Fig. 2c).

DNS-DEM: per St_k the committed JKR run with the largest Ad (the paper's strong-adhesion
panels; a note says when that is not Ad = 64), fitted as in Fig. 2 (3 ≤ A ≤ 12 at t = 15).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from matplotlib.ticker import NullFormatter

from smolagg.fractal import gyration_radius
from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.cases.fig2_kernel import fractal_fit
from validation.metrics import kernel_mean
from validation.reference import paper_runs

TITLE = "Fig. 3: Γ/Γ0(t), P(A) and R_g(A) per Stokes number; χ and D_f against the paper"
#: The paper's fits of Eq. (13), by the St_k labels of its figures.
PAPER_FRACTAL_FITS = {0.72: (1.80, 1.54), 5.8: (1.64, 1.64), 12.0: (1.70, 1.60), 23.0: (1.49, 1.71)}
STRONG_ADHESION = 64.0


@dataclass(frozen=True)
class Settings:
    fit_time: float = 15.0
    fit_sizes: tuple[int, int] = (3, 12)
    min_samples: int = 50
    tolerance: float = 0.10
    fast: bool = False


def _strongest_per_stokes() -> dict[float, object]:
    best: dict[float, object] = {}
    for r in paper_runs(contacts=("jkr",)):
        if r.stokes not in best or r.adhesion > best[r.stokes].adhesion:
            best[r.stokes] = r
    return dict(sorted(best.items()))


def radius_deviation(r, settings: Settings, paper: tuple[float, float]) -> float:
    """rms over the sizes of the fit range of the mean R_g(A) against the paper's Eq. (13)."""
    a = r.agglomerates
    lo, hi = settings.fit_sizes
    sel = np.isclose(a["time"], settings.fit_time) & (a["size"] >= lo) & (a["size"] <= hi)
    mean = a[sel].groupby("size")["gyration_radius"].mean()
    model = gyration_radius(
        mean.index.to_numpy(), r.radius, chi=paper[0], fractal_dimension=paper[1]
    )
    return float(np.sqrt(np.mean((mean.to_numpy() / model - 1.0) ** 2)))


def run(settings: Settings = Settings()) -> CaseResult:
    rows, checks = [], []
    strongest = _strongest_per_stokes()
    for st, r in strongest.items():
        row = {
            "St_k": st,
            "run": r.label,
            "Ad": r.adhesion,
            "gamma_over_gamma0_t1_20": kernel_mean(r, 1.0),
        }
        try:
            ff = fractal_fit(r, settings.fit_time, settings.fit_sizes)
        except ValueError:
            ff = None
        if ff is not None:
            row |= {"chi": ff.chi, "D_f": ff.fractal_dimension, "fit_samples": ff.n_samples}
        paper = PAPER_FRACTAL_FITS.get(st)
        if paper is not None:
            row |= {"paper_chi": paper[0], "paper_D_f": paper[1]}
        rows.append(row)
        if paper is None or ff is None or ff.n_samples < settings.min_samples:
            continue
        note = f"{ff.n_samples} agglomerates, {settings.fit_sizes[0]} ≤ A ≤ {settings.fit_sizes[1]}"
        if r.adhesion != STRONG_ADHESION:
            note += f"; the paper's panel is Ad = {STRONG_ADHESION:g}, this run Ad = {r.adhesion:g}"
        dev = radius_deviation(r, settings, paper)
        row["rg_rms_deviation"] = dev
        checks.append(
            Check(
                f"R_g(A) at t = {settings.fit_time:g}, St_k = {st:g} (Ad = {r.adhesion:g}) vs "
                "the paper's Eq. (13) curve: rms relative deviation",
                dev,
                0.0,
                settings.tolerance,
                kind="at-most",
                required=False,
                note="the mean R_g of each size; χ and D_f trade off over a short range of A",
            )
        )
        for name, value, target in (
            ("χ", ff.chi, paper[0]),
            ("D_f", ff.fractal_dimension, paper[1]),
        ):
            checks.append(
                Check(
                    f"{name} at t = {settings.fit_time:g}, St_k = {st:g} (Ad = {r.adhesion:g}) "
                    "vs paper",
                    value,
                    target,
                    settings.tolerance,
                    required=False,
                    note=note,
                )
            )
    missing = sorted(set(PAPER_FRACTAL_FITS) - set(strongest))
    frame = pd.DataFrame(rows)
    fig, (a1, a2, a3) = new_figure(ncols=3, width=4.4)
    for k, r in enumerate(strongest.values()):
        c = f"C{k}"
        lab = f"St_k = {r.stokes:g}, Ad = {r.adhesion:g}"
        a1.plot(r.kernel["time"], r.kernel["gamma_over_gamma0"], "o-", ms=3, color=c, label=lab)
        d = r.size_distribution
        snap = d[np.isclose(d["time"], settings.fit_time)]
        a2.loglog(snap["size"], snap["P"], "o", ms=3, color=c, label=lab)
        a = r.agglomerates
        sel = np.isclose(a["time"], settings.fit_time) & (a["size"] >= 2)
        a3.loglog(a.loc[sel, "size"], a.loc[sel, "gyration_radius"] / r.radius, ".", ms=2, color=c)
        paper = PAPER_FRACTAL_FITS.get(r.stokes)
        if paper is not None:
            sizes = np.arange(3, 31)
            a3.loglog(
                sizes,
                gyration_radius(sizes, 1.0, chi=paper[0], fractal_dimension=paper[1]),
                "-",
                color=c,
                label=f"paper, St_k = {r.stokes:g}: χ = {paper[0]}, D_f = {paper[1]}",
            )
    a1.set_xlabel("t [T0]")
    a1.set_ylabel("Γ/Γ0")
    a1.legend(fontsize=6)
    a2.set_xlabel("A")
    a2.set_ylabel(f"P(A) at t = {settings.fit_time:g}")
    for ax in (a2, a3):
        ax.xaxis.set_minor_formatter(NullFormatter())
    a3.set_xlabel("A")
    a3.set_ylabel(f"R_g/r_p at t = {settings.fit_time:g}")
    a3.legend(fontsize=6)
    text = markdown_table(frame)
    if missing:
        text += (
            "\n\nNot committed yet (no check): the strong-adhesion run at St_k = "
            + ", ".join(f"{m:g}" for m in missing)
            + " (`python -m validation refresh --list`)."
        )
    return CaseResult("fig3_stokes", TITLE, checks, {"fig3": frame}, {"stokes": fig}, text)
