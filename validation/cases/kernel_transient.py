"""The start-up of the collision rate: how much of smolagg's κ error is the DNS-DEM's release.

dnsdem releases its particles uniformly at the fluid velocity, and the monomer collision rate
Γ(1,1) needs about τ_p to reach its plateau (and overshoots it at St_k ≥ 5.8); the PBE's kernel
is stationary from t = 0. For every adhesive run: Γ(1,1)/Γ0 per time window, and the default
(calibrated) model's κ errors solved on its own clock and on the DNS-DEM's collision clock
τ(t) = ∫ f dt (:mod:`validation.transient`). What is left on the DNS-DEM's clock is the
model's own error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.collision_rates import monomer_kernel_history
from validation.metrics import T_TRANSIENT, dns_metrics, max_abs_relative_error
from validation.predict import KERNELS, model_breakage, predict, theta_sources
from validation.reference import paper_runs, smolagg_scene
from validation.transient import collision_clock, rate_factor

TITLE = "Start-up of the collision rate: the PBE on the DNS-DEM's collision clock"


@dataclass(frozen=True)
class Settings:
    kernel: str = "calibrated"
    theta_source: str = "headon-gamma"
    fast: bool = False


def run(settings: Settings = Settings()) -> CaseResult:
    runs = [r for r in paper_runs() if r.contact != "ghost"]
    kernel = KERNELS[settings.kernel]
    histories, errors, curves, checks = [], [], {}, []
    for r in runs:
        h = monomer_kernel_history(r)
        h["f"] = rate_factor(h)
        h.insert(0, "run", r.label)
        histories.append(h)
        d = dns_metrics(r)
        t = d["t_T0"].to_numpy()
        tau = collision_clock(h, t)
        theta = theta_sources(r, kernel)[settings.theta_source]
        breakage = model_breakage(r)
        win = t >= T_TRANSIENT
        row = {"run": r.label, "theta": theta, "tau_end": float(tau[-1])}
        fh = r.fluid_history()  # the turbulence the particles saw, where the run recorded it
        row["epsilon_end_over_start"] = (
            float(fh["epsilon_over_start"].iloc[-1]) if fh is not None and len(fh) else np.nan
        )
        for label, clock in (("own", None), ("dns", tau)):
            p = predict(
                smolagg_scene(r), theta, t, kernel=kernel, breakage=breakage, clock_T0=clock
            ).metrics
            row[f"err_kappa_fit_{label}_clock"] = max_abs_relative_error(
                p["kappa_fit"][win], d["kappa_fit"][win]
            )
            row[f"err_kappa_m0_{label}_clock"] = max_abs_relative_error(
                p["kappa_m0"][win], d["kappa_m0"][win]
            )
            with np.errstate(invalid="ignore", divide="ignore"):  # κ = 0 at t = 0
                ratio = p["kappa_m0"].to_numpy() / d["kappa_m0"].to_numpy()
            curves[(r.label, label)] = (t, ratio)
        errors.append(row)
        first = h.iloc[0]
        checks.append(
            Check(
                f"Γ(1,1) in t < {first.t_to:g} over its mean for t ≥ 1, {r.label}",
                float(first.f),
                0.0,
                0.5,
                kind="at-most",
                required=False,
                note=f"{int(first.collisions)} collisions: the release is unclustered",
            )
        )
        checks.append(
            Check(
                f"κ from M0 within 10 % for {T_TRANSIENT:g} ≤ t ≤ {r.t_end:g} on the DNS-DEM's "
                f"clock, {r.label}",
                row["err_kappa_m0_dns_clock"],
                0.0,
                0.10,
                kind="at-most",
                required=False,
                note=f"on its own clock: {row['err_kappa_m0_own_clock']:.3f}",
            )
        )
    hist = pd.concat(histories, ignore_index=True)
    err = pd.DataFrame(errors)
    own, dns = err["err_kappa_m0_own_clock"].mean(), err["err_kappa_m0_dns_clock"].mean()
    checks.append(
        Check(
            "mean κ-from-M0 error over the runs: DNS-DEM clock at most the PBE's own",
            float(dns),
            0.0,
            float(own),
            kind="at-most",
            note=f"own clock {own:.3f}; the start-up explains {1 - dns / own:.0%} of it",
        )
    )
    fig, (a1, a2) = new_figure(ncols=2, width=5.2)
    for k, (name, sub) in enumerate(hist.groupby("run", sort=False)):
        edges = np.append(sub["t_from"].to_numpy(), sub["t_to"].to_numpy()[-1])
        a1.stairs(sub["gamma_over_gamma0"].to_numpy(), edges, color=f"C{k}", label=name)
        for label, ls in (("own", ":"), ("dns", "-")):
            t, ratio = curves[(name, label)]
            a2.plot(t, 100 * (ratio - 1), ls, color=f"C{k}", label=name if label == "dns" else None)
    a1.set_xlabel("t [T0]")
    a1.set_ylabel("Γ(1,1)/Γ0 (DNS-DEM, per window)")
    a1.legend(fontsize=6)
    a2.axhline(0.0, color="0.6", lw=0.8)
    a2.set_xlabel("t [T0]")
    a2.set_ylabel("κ from M0, smolagg/DNS-DEM − 1 [%]")
    a2.set_title("dotted: PBE clock, solid: DNS-DEM clock", fontsize=8)
    a2.legend(fontsize=6)
    text = (
        f"Default model ({settings.kernel} kernel, Θ = {settings.theta_source}, head-on "
        "breakage law). f: Γ(1,1) of each window over its mean for t ≥ 1.\n\n"
        + markdown_table(err)
        + "\n\n"
        + markdown_table(hist)
    )
    return CaseResult(
        "kernel_transient",
        TITLE,
        checks,
        {"kernel_transient": err, "history": hist},
        {"transient": fig},
        text,
    )
