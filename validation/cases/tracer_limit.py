"""The Saffman–Turner limit in the embedded DNS: fluid tracers (St_k → 0) counted as ghosts.

For particles that follow the fluid, with R = 2r_p small against η, the collision kernel is
Saffman–Turner's Γ0 = (8πε/(15ν))^{1/2} R³ (seed Sec. III.A), the normalisation of every Γ/Γ0
in the paper: the tracer run must give Γ/Γ0 = 1. Its ingredients are g(R) = 1 (tracers of an
incompressible flow stay uniform) and ⟨|w_r|⟩ = (2/(15π))^{1/2} R/τ_η (a Gaussian radial
velocity gradient of variance ε/(15ν)). All three are measured after the t < 2 transient; the
counting error of Γ is 1/√(collisions).

Measured at 128³: Γ/Γ0 = 0.82 ± 0.02, not 1. The particles move in the field interpolated
with the roma3 kernel, whose longitudinal gradient variance is 0.746 of the spectral ε/(15ν)
(0.645 with peskin4; 20 000 random points of the spun-up field), so Saffman–Turner on the
field the particles see gives 0.746^{1/2} = 0.86, while Γ0 takes ε from the spectrum. The
check against 1 therefore stays open; the counting is checked against the run's own pair
statistics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.metrics import T_TRANSIENT, kernel_mean
from validation.reference import paper_runs

TITLE = "Saffman–Turner limit: tracer Γ/Γ0, g(2r_p) and ⟨|w_r|⟩ in the DNS"


@dataclass(frozen=True)
class Settings:
    tolerance: float = 0.05
    fast: bool = False


def saffman_turner_radial_speed(radius: float, epsilon: float, viscosity: float) -> float:
    """⟨|w_r|⟩ = (2/(15π))^{1/2} R (ε/ν)^{1/2} of tracers at R = 2r_p [L0/T0]."""
    return math.sqrt(2.0 / (15.0 * math.pi)) * 2.0 * radius * math.sqrt(epsilon / viscosity)


def measure(r, settings: Settings = Settings()) -> tuple[dict, list[Check]]:
    """The tracer run ``r``'s Γ/Γ0, g(2r_p) and ⟨|w_r|⟩ (t ≥ 2) and their checks."""
    ps = r.pair_statistics()
    ps = ps[ps["time"] >= T_TRANSIENT]
    n_pairs = ps["n_pairs"].to_numpy()
    g = float(np.mean(ps["g_contact"]))
    w = float(np.sum(ps["mean_abs_wr"] * n_pairs) / np.sum(n_pairs))
    w_st = saffman_turner_radial_speed(r.radius, r.epsilon0, r.viscosity)
    counted = kernel_mean(r, T_TRANSIENT)
    n_coll = len(r.primary_collisions(T_TRANSIENT))
    noise = 1.0 / math.sqrt(max(n_coll, 1))
    kinematic = 2.0 * math.pi * (2.0 * r.radius) ** 2 * w * g / r.gamma0
    row = {
        "run": r.label,
        "tracers": r.n_particles,
        "collisions_t_ge_2": n_coll,
        "gamma_over_gamma0": counted,
        "counting_error": noise,
        "gamma_kinematic": kinematic,
        "g_contact": g,
        "w_dns": w,
        "w_saffman_turner": w_st,
        "w_ratio": w / w_st,
        "radius_over_eta": r.radius / (r.viscosity**3 / r.epsilon0) ** 0.25,
    }
    checks = [
        Check(
            "tracer Γ/Γ0 vs Saffman–Turner's 1",
            counted,
            1.0,
            settings.tolerance,
            required=False,
            note=f"counting error ±{noise:.1%} (1σ, {n_coll} collisions); the particles see "
            "the interpolated field, whose gradient variance is 0.75 of ε/(15ν) at 128³ "
            "(roma3), so ST on that field gives 0.86",
        ),
        Check(
            "tracer kinematic 2πR²⟨|w_r|⟩g vs counted Γ/Γ0",
            kinematic,
            counted,
            0.10,
            note="the counting against the run's own pair statistics",
        ),
        Check("tracer g(2r_p) vs 1", g, 1.0, settings.tolerance, required=False),
        Check(
            "tracer ⟨|w_r|⟩ vs (2/(15π))^{1/2} R/τ_η",
            w,
            w_st,
            settings.tolerance,
            required=False,
            note="R = 2r_p is not ≪ η in the paper's scene",
        ),
    ]
    return row, checks


def run(settings: Settings = Settings()) -> CaseResult:
    tracers = paper_runs(contacts=("ghost",), motions=("tracer",))
    rows, checks = [], []
    for r in tracers:
        row, c = measure(r, settings)
        rows.append(row)
        checks += c
    if not tracers:
        checks.append(Check("tracer run committed", 0.0, 1.0, 0.0, kind="absolute", required=False))
    frame = pd.DataFrame(rows)
    fig, axes = new_figure(ncols=2, width=4.5)
    for r in tracers:
        k = r.kernel
        axes[0].plot(k["time"], k["gamma_over_gamma0"], "o-", ms=3, label=r.label)
        ps = r.pair_statistics()
        w_st = saffman_turner_radial_speed(r.radius, r.epsilon0, r.viscosity)
        axes[1].plot(ps["time"], ps["g_contact"], "o-", ms=3, label="g(2r_p)")
        axes[1].plot(ps["time"], ps["mean_abs_wr"] / w_st, "s-", ms=3, label="⟨|w_r|⟩ / ST")
    axes[0].axhspan(1 - settings.tolerance, 1 + settings.tolerance, color="0.85", label="1 ± 5 %")
    axes[0].axvline(T_TRANSIENT, color="k", ls=":", lw=0.8)
    axes[0].set_xlabel("t [T0]")
    axes[0].set_ylabel("Γ/Γ0")
    axes[1].axhline(1.0, color="k", ls=":")
    axes[1].set_xlabel("t [T0]")
    axes[1].set_ylabel("tracer / Saffman–Turner")
    axes[0].legend(fontsize=7)
    if tracers:
        axes[1].legend(fontsize=7)
    text = markdown_table(frame) if len(frame) else "No tracer run is committed yet.\n"
    return CaseResult("tracer_limit", TITLE, checks, {"tracers": frame}, {"tracers": fig}, text)
