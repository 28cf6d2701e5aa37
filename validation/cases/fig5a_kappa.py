"""Seed Fig. 5(a): κ(t) of the DNS-DEM per Ad over the PBE curves Θ = 0 … 1, and κ's error for
each source of Θ (Eq. 21 a-priori, Eq. 21 with the measured ⟨v_cn⟩, the head-on Θ of the
impact-speed law at the calibrated ⟨v_cn⟩, the DEM's sticking fraction, Eq. 16), and the design
call's calibrated model (calibrated kernel, head-on Θ, head-on breakage law).

Both κ estimators on both sides: the Eq. (14) least-squares fit (points with n/n0 ≥ 0.3 %) and
κ from M0 = Σ n(A) (the κ of the exponential with the same number of agglomerates).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.metrics import T_TRANSIENT, dns_metrics, kappa_errors, max_abs_relative_error
from validation.predict import KERNELS, THETA_SOURCES, model_breakage, predict, theta_sources
from validation.reference import paper_runs, smolagg_scene

TITLE = "Fig. 5(a): κ(t) of DNS-DEM against the PBE, per source of Θ"
PAPER_THETAS = (0.0, 0.2, 0.4, 0.8, 1.0)
#: The Eq. (16) shape check is a promise where the DNS-DEM's κ(t) is resolved: 2σ counting
#: error of the merges at the last time ≤ 10 % (≥ 400 merges; at Ad = 0.013 there are ~30).
MAX_COUNTING_ERROR = 0.10


def merges_by(run, metrics: pd.DataFrame) -> float:
    """Agglomeration events net of breaks by the last time of ``metrics``: N0 (1 − M0/N0)."""
    return float(run.n_particles * (1.0 - metrics["m0_over_n0"].iloc[-1]))


@dataclass(frozen=True)
class Settings:
    stokes: float = 5.8
    t_max: float = 20.0
    tolerance: float = 0.10
    sources: tuple[str, ...] = THETA_SOURCES
    kernels: tuple[str, ...] = tuple(KERNELS)
    fast: bool = False


def run(settings: Settings = Settings()) -> CaseResult:
    runs = [r for r in paper_runs() if r.stokes == settings.stokes and r.contact != "ghost"]
    rows, checks, curves = [], [], []
    for r in runs:
        d = dns_metrics(r)
        d = d[d["t_T0"] <= settings.t_max]
        t = d["t_T0"].to_numpy()
        scene = smolagg_scene(r)
        for kname in settings.kernels:
            kernel = KERNELS[kname]
            thetas = theta_sources(r, kernel)
            sources = list(settings.sources)
            if kname == "calibrated" and "headon-gamma" in sources:
                sources.append("headon-gamma+breakage")  # the design call's calibrated model
            for src in sources:
                base, _, extra = src.partition("+")
                th = thetas[base]
                term = model_breakage(r) if extra else None
                p = predict(scene, th, t, kernel=kernel, breakage=term)
                m = p.metrics
                late = t >= T_TRANSIENT
                early = late & (t <= 15)
                row = {
                    "run": r.label,
                    "Ad": r.adhesion,
                    "kernel": kname,
                    "theta_source": src,
                    "theta": th,
                    **kappa_errors(m, d, late),
                    "max_err_kappa_fit_t15": max_abs_relative_error(
                        m["kappa_fit"][early], d["kappa_fit"][early]
                    ),
                    "agglomerated_t20_dns": float(d["in_agglomerates"].iloc[-1]),
                    "agglomerated_t20_pbe": float(m["in_agglomerates"].iloc[-1]),
                    "smolagg_ms": 1e3 * p.run_time,
                }
                rows.append(row)
                if src == "headon-gamma+breakage" and np.isfinite(th):
                    checks.append(
                        Check(
                            f"κ fit within 10 % for 2 ≤ t ≤ 20, Ad = {r.adhesion:g}, calibrated "
                            f"kernel, Θ = {th:.3g} (head-on, generalised gamma law) and the "
                            "head-on breakage law: no DNS input",
                            row["max_err_kappa_fit"],
                            0.0,
                            settings.tolerance,
                            kind="at-most",
                            required=False,
                            note="the default design call (model auto → calibrated)",
                        )
                    )
                if src not in ("eq21-apriori", "eq21-measured"):
                    continue
                # a promise only at the hit-and-stick limit (Θ = 1 on the measured ⟨v_cn⟩), on
                # κ from M0, whose seed spread is below 1 %; the Eq. (14) fit, whose own seed
                # spread is ±6 %, is a goal there (docs/validation.md)
                promise = kname == "calibrated" and src == "eq21-measured" and th >= 0.999
                checks.append(
                    Check(
                        f"κ fit within 10 % for 2 ≤ t ≤ 20, Ad = {r.adhesion:g}, {kname} kernel, "
                        f"Θ = {th:.3g} ({src})",
                        row["max_err_kappa_fit"],
                        0.0,
                        settings.tolerance,
                        kind="at-most",
                        required=False,
                        note="the paper's model (design call model = paper)"
                        if kname == "a-priori" and src == "eq21-apriori"
                        else "",
                    )
                )
                if promise:
                    checks.append(
                        Check(
                            f"κ from M0 within 10 % for 2 ≤ t ≤ 20, Ad = {r.adhesion:g}, "
                            f"{kname} kernel, Θ = 1 ({src})",
                            row["max_err_kappa_m0"],
                            0.0,
                            settings.tolerance,
                            kind="at-most",
                            required=True,
                            note="the calibrated kernel at the hit-and-stick limit",
                        )
                    )
        curves.append((r, d))
    frame = pd.DataFrame(rows)
    # the best a constant Θ can do, with the default kernel: the gap that the kernel leaves
    for r, d in curves:
        sub = frame[
            (frame["run"] == r.label)
            & (frame["theta_source"] == "eq16")
            & (frame["kernel"] == "a-priori")
        ]
        if len(sub):
            merges = merges_by(r, d)
            counting = 2.0 / np.sqrt(max(merges, 1.0))  # 2σ of κ from M0 at the last time
            checks.append(
                Check(
                    f"κ from M0 within 15 % for 2 ≤ t ≤ 20 with Θ of Eq. (16), Ad = {r.adhesion:g}",
                    float(sub["max_err_kappa_m0"].iloc[0]),
                    0.0,
                    0.15,
                    kind="at-most",
                    # a curve of a few dozen merges tests the counting, not the kernel
                    required=counting <= MAX_COUNTING_ERROR,
                    note="kernel shape check: Θ fitted, structure of Γ(i, j) tested; "
                    f"{merges:.0f} merges by t = {d['t_T0'].iloc[-1]:g} (counting ±{counting:.0%})",
                )
            )
    fig, axes = new_figure(ncols=2, width=5.0)
    t_dense = np.linspace(0.0, settings.t_max, 41)
    scene = smolagg_scene(curves[0][0])
    for est, ax in zip(("kappa_fit", "kappa_m0"), axes, strict=True):
        for th in PAPER_THETAS:
            m = predict(scene, th, t_dense, kernel=KERNELS["calibrated"]).metrics
            ax.plot(t_dense, m[est], "-", color=str(0.8 - 0.7 * th), lw=1, label=f"PBE Θ = {th:g}")
        for i, (r, d) in enumerate(curves):
            ax.plot(
                d["t_T0"], d[est], "o", color=f"C{i}", ms=4, label=f"DNS-DEM Ad = {r.adhesion:g}"
            )
        ax.set_xlabel("t [T0]")
        ax.set_ylabel("κ (Eq. 14 fit)" if est == "kappa_fit" else "κ from M0")
        ax.set_title("PBE: calibrated kernel", fontsize=9)
        ax.legend(fontsize=6)
    text = markdown_table(frame)
    return CaseResult("fig5a_kappa", TITLE, checks, {"fig5a": frame}, {"kappa": fig}, text)
