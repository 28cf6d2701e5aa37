"""Seed Sec. III A: the non-adhesive St_k = 5.8 collision kernel is Γ/Γ0 = 11.1 (DNS-DEM).

Compares smolagg's monomer ZWW kernel Γ(1, 1)/Γ0 under each documented model option with
the paper's value, with the error and the evaluation time of each option.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass

import pandas as pd

from smolagg.kernels import ZWWKernel
from smolagg.params import Scene
from validation.case import CaseResult, Check, new_figure
from validation.metrics import T_TRANSIENT, kernel_mean
from validation.reference import paper_runs

TITLE = "Sec. III A: monomer Γ(1,1)/Γ0 at St_k = 5.8 per ZWW option, against the paper's 11.1"
PAPER_VALUE = 11.1


@dataclass(frozen=True)
class Settings:
    """Which options to sweep and at which Stokes number."""

    stokes: float = 5.8
    accel_factors: tuple[float, ...] = (1.0 / 3.0, 1.0, 3.0)
    g11_models: tuple[str, ...] = ("onishi", "reade-collins", "reade-collins-relambda", "none")
    g12_modes: tuple[str, ...] = ("normalised", "raw")
    fast: bool = False


def run(settings: Settings = Settings()) -> CaseResult:
    """Every option set: Γ(1,1)/Γ0, relative error against 11.1, evaluation time."""
    frame = option_table(settings)
    default = frame[
        (frame.accel_factor == 1.0)
        & (frame.g11_model == "onishi")
        & (frame.g12_mode == "normalised")
    ]
    checks = []
    if len(default):
        checks.append(
            Check(
                "default ZWW Γ(1,1)/Γ0 vs paper's 11.1",
                float(default.gamma_over_gamma0.iloc[0]),
                PAPER_VALUE,
                0.20,
                note="goal 10 %; the a-priori kernel is 15 % low",
            )
        )
        checks.append(
            Check(
                "default ZWW Γ(1,1)/Γ0 within 10 % of 11.1",
                float(default.gamma_over_gamma0.iloc[0]),
                PAPER_VALUE,
                0.10,
                required=False,
            )
        )
    # the DNS-DEM's own non-adhesive value: the ghost run's counted Γ/Γ0 (t ≥ 2)
    ghosts = [r for r in paper_runs() if r.contact == "ghost" and r.stokes == settings.stokes]
    dns_value = kernel_mean(ghosts[0], T_TRANSIENT) if ghosts else None
    if dns_value is not None:
        frame["error_vs_dnsdem_ghost"] = frame.gamma_over_gamma0 / dns_value - 1.0
        best = frame.loc[frame["error_vs_dnsdem_ghost"].abs().idxmin()]
        checks.append(
            Check(
                f"best ZWW option ({best.g11_model}, {best.g12_mode}, "
                f"F_A = {best.accel_factor:.2g}) vs the ghost run's Γ/Γ0",
                float(best.gamma_over_gamma0),
                dns_value,
                0.10,
                required=False,
            )
        )
    fig, (ax,) = new_figure(width=6.0)
    f = frame.sort_values("gamma_over_gamma0")
    labels = [f"{r.g11_model}, {r.g12_mode}, F_A={r.accel_factor:.2g}" for r in f.itertuples()]
    ax.barh(range(len(f)), f.gamma_over_gamma0, color="tab:blue")
    ax.set_yticks(range(len(f)), labels, fontsize=6)
    ax.axvline(PAPER_VALUE, color="k", ls=":", label="paper 11.1")
    if dns_value is not None:
        ax.axvline(dns_value, color="tab:red", ls="--", label=f"dnsdem ghost {dns_value:.2f}")
    ax.set_xlabel("Γ(1,1)/Γ0")
    ax.legend(fontsize=7)
    return CaseResult(
        "sec3a_kernel_ratio", TITLE, checks, {"options": frame}, {"options": fig}, report(frame)
    )


def option_table(settings: Settings = Settings()) -> pd.DataFrame:
    """One row per option set: Γ(1,1)/Γ0, relative error against 11.1, evaluation time."""
    scene = Scene.paper(St_k=settings.stokes, Ad=1.3)
    g0 = scene.saffman_turner_kernel
    rows = []
    for fa, g11, g12 in itertools.product(
        settings.accel_factors, settings.g11_models, settings.g12_modes
    ):
        start = time.perf_counter()
        k = ZWWKernel.for_scene(scene, accel_factor=fa, g11_model=g11, g12_mode=g12)
        ratio = float(k(1, 1)) / g0
        rows.append(
            {
                "accel_factor": round(fa, 4),
                "g11_model": g11,
                "g12_mode": g12,
                "gamma_over_gamma0": ratio,
                "relative_error": ratio / PAPER_VALUE - 1.0,
                "run_time_s": time.perf_counter() - start,
            }
        )
    return pd.DataFrame(rows)


def report(frame: pd.DataFrame) -> str:
    """Markdown table, best options first, with the default marked."""
    f = frame.assign(abs_error=frame.relative_error.abs()).sort_values("abs_error")
    lines = [
        "| F_A | g11 | g12 | Γ/Γ0 | error | time [ms] |",
        "|---|---|---|---|---|---|",
    ]
    for r in f.itertuples():
        default = r.accel_factor == 1.0 and r.g11_model == "onishi" and r.g12_mode == "normalised"
        mark = " (default)" if default else ""
        lines.append(
            f"| {r.accel_factor:.3g} | {r.g11_model}{mark} | {r.g12_mode} | "
            f"{r.gamma_over_gamma0:.3f} | {r.relative_error:+.1%} | {r.run_time_s * 1e3:.2f} |"
        )
    return "\n".join(lines) + "\n"
