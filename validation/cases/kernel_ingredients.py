"""Kernel ingredients from the ghost runs (no contact forces, no lubrication): the radial
distribution function g(2r_p) and the mean radial relative speed ⟨|w_r|⟩ at contact, against
the ZWW model's monomer values (Eq. 15), and the ghost collision velocities against the
Gaussian (Rayleigh) relation ⟨v_cn⟩ = (π/2)⟨|w_r|⟩ behind smolagg's a-priori Ad_n.

g and ⟨|w_r|⟩ are measured in the shell 2r_p ≤ r < 2.2 r_p at every output time t ≥ 2; the
kinematic kernel 2πR²⟨|w_r|⟩g (R = 2r_p) of those measurements must agree with the directly
counted Γ of the same run (overlap formations per unit time), which checks the counting.

Beside each ghost run, the adhesive JKR run of the same St_k with the highest sticking
fraction (the kernel calibration's run): the ratio of their monomer kernels Γ(1, 1) is the
collision efficiency that the lubrication film (and the rebounds' re-collisions) leave, the
part of the calibrated kernel factor that is not turbulence kinematics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from smolagg.kernels import ZWWKernel
from smolagg.units import PAPER_UNITS
from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.collision_rates import measured_kernel
from validation.metrics import T_TRANSIENT, kernel_mean
from validation.reference import ReferenceRun, paper_runs, smolagg_scene

TITLE = "Kernel ingredients: g(2r_p) and ⟨|w_r|⟩ of ghost particles against the ZWW model"


#: The ZWW options without measured input (``smolagg.kernels.G11_MODELS`` less the table).
APRIORI_G11_MODELS = ("onishi", "reade-collins", "reade-collins-relambda", "none")


@dataclass(frozen=True)
class Settings:
    tolerance: float = 0.20
    fast: bool = False
    # the paper (Sec. III B): at St_k = 0.72 "the lubrication force ... significantly reduces
    # the collision rate for particles with small inertia"
    weak_inertia: float = 1.0
    max_weak_inertia_efficiency: float = 0.5


def monomer_kernel(run: ReferenceRun) -> float:
    """Γ(1, 1)/Γ0 of a run over t ≥ 1 (:func:`validation.collision_rates.measured_kernel`)."""
    k = measured_kernel(run, 1, 1.0)
    return float(k["dns"].iloc[0])


def adhesive_partner(ghost: ReferenceRun) -> ReferenceRun | None:
    """The JKR run of the ghost's St_k with the highest sticking fraction, or None."""
    same = [r for r in paper_runs(contacts=("jkr",)) if r.stokes == ghost.stokes]
    return max(same, key=lambda r: r.summary["sticking_fraction"], default=None)


