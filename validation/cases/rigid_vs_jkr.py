"""Hit-and-stick rigid agglomerates against the full JKR contact model on the same scene.

At strong adhesion every JKR collision sticks and no bond breaks (case ``breakage``), so a run
that moves bonded particles as rigid bodies, with no contact mechanics, no lubrication and no
dt_C sub-steps, should give the same agglomeration at a fraction of the particle cost. This case
puts a ``hit-and-stick`` run beside the JKR run of the same St_k, Ad and seed: Γ/Γ0, κ(t) of
the Eq. (14) fit and from M0 at t = 5…20, the agglomerated fraction, the mean size, n(A) at
t_end, the structure (χ, D_f of Eq. 13) and the wall times.

The spread the differences are measured against is the counting noise of each statistic (a
Poisson estimate from the number of collisions or agglomerates behind it) until a seed
ensemble of each scene is committed: a difference within 3σ of that noise is not a model
difference that these runs can resolve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.metrics import dns_metrics, kernel_mean
from validation.reference import ReferenceRun, paper_runs

TITLE = "Hit-and-stick rigid agglomerates against the JKR contact model (same scene)"


@dataclass(frozen=True)
class Settings:
    t_from: float = 5.0
    sigmas: float = 3.0
    fast: bool = False


def _pairs() -> list[tuple[ReferenceRun, ReferenceRun]]:
    jkr = {(r.stokes, r.adhesion, r.seed): r for r in paper_runs(contacts=("jkr",))}
    out = []
    for rigid in paper_runs(contacts=("hit-and-stick",)):
        twin = jkr.get((rigid.stokes, rigid.adhesion, rigid.seed))
        if twin is not None:
            out.append((rigid, twin))
    return out


def _structure(run: ReferenceRun) -> tuple[float, float]:
    fits = run.metadata.get("fractal_fits", {})
    last = fits.get(str(round(run.t_end)), {})
    return float(last.get("chi", math.nan)), float(last.get("D_f", math.nan))


def _mean_size(run: ReferenceRun) -> float:
    # number-mean agglomerate size at t_end: n0 / Σ n(A) (mass conserved)
    _, n = run.distribution_matrix()
    return float(1.0 / n[-1].sum())


def compare(rigid: ReferenceRun, jkr: ReferenceRun, settings: Settings) -> tuple[dict, list]:
    """One row of the comparison and its checks."""
    dr, dj = dns_metrics(rigid), dns_metrics(jkr)
    t = dj["t_T0"].to_numpy()
    win = t >= settings.t_from
    n_coll = min(len(rigid.primary_collisions(1.0)), len(jkr.primary_collisions(1.0)))
    noise_gamma = 1.0 / math.sqrt(max(n_coll, 1)) * math.sqrt(2.0)  # two independent counts
    k_r, k_j = dr["kappa_m0"].to_numpy()[win], dj["kappa_m0"].to_numpy()[win]
    k_err = float(np.max(np.abs(k_r / k_j - 1.0)))
    kf_err = float(
        np.max(np.abs(dr["kappa_fit"].to_numpy()[win] / dj["kappa_fit"].to_numpy()[win] - 1.0))
    )
    # κ from M0 = 1 − M0/n0 carries the noise of the number of agglomerating events
    events = float(jkr.n_particles * np.min(dj["kappa_m0"].to_numpy()[win]))
    noise_kappa = math.sqrt(2.0 / max(events, 1.0))
    g_r, g_j = kernel_mean(rigid), kernel_mean(jkr)
    chi_r, df_r = _structure(rigid)
    chi_j, df_j = _structure(jkr)
    a_r, a_j = _mean_size(rigid), _mean_size(jkr)
    wall_r, wall_j = rigid.wall_time, jkr.wall_time
    kern_r = float(rigid.metadata["counters"].get("wall_kernel", math.nan))
    kern_j = float(jkr.metadata["counters"].get("wall_kernel", math.nan))
    row = {
        "scene": jkr.label,
        "gamma_over_gamma0_rigid": g_r,
        "gamma_over_gamma0_jkr": g_j,
        "max_dev_kappa_m0": k_err,
        "max_dev_kappa_fit": kf_err,
        "counting_noise_kappa": noise_kappa,
        "counting_noise_gamma": noise_gamma,
        "agglomerated_t_end_rigid": float(dr["in_agglomerates"].iloc[-1]),
        "agglomerated_t_end_jkr": float(dj["in_agglomerates"].iloc[-1]),
        "mean_size_rigid": a_r,
        "mean_size_jkr": a_j,
        "sticking_rigid": float(rigid.summary["sticking_fraction"]),
        "sticking_jkr": float(jkr.summary["sticking_fraction"]),
        "chi_rigid": chi_r,
        "chi_jkr": chi_j,
        "D_f_rigid": df_r,
        "D_f_jkr": df_j,
        "wall_min_rigid": wall_r / 60.0,
        "wall_min_jkr": wall_j / 60.0,
        "particle_kernel_s_rigid": kern_r,
        "particle_kernel_s_jkr": kern_j,
    }
    s = settings.sigmas
    ad = f"St_k = {jkr.stokes:g}, Ad = {jkr.adhesion:g}"
    checks = [
        Check(
            f"Γ/Γ0 (t = 1–{jkr.t_end:g}) rigid against JKR, {ad}",
            g_r,
            g_j,
            s * noise_gamma,
            note=f"{s:g}σ of the collision counts",
        ),
        Check(
            f"κ from M0, t = {settings.t_from:g}–{jkr.t_end:g}, rigid against JKR, {ad}",
            k_err,
            0.0,
            s * noise_kappa,
            kind="at-most",
            note=f"{s:g}σ of the agglomeration events",
        ),
        Check(
            f"κ of the Eq. (14) fit, t = {settings.t_from:g}–{jkr.t_end:g}, rigid vs JKR, {ad}",
            kf_err,
            0.0,
            0.10,
            kind="at-most",
            required=False,
        ),
        Check(
            f"D_f at t_end, rigid against JKR, {ad}",
            df_r,
            df_j,
            0.10,
            required=False,
            note="restructuring inside agglomerates is absent from the rigid model",
        ),
        Check(
            f"wall time of the rigid run against the JKR run, {ad}",
            wall_r / wall_j,
            0.0,
            1.0,
            kind="at-most",
            required=False,
            note="the shortcut must pay; both runs on the same shared 2-core machine",
        ),
    ]
    return row, checks


def run(settings: Settings = Settings()) -> CaseResult:
    rows, checks, curves = [], [], []
    for rigid, jkr in _pairs():
        row, c = compare(rigid, jkr, settings)
        rows.append(row)
        checks += c
        curves.append((rigid, jkr))
    if not rows:
        checks.append(
            Check(
                "a hit-and-stick run beside its JKR scene",
                0.0,
                1.0,
                0.0,
                kind="absolute",
                required=False,
                note="python -m validation refresh paper128_St5.8_Ad64_rigid",
            )
        )
    frame = pd.DataFrame(rows)
    fig, axes = new_figure(ncols=2, width=5.0)
    for k, (rigid, jkr) in enumerate(curves):
        for run_, style, name in ((jkr, "-", "JKR"), (rigid, "--", "rigid")):
            d = dns_metrics(run_)
            axes[0].plot(d["t_T0"], d["kappa_m0"], style, color=f"C{k}", label=f"{name}")
            kt = run_.kernel
            axes[1].plot(kt["time"], kt["gamma_over_gamma0"], style, color=f"C{k}", label=name)
    axes[0].set_xlabel("t [T0]")
    axes[0].set_ylabel("κ from M0")
    axes[1].set_xlabel("t [T0]")
    axes[1].set_ylabel("Γ/Γ0")
    for ax in axes:
        if curves:
            ax.legend(fontsize=7)
    text = markdown_table(frame) if rows else "No hit-and-stick run is committed yet.\n"
    return CaseResult("rigid_vs_jkr", TITLE, checks, {"rigid_vs_jkr": frame}, {"rigid": fig}, text)
