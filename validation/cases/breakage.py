"""Breakage and restructuring in the DNS-DEM: the paper's first explanation for its t = 20
deviation (Sec. III C), measured.

From the collision log: how many collisions stuck (the contact outlived ``stick_time``), how
many of those bonds broke later and after how long, and how many re-contacts happened inside
an agglomerate (restructuring). Where bonds never break, breakage cannot explain a κ error;
where they do, the PBE's Θ (which counts net growth) is below the per-collision sticking
fraction by about the broken share.

What breaks them, and whether smolagg's breakage term closes the gap: the breaks are split
into collision-induced (a third particle hit the bond's agglomerate just before) and
spontaneous ones, which give the breakage efficiency β and the bond failure rate S of
:mod:`smolagg.pbe.breakage` (:mod:`validation.breakage_fit`). The PBE is then solved with the
calibrated kernel and the run's own per-collision sticking fraction as Θ (the DNS-DEM's
micro-processes, nothing fitted to κ), without and with that breakage, and with the a-priori
head-on Θ of the gamma law.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from validation.breakage_fit import BreakageTerm, fit_breakage, law_efficiencies
from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.metrics import T_TRANSIENT, dns_metrics, kappa_errors
from validation.predict import KERNELS, predict, theta_sources
from validation.reference import paper_runs, smolagg_scene

TITLE = "Breakage and restructuring of agglomerates in the DNS-DEM"


@dataclass(frozen=True)
class Settings:
    strong_adhesion: float = 50.0
    tolerance: float = 0.10
    kernel: str = "calibrated"
    theta_sources: tuple[str, ...] = ("dem-sticking", "headon-gamma")
    fast: bool = False


def _prediction_rows(run, fit, settings: Settings) -> tuple[list[dict], list]:
    """κ and agglomerated-fraction errors of the PBE without breakage, with the measured one
    and with the a-priori head-on law (β of :mod:`smolagg.breakage`, no spontaneous breaks)."""
    law = law_efficiencies(run)["law_apriori"]
    variants = {"none": None, "measured": fit.term}
    if np.isfinite(law):
        variants["head-on law"] = BreakageTerm(law)
    d = dns_metrics(run)
    t = d["t_T0"].to_numpy()
    late = t >= T_TRANSIENT
    kernel = KERNELS[settings.kernel]
    thetas = theta_sources(run, kernel)
    rows, curves = [], []
    for src in settings.theta_sources:
        th = thetas[src]
        if not np.isfinite(th):
            continue
        for label, term in variants.items():
            p = predict(smolagg_scene(run), th, t, kernel=kernel, breakage=term)
            m = p.metrics
            rows.append(
                {
                    "run": run.label,
                    "Ad": run.adhesion,
                    "theta_source": src,
                    "theta": th,
                    "breakage": label,
                    "beta": 0.0 if term is None else term.efficiency,
                    **kappa_errors(m, d, late),
                    "agglomerated_end_dns": float(d["in_agglomerates"].iloc[-1]),
                    "agglomerated_end_pbe": float(m["in_agglomerates"].iloc[-1]),
                    "smolagg_ms": 1e3 * p.run_time,
                }
            )
            if src == "dem-sticking":
                curves.append((label, t, m["kappa_m0"].to_numpy()))
    curves.append(("DNS-DEM", t, d["kappa_m0"].to_numpy()))
    return rows, curves


def run(settings: Settings = Settings()) -> CaseResult:
    rows, checks, lifetimes, pred_rows, kappa_curves = [], [], [], [], []
    for r in paper_runs():
        if r.contact == "ghost":
            continue
        fit = fit_breakage(r)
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
                "induced_share": fit.induced_share,
                "efficiency_beta": fit.efficiency,
                "efficiency_std": fit.efficiency_std,
                "bond_rate_S_per_T0": fit.bond_rate_T0,
                "bond_rate_std": fit.bond_rate_std_T0,
                **law_efficiencies(r),
            }
        )
        if r.adhesion < settings.strong_adhesion and r.contact == "jkr":
            law = rows[-1]["law_on_measured_speeds"]
            checks.append(
                Check(
                    f"β of the head-on law (on the measured hit speeds) against the measured β, "
                    f"St_k = {r.stokes:g}, Ad = {r.adhesion:g}",
                    law,
                    fit.efficiency,
                    0.20,
                    required=False,
                    note=f"counting error ±{fit.efficiency_std / max(fit.efficiency, 1e-300):.0%}"
                    f"; a priori (gamma law, calibrated ⟨v_cn⟩): {rows[-1]['law_apriori']:.3g}",
                )
            )
            more, curves = _prediction_rows(r, fit, settings)
            pred_rows += more
            kappa_curves.append((r, curves))
        lifetimes.append((r, life))
        if r.adhesion >= settings.strong_adhesion:
            checks.append(
                Check(
                    f"no stuck bond breaks, St_k = {r.stokes:g}, Ad = {r.adhesion:g} "
                    "(strong adhesion)",
                    float(len(broken)),
                    0.0,
                    0.0,
                    kind="at-most",
                    note="so breakage cannot explain the κ error there; contacts that ended "
                    f"(rebounds included): {int(r.metadata['counters']['breaks'])}",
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
    pred = pd.DataFrame(pred_rows)
    checks += _prediction_checks(pred, settings)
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
    if len(pred):
        text += (
            "\n\nThe PBE (calibrated kernel) without and with the measured breakage, Θ the "
            "run's per-collision sticking fraction (dem-sticking) or the a-priori head-on Θ:\n\n"
        )
        text += markdown_table(pred)
    figures = {"bond_life": fig}
    if kappa_curves:
        figures["kappa_breakage"] = _kappa_figure(kappa_curves)
    tables = {"breakage": frame, "breakage_pbe": pred}
    return CaseResult("breakage", TITLE, checks, tables, figures, text)


def _prediction_checks(pred: pd.DataFrame, settings: Settings) -> list[Check]:
    checks = []
    if pred.empty:
        return checks
    own = pred[pred["theta_source"] == "dem-sticking"]
    for run, sub in own.groupby("run", sort=False):
        plain = sub[sub["breakage"] == "none"].iloc[0]
        broken = sub[sub["breakage"] == "measured"].iloc[0]
        checks.append(
            Check(
                f"κ from M0 error with the measured breakage at most without it, Ad = "
                f"{plain['Ad']:g} ({run})",
                float(broken["max_err_kappa_m0"]),
                0.0,
                float(plain["max_err_kappa_m0"]),
                kind="at-most",
                note=f"without: {plain['max_err_kappa_m0']:.3f}; Θ = dem-sticking",
            )
        )
        checks += _kappa_goals(
            f"with the measured breakage, Ad = {plain['Ad']:g} ({run})",
            broken,
            plain,
            settings.tolerance,
            "; calibrated kernel, Θ = dem-sticking",
        )
    # the route without any DNS input: calibrated kernel, head-on Θ and head-on β
    prior = pred[pred["theta_source"] == "headon-gamma"]
    for run, sub in prior.groupby("run", sort=False):
        plain = sub[sub["breakage"] == "none"]
        law = sub[sub["breakage"] == "head-on law"]
        if plain.empty or law.empty:
            continue
        plain, law = plain.iloc[0], law.iloc[0]
        checks += _kappa_goals(
            f"no DNS input (head-on Θ and β = {law['beta']:.3g}), Ad = {plain['Ad']:g} ({run})",
            law,
            plain,
            settings.tolerance,
            " without breakage",
        )
    return checks


def _kappa_goals(what: str, row, plain, tolerance: float, note: str) -> list[Check]:
    """Goal checks: κ from M0 and the κ fit within ``tolerance`` for ``row``, beside ``plain``."""
    return [
        Check(
            f"{name} within 10 % for 2 ≤ t ≤ t_end, {what}",
            float(row[col]),
            0.0,
            tolerance,
            kind="at-most",
            required=False,
            note=f"without: {plain[col]:.3f}{note}",
        )
        for col, name in (("max_err_kappa_m0", "κ from M0"), ("max_err_kappa_fit", "κ fit"))
    ]


def _kappa_figure(kappa_curves):
    fig, axes = new_figure(ncols=len(kappa_curves), width=3.2)
    for ax, (r, curves) in zip(np.atleast_1d(axes), kappa_curves, strict=True):
        for label, t, k in curves:
            if label == "DNS-DEM":
                ax.plot(t, k, "ko", ms=3, label="DNS-DEM")
            else:
                style = {"none": "--", "measured": "-", "head-on law": ":"}[label]
                ax.plot(t, k, style, label=f"PBE, breakage: {label}")
        ax.set_title(r.label, fontsize=8)
        ax.set_xlabel("t [T0]")
        ax.set_ylabel("κ from M0")
        ax.legend(fontsize=6)
    return fig