def run(settings: Settings = Settings()) -> CaseResult:
    ghosts = [r for r in paper_runs() if r.contact == "ghost"]
    rows, checks = [], []
    u0 = PAPER_UNITS.velocity
    for r in ghosts:
        ps = r.pair_statistics()
        ps = ps[ps["time"] >= T_TRANSIENT]
        w_pairs = ps["n_pairs"].to_numpy()
        g = float(np.mean(ps["g_contact"]))
        w = float(np.sum(ps["mean_abs_wr"] * w_pairs) / np.sum(w_pairs))  # pair-weighted
        scene = smolagg_scene(r)
        parts = ZWWKernel.for_scene(scene).parts(1, 1)
        w_model = float(parts["mean_radial_velocity"]) / u0
        g_model = float(parts["g11"])
        big_r = 2.0 * r.radius
        kinematic = 2.0 * math.pi * big_r**2 * w * g / r.gamma0
        counted = kernel_mean(r, T_TRANSIENT)
        c = r.primary_collisions(T_TRANSIENT)
        v_cn = float(c["v_cn"].mean())
        rows.append(
            {
                "run": r.label,
                "St_k": r.stokes,
                "g_dns": g,
                "g_zww": g_model,
                "w_dns_m_s": w * u0,
                "w_zww_m_s": w_model * u0,
                "gamma_counted": counted,
                "gamma_kinematic": kinematic,
                "gamma_zww": float(parts["kernel"]) / scene.saffman_turner_kernel,
                "v_cn_m_s": v_cn * u0,
                "v_cn_over_w": v_cn / w,
                "rayleigh_ratio": math.pi / 2.0,
            }
        )
        # the a-priori ZWW options (their g11 models) against the ghost's counted monomer rate
        options = {}
        for model in APRIORI_G11_MODELS:
            k = ZWWKernel.for_scene(scene, g11_model=model)
            options[model] = float(k.parts(1, 1)["kernel"]) / scene.saffman_turner_kernel
            rows[-1][f"gamma11_zww_{model}"] = options[model]
        best = min(options, key=lambda m: abs(math.log(options[m] / counted)))
        checks.append(
            Check(
                f"best a-priori ZWW Γ(1, 1)/Γ0 (g11 {best}) vs ghost, St_k = {r.stokes:g}",
                options[best],
                counted,
                settings.tolerance,
                required=False,
                note=", ".join(f"{m}: {g:.3g}" for m, g in options.items()),
            )
        )
        partner = adhesive_partner(r)
        if partner is not None:
            g11_ghost, g11_jkr = monomer_kernel(r), monomer_kernel(partner)
            rows[-1] |= {
                "adhesive_run": partner.label,
                "gamma11_ghost": g11_ghost,
                "gamma11_adhesive": g11_jkr,
                "collision_efficiency": g11_jkr / g11_ghost,
            }
            if r.stokes < settings.weak_inertia:
                checks.append(
                    Check(
                        f"lubrication cuts the monomer collision rate at St_k = {r.stokes:g}: "
                        f"Γ(1, 1) of {partner.label} / ghost",
                        g11_jkr / g11_ghost,
                        0.0,
                        settings.max_weak_inertia_efficiency,
                        kind="at-most",
                        note="the paper's Sec. III B statement at St_k = 0.72",
                    )
                )
        checks += [
            Check(
                f"kinematic 2πR²⟨|w_r|⟩g vs counted Γ/Γ0, St_k = {r.stokes:g}",
                kinematic,
                counted,
                0.15,
                note="the ghost counting against its own pair statistics",
            ),
            Check(
                f"ZWW g11 vs ghost g(2r_p), St_k = {r.stokes:g}",
                g_model,
                g,
                settings.tolerance,
                required=False,
            ),
            Check(
                f"ZWW ⟨|w_r|⟩ vs ghost, St_k = {r.stokes:g}",
                w_model,
                w,
                settings.tolerance,
                required=False,
            ),
            Check(
                f"ghost ⟨v_cn⟩/⟨|w_r|⟩ vs Gaussian π/2, St_k = {r.stokes:g}",
                v_cn / w,
                math.pi / 2.0,
                settings.tolerance,
                required=False,
                note="the a-priori ⟨v_cn⟩'s assumption",
            ),
        ]
    if not ghosts:
        checks.append(Check("ghost runs committed", 0.0, 1.0, 0.0, kind="absolute", required=False))
    frame = pd.DataFrame(rows)
    fig, axes = new_figure(ncols=2, width=4.5)
    if len(frame):
        for ax, (dns, zww, lab) in zip(
            axes,
            (("g_dns", "g_zww", "g(2r_p)"), ("w_dns_m_s", "w_zww_m_s", "⟨|w_r|⟩ [m/s]")),
            strict=True,
        ):
            ax.plot(frame["St_k"], frame[dns], "o", label="ghost DNS-DEM")
            ax.plot(frame["St_k"], frame[zww], "s", mfc="none", label="ZWW model")
            ax.set_xscale("log")
            ax.set_xlabel("St_k")
            ax.set_ylabel(lab)
            ax.legend(fontsize=7)
    text = markdown_table(frame) if len(frame) else "No ghost run is committed yet.\n"
    return CaseResult(
        "kernel_ingredients", TITLE, checks, {"ingredients": frame}, {"ingredients": fig}, text
    )
