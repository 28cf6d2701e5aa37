"""Head-on sticking (seed Eqs. 17–19) against the DNS-DEM's collisions: does a collision stick
exactly when its impact speed is below the head-on critical velocity v_c?

smolagg.collision integrates Eq. (18) and finds the critical collision parameter, hence v_c
of the run's material (r_p, ρ_p, E, σ, γ, α). The DNS-DEM logs every collision's v_cn and
whether it stuck. This case bins the primary–primary collisions by v_cn, and compares the
per-collision sticking fraction with P(v_cn < v_c) of the measured impact speeds, of a
Rayleigh law with the same mean (the distribution behind the a-priori ⟨v_cn⟩), and of the
generalised gamma law of smolagg.sticking_headon (shapes fitted to dnsdem's speeds) at the
calibrated ⟨v_cn⟩: the last is a Θ with no DNS input beyond the kernel calibration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from smolagg.collision import critical_velocity
from smolagg.units import PAPER_UNITS
from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.predict import headon_gamma_theta
from validation.reference import paper_runs, smolagg_scene

TITLE = "Head-on sticking: the DNS-DEM's collisions against the critical velocity of Eq. (18)"


#: Bound on the a-priori Θ's relative error at every St_k (10 % is the goal where the impact
#: law was established, St_k = 5.8).
APRIORI_BOUND = 0.15


@dataclass(frozen=True)
class Settings:
    stationary_from: float = 2.0
    max_adhesion: float = 20.0  # runs where not every collision sticks
    established_stokes: float = 5.8  # where the head-on rule is a promise, not a measurement
    # below it v_c ≪ ⟨v_cn⟩ (Ad = 0.013: v_c/⟨v_cn⟩ = 0.005) and the few impacts that stick sit
    # in the far tail of the speeds, where a fifth of those below v_c rebound (the tangential
    # motion that a head-on rule leaves out): measured there, not promised
    min_adhesion_number: float = 0.1
    fast: bool = False


def run(settings: Settings = Settings()) -> CaseResult:
    rows, bins_rows, checks, panels, apriori_errors = [], [], [], [], []
    for r in paper_runs():
        if r.contact != "jkr" or r.adhesion > settings.max_adhesion:
            continue
        scene = smolagg_scene(r)
        v_c = critical_velocity(scene.particles)
        c = r.primary_collisions(settings.stationary_from)
        pp = c[(c["size_i"] == 1) & (c["size_j"] == 1)]
        v = pp["v_cn"].to_numpy() * PAPER_UNITS.velocity
        stuck = pp["stuck"].fillna(False).to_numpy(dtype=bool)
        below = float(np.mean(v < v_c))
        sigma = float(np.mean(v)) / math.sqrt(math.pi / 2.0)
        rayleigh = 1.0 - math.exp(-(v_c**2) / (2.0 * sigma**2))
        gamma_apriori = headon_gamma_theta(scene)
        # outcome against the head-on prediction, collision by collision
        agree = float(np.mean(stuck == (v < v_c)))
        rows.append(
            {
                "run": r.label,
                "Ad": r.adhesion,
                "v_c_m_s": v_c,
                "collisions": int(v.size),
                "stuck_fraction": float(stuck.mean()),
                "P_below_vc_measured": below,
                "P_below_vc_rayleigh": rayleigh,
                "P_below_vc_gengamma_calibrated": gamma_apriori,
                "outcome_agreement": agree,
            }
        )
        edges = v_c * np.array([0.0, 0.25, 0.5, 0.75, 0.9, 1.1, 1.5, 2.0, 4.0, 20.0])
        idx = np.digitize(v, edges) - 1
        for k in range(edges.size - 1):
            sel = idx == k
            if sel.any():
                bins_rows.append(
                    {
                        "run": r.label,
                        "v_over_vc_from": edges[k] / v_c,
                        "v_over_vc_to": edges[k + 1] / v_c,
                        "collisions": int(sel.sum()),
                        "stuck_fraction": float(stuck[sel].mean()),
                    }
                )
        panels.append((r, v / v_c, stuck))
        # the rule was established at St_k = 5.8; at other Stokes numbers it is measured
        adhesion_controlled = float(r.summary["Ad_n"]) >= settings.min_adhesion_number
        established = (
            abs(r.stokes / settings.established_stokes - 1.0) < 0.05 and adhesion_controlled
        )
        where = f"St_k = {r.stokes:g}, Ad = {r.adhesion:g}"
        checks += [
            Check(
                f"collisions whose outcome the head-on v_c predicts, {where}",
                agree,
                1.0,
                0.05,
                required=established,
                note="stick iff v_cn < v_c (Eq. 18 with the run's material)",
            ),
            Check(
                f"sticking fraction = P(v_cn < v_c) of the measured speeds, {where}",
                below,
                float(stuck.mean()),
                0.10,
                required=established,
            ),
            Check(
                f"P(v_cn < v_c) of a Rayleigh law with the measured mean, {where}",
                rayleigh,
                float(stuck.mean()),
                0.25,
                required=False,
                note="the Gaussian relative-velocity assumption",
            ),
            Check(
                f"a-priori Θ: generalised gamma law at the calibrated ⟨v_cn⟩, {where}",
                gamma_apriori,
                float(stuck.mean()),
                0.10,
                required=established and bool(np.isfinite(gamma_apriori)),
                note="no DNS input beyond the kernel calibration",
            ),
        ]
        if np.isfinite(gamma_apriori) and adhesion_controlled:
            apriori_errors.append((where, abs(gamma_apriori / float(stuck.mean()) - 1.0)))
    if apriori_errors:
        worst, err = max(apriori_errors, key=lambda e: e[1])
        checks.append(
            Check(
                "a-priori Θ (generalised gamma law, calibrated ⟨v_cn⟩) within 15 % of the DEM's "
                "sticking at "
                f"every St_k, Ad_n ≥ {settings.min_adhesion_number:g}",
                err,
                0.0,
                APRIORI_BOUND,
                kind="at-most",
                note=f"largest at {worst}; the one-shape gamma law was 11 % off at St_k = 2.9 "
                "(docs/validation.md)",
            )
        )
    frame = pd.DataFrame(rows)
    bins = pd.DataFrame(bins_rows)
    fig, (ax,) = new_figure(width=5.5)
    for k, (r, _v, _stuck) in enumerate(panels):
        sub = bins[bins["run"] == r.label]
        mid = 0.5 * (sub["v_over_vc_from"] + sub["v_over_vc_to"])
        ax.semilogx(
            mid,
            sub["stuck_fraction"],
            "o-",
            color=f"C{k}",
            label=f"DNS-DEM St_k = {r.stokes:g}, Ad = {r.adhesion:g}",
        )
    ax.axvline(1.0, color="k", ls=":", label="head-on v_c (Eq. 18)")
    ax.set_xlabel("v_cn / v_c")
    ax.set_ylabel("fraction of collisions that stick")
    ax.legend(fontsize=7)
    text = markdown_table(frame) + "\n" + markdown_table(bins)
    return CaseResult(
        "headon_sticking", TITLE, checks, {"headon": frame, "bins": bins}, {"sticking": fig}, text
    )
