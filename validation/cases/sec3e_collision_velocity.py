"""Seed Sec. III E, Eq. (20): the mean normal collision velocity ⟨v_cn⟩ that sets Ad_n.

smolagg's a-priori estimate is the mean of the flux-weighted (Rayleigh) impact speed of a
Gaussian radial relative velocity, ⟨v_cn⟩ = σ(π/2)^{1/2} = (π/2)⟨|w_r|⟩ with σ, ⟨|w_r|⟩ from the
ZWW model. dnsdem measures v_cn at every contact formation. This case compares the two, the
shape of the measured impact-speed distribution with the Rayleigh law the estimate assumes,
and what each ⟨v_cn⟩ does to Ad_n and Θ (Eq. 21) and to the PBE's agglomerated fraction at
weak adhesion, against both the DNS-DEM and the paper (Fig. 2b: about 4 % of the primaries in
agglomerates at t = 15 for Ad = 1.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from smolagg.sticking import mean_normal_collision_velocity, scene_sticking
from smolagg.units import PAPER_UNITS
from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.metrics import dns_metrics
from validation.predict import measured_mean_normal_velocity, predict
from validation.reference import paper_runs, smolagg_scene

TITLE = "Sec. III E: the mean normal collision velocity ⟨v_cn⟩ behind Ad_n (Eq. 20)"
PAPER_WEAK_AGGLOMERATED_T15 = 0.04  # Fig. 2(b), Ad = 1.3: "~4 %" in A ≥ 2 at t = 15
PAPER_WEAK_ADHESION = 1.3  # the Ad of that statement
RAYLEIGH_CV = math.sqrt(4.0 / math.pi - 1.0)  # std/mean of a Rayleigh law


@dataclass(frozen=True)
class Settings:
    stokes: float = 5.8
    stationary_from: float = 2.0  # [T0], after the relative velocities have built up
    fast: bool = False


def run(settings: Settings = Settings()) -> CaseResult:
    runs = [r for r in paper_runs() if r.stokes == settings.stokes and r.contact != "ghost"]
    u0 = PAPER_UNITS.velocity
    rows, checks, hists = [], [], []
    for r in runs:
        scene = smolagg_scene(r)
        v_prior = mean_normal_collision_velocity(scene)
        c = r.primary_collisions(settings.stationary_from)
        pp = c[(c["size_i"] == 1) & (c["size_j"] == 1)]
        v = pp["v_cn"].to_numpy() * u0
        v_meas = measured_mean_normal_velocity(r)
        th_prior = float(scene_sticking(scene).theta)
        th_meas = float(scene_sticking(scene, mean_normal_velocity=v_meas).theta)
        rows.append(
            {
                "run": r.label,
                "Ad": r.adhesion,
                "v_cn_apriori_m_s": v_prior,
                "v_cn_measured_m_s": v_meas,
                "measured_over_apriori": v_meas / v_prior,
                "measured_over_u_rms": v_meas / scene.turbulence.u_rms,
                "median_m_s": float(np.median(v)),
                "cv_measured": float(np.std(v) / np.mean(v)),
                "cv_rayleigh": RAYLEIGH_CV,
                "Ad_n_apriori": float(scene.adhesion_normal(v_prior)),
                "Ad_n_measured": float(scene.adhesion_normal(v_meas)),
                "theta_apriori": th_prior,
                "theta_measured": th_meas,
                "dem_sticking": float(r.summary["sticking_fraction"]),
            }
        )
        hists.append((r, v, v_prior))
        checks.append(
            Check(
                f"a-priori ⟨v_cn⟩ vs DNS-DEM (Ad = {r.adhesion:g})",
                v_prior,
                v_meas,
                0.25,
                required=False,
                note="Gaussian (π/2)⟨|w_r|⟩ on the ZWW ⟨|w_r|⟩",
            )
        )
        if math.isclose(r.adhesion, PAPER_WEAK_ADHESION):
            d = dns_metrics(r, times=[15.0])
            agg_dns = float(d["in_agglomerates"].iloc[0])
            t = np.array([0.0, 15.0])
            agg_meas = float(predict(scene, th_meas, t).metrics["in_agglomerates"].iloc[-1])
            agg_prior = float(predict(scene, th_prior, t).metrics["in_agglomerates"].iloc[-1])
            rows[-1] |= {
                "agglomerated_t15_dns": agg_dns,
                "agglomerated_t15_pbe_measured_vcn": agg_meas,
                "agglomerated_t15_pbe_apriori_vcn": agg_prior,
            }
            checks.append(
                Check(
                    f"PBE with Eq. 21 on the measured ⟨v_cn⟩: agglomerated at t = 15 "
                    f"vs paper's ~4 % (Ad = {r.adhesion:g})",
                    agg_meas,
                    PAPER_WEAK_AGGLOMERATED_T15,
                    0.5,
                    note="the paper's own weak-adhesion result, Fig. 2(b)",
                )
            )
            checks.append(
                Check(
                    f"DNS-DEM agglomerated at t = 15 vs paper's ~4 % (Ad = {r.adhesion:g})",
                    agg_dns,
                    PAPER_WEAK_AGGLOMERATED_T15,
                    0.5,
                    required=False,
                    note="dnsdem's DEM sticks more often than the paper's at Ad = 1.3",
                )
            )
    frame = pd.DataFrame(rows)
    fig, axes = new_figure(ncols=len(hists), width=4.5)
    for ax, (r, v, v_prior) in zip(axes, hists, strict=True):
        ax.hist(v, bins=40, range=(0, 8), density=True, color="0.7", label="DNS-DEM v_cn")
        x = np.linspace(0, 8, 200)
        for s, lab, ls in (
            (v_prior / math.sqrt(math.pi / 2), "Rayleigh, ZWW σ (a priori)", "--"),
            (float(np.mean(v)) / math.sqrt(math.pi / 2), "Rayleigh, measured mean", "-"),
        ):
            ax.plot(x, x / s**2 * np.exp(-(x**2) / (2 * s**2)), ls, label=lab)
        ax.set_xlabel("v_cn [m/s]")
        ax.set_ylabel("collision-weighted pdf [s/m]")
        ax.set_title(
            f"Ad = {r.adhesion:g}, primaries, t ≥ {settings.stationary_from:g}", fontsize=9
        )
        ax.legend(fontsize=7)
    f0 = frame.iloc[0]
    text = (
        f"The a-priori ⟨v_cn⟩ is {f0.v_cn_apriori_m_s:.2f} m/s; dnsdem measures "
        f"{f0.v_cn_measured_m_s:.2f} m/s ({f0.measured_over_u_rms:.2f} u′), "
        f"{f0.measured_over_apriori:.2f}× more. The measured impact speeds are not Rayleigh: "
        f"their coefficient of variation is {f0.cv_measured:.2f} against {RAYLEIGH_CV:.2f}, with "
        "an excess of slow and of fast impacts (the heavy-tailed radial relative velocity of "
        "inertial particles at contact), so the Gaussian factor π/2 understates the collision-"
        "weighted mean; whether the ZWW ⟨|w_r|⟩ is low too, the ghost runs' ⟨|w_r|⟩ at contact "
        "tell (kernel ingredients case). Eq. (20) defines Ad_n on the measured mean, "
        "and the paper fitted Eq. (21) on measured means: the measured value is the right "
        "input. With it, Eq. (21) gives the paper's own weak-adhesion outcome (see the checks), "
        "while dnsdem's DEM sticks more often than the paper's at Ad = 1.3 — the a-priori "
        "estimate's error hides that by compensation.\n\n" + markdown_table(frame)
    )
    return CaseResult(
        "sec3e_collision_velocity", TITLE, checks, {"vcn": frame}, {"vcn_pdf": fig}, text
    )
