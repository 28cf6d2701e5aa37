"""Ablation of one adhesion-controlled scene: what each numerical shortcut and physics term changes.

The base is the committed St_k = 5.8, Ad = 13 run (seed 1); each ablation run
(``validation.matrix.ABLATIONS``) switches one thing: the full JKR stiffness with the paper's
dt_C instead of the reduced stiffness, interpolation of the fluid every particle step instead
of once per fluid step, one exact step per fluid step for particles with no neighbour in reach
instead of the particle steps, hit-and-stick rigid agglomerates instead of JKR contacts, settled
agglomerates crossing fluid steps as rigid bodies (against the exact-flight run), one-way
instead of two-way coupling, no lift, no lubrication. For each: the change of Γ/Γ0 (t ≥ 2), κ
at t_end (Eq. 14 fit and from M0), the fraction in agglomerates, the per-collision sticking
fraction, Θ of Eq. (16), in units of the seed ensemble's run-to-run spread σ of the same
quantity (case ``seed_spread``), and the wall time against the base run's.

A numerical shortcut is justified when it changes nothing beyond 3σ; a physics term whose
removal changes nothing beyond 3σ is one that this scene need not compute.

Some shortcuts are checked on further bases as well (``validation.matrix.SHORTCUT_CHECKS``: the
exact flight and the rigid settled agglomerates at Ad = 1.3 and 64, weak and strong adhesion).
Each further base is measured in the spread of its own seed ensemble
(``validation.matrix.SEED_ADS``) once two of its seeds are committed; until then σ is the Ad = 13
ensemble's relative spread times the base run's value (the κ's of a weakly adhesive run rest on
fewer merges, so this σ is, if anything, too small there, and the check stricter).

Where one run of a shortcut cannot decide against the old step's seeds
(``validation.matrix.SHORTCUT_SEEDS``: the rigid settled agglomerates at Ad = 1.3), the
shortcut has seeds of its own, and the mean of its seeds is compared with the mean of the old
step's seeds in the standard error of that difference, √(s_new²/n_new + s_old²/n_old) (Welch).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.cases.seed_spread import MIN_SEEDS
from validation.ensemble import TIMES, ensembles, seed_table, spread
from validation.matrix import (
    ABLATION_BASE,
    ABLATION_REFERENCE,
    ABLATION_TAG,
    ABLATIONS,
    SHORTCUT_CHECKS,
    SHORTCUT_SEEDS,
)
from validation.reference import ReferenceRun, paper_runs

TITLE = (
    "Ablation at St_k = 5.8, Ad = 13 (and the exact flight and rigid settled agglomerates at "
    "Ad = 1.3, 64): each shortcut and physics term against the seed spread"
)
#: The compared quantities: column of :func:`seed_table` → label.
QUANTITIES = {
    "gamma_over_gamma0": "Γ/Γ0",
    "kappa_fit_t20": "κ fit (t = 20)",
    "kappa_m0_t20": "κ from M0 (t = 20)",
    "in_agglomerates_t20": "in agglomerates (t = 20)",
    "sticking": "sticking fraction",
    "theta_eq16": "Θ of Eq. (16)",
}
SHORTCUTS = (
    "full_stiffness",
    "interpolate_every_step",
    "exact_flight",
    "hit_and_stick",
    "hit_and_stick_exact_flight",
    "rigid_settled",
)


def _verdict(kind: str, sigmas: float, settings) -> str:
    within = sigmas <= settings.sigmas
    if kind == "shortcut":
        return "the shortcut is justified" if within else "the shortcut changes the result"
    return "the scene could do without the term" if within else "the scene needs the term"


@dataclass(frozen=True)
class Settings:
    sigmas: float = 3.0
    fast: bool = False


def _base_and_noise(
    fast: bool, base_scene: tuple[float, float] = ABLATION_BASE
) -> tuple[ReferenceRun | None, pd.Series]:
    """The base run (seed 1) at (St_k, Ad) and its seed ensemble's std of every quantity (NaN
    with fewer than two seeds committed)."""
    group = ensembles().get((*base_scene, "jkr"), [])
    base = next((r for r in group if r.seed == 1), None)
    if base is None:
        base = _base_run(base_scene)
    if len(group) >= 2:
        s = spread(seed_table(group, fast=fast)).set_index("quantity")["std"]
    else:
        s = pd.Series({q: math.nan for q in QUANTITIES})
    return base, s


def _base_run(base_scene: tuple[float, float]) -> ReferenceRun | None:
    """The committed JKR run (seed 1, no ablation) at (St_k, Ad), or None."""
    return next(
        (r for r in paper_runs(contacts=("jkr",)) if (r.stokes, r.adhesion) == tuple(base_scene)),
        None,
    )


def _scaled_noise(noise: pd.Series, ensemble_row: pd.Series, base_row: pd.Series) -> pd.Series:
    """σ for another base: the ensemble's relative spread times the base run's values."""
    return pd.Series(
        {
            q: float(noise.get(q, math.nan)) / float(ensemble_row[q]) * float(base_row[q])
            if float(ensemble_row[q])
            else math.nan
            for q in QUANTITIES
        }
    )


def _noise_for(
    base_scene: tuple[float, float],
    noise: pd.Series,
    ensemble_row: pd.Series,
    base_row: pd.Series,
    cache: dict[tuple[float, float], pd.Series],
    fast: bool,
) -> tuple[pd.Series, str]:
    """σ of every quantity on ``base_scene`` and where it comes from: the ablation base's own
    ensemble (``noise``), the base scene's own ensemble once two seeds are committed, else the
    ablation base's relative spread scaled to ``base_row`` (:func:`_scaled_noise`)."""
    if tuple(base_scene) == tuple(ABLATION_BASE):
        return noise, f"seeds at Ad = {ABLATION_BASE[1]:g}"
    if base_scene not in cache:
        cache[base_scene] = _base_and_noise(fast, base_scene)[1]
    own = cache[base_scene]
    if np.isfinite(own.get("gamma_over_gamma0", math.nan)):
        return own, f"seeds at Ad = {base_scene[1]:g}"
    scaled = _scaled_noise(noise, ensemble_row, base_row)
    return scaled, f"seeds at Ad = {ABLATION_BASE[1]:g}, scaled"


def _label(row: dict) -> str:
    """The switch, with the base's Ad where it is not the ablation base."""
    name = row["switch"].replace("_", " ")
    if row["adhesion"] != ABLATION_BASE[1]:
        name += f" at Ad = {row['adhesion']:g}"
    return name


def _against(row: dict) -> str:
    """What a row is measured against: the base run, or the run of the shortcut it refines."""
    ref = ABLATION_REFERENCE.get(row["switch"])
    return f"the {ref.replace('_', ' ')} run" if ref else "the base run"


def _refresh_name(switch: str, base_scene: tuple[float, float]) -> str:
    st, ad = base_scene
    return f"paper128_St{st:g}_Ad{ad:g}{ABLATION_TAG}{switch}"


def compare(
    run: ReferenceRun, base_row: pd.Series, base_wall: float, noise: pd.Series, fast: bool
) -> dict:
    """One ablation run against the base: values, differences and their size in σ."""
    row_v = seed_table([run], fast=fast).iloc[0]
    out = {"switch": run.ablation, "adhesion": run.adhesion, "run": run.name}
    for q in QUANTITIES:
        v, b, s = float(row_v[q]), float(base_row[q]), float(noise.get(q, math.nan))
        out[q] = v
        out[f"{q}_change"] = v / b - 1.0 if b else math.nan
        out[f"{q}_sigmas"] = _in_sigmas(v - b, s) if math.isfinite(s) else math.nan
    out["wall_time_ratio"] = run.wall_time / base_wall if base_wall > 0 else math.nan
    out["wall_min"] = run.wall_time / 60.0
    return out


#: The new step against the old one (the committed stepper of the seed ensembles): Γ/Γ0, κ
#: (Eq. 14 fit) at every time of :data:`validation.ensemble.TIMES` and the sticking fraction.
OLD_STEP_QUANTITIES = {
    "gamma_over_gamma0": "Γ/Γ0",
    **{f"kappa_fit_t{t:g}": f"κ({t:g})" for t in TIMES},
    "sticking": "sticking",
}


def _in_sigmas(difference: float, sigma: float) -> float:
    """difference/σ; with σ = 0 (the seeds agree exactly, e.g. every collision sticks) 0 for
    no difference and ±∞ for any other."""
    if sigma > 0:
        return difference / sigma
    if difference == 0:
        return 0.0
    return math.copysign(math.inf, difference) if math.isfinite(difference) else math.nan


def _within_three(name: str, zs: dict[str, float], unit: str) -> Check:
    """The check that the largest |z| of :data:`OLD_STEP_QUANTITIES` is at most 3 (z in
    ``unit``: seed σ or standard errors), every z in its note."""
    worst = max(zs, key=lambda q: abs(zs[q]) if math.isfinite(zs[q]) else math.inf)
    return Check(
        name,
        abs(zs[worst]),
        0.0,
        3.0,
        kind="at-most",
        required=False,
        note=", ".join(f"{OLD_STEP_QUANTITIES[q]} {z:+.1f}{unit}" for q, z in zs.items()),
    )


def against_old_step(
    variants: dict, fast: bool, min_seeds: int = MIN_SEEDS
) -> tuple[list[dict], list[Check]]:
    """Each shortcut of :data:`SHORTCUT_CHECKS` on each of its bases (and the ablation base)
    against the base run of the old step, in the spread σ (std) of that scene's seed
    ensemble of the old step: one row and one check (the largest |Δ|/σ of
    :data:`OLD_STEP_QUANTITIES` within 3σ) per shortcut and base; an open check while the
    ensemble has fewer than ``min_seeds`` seeds."""
    rows: list[dict] = []
    checks: list[Check] = []
    groups = ensembles()
    for switch, bases in SHORTCUT_CHECKS.items():
        for base_scene in (ABLATION_BASE, *bases):
            r = variants.get((switch, tuple(base_scene)))
            label = _label({"switch": switch, "adhesion": base_scene[1]})
            group = groups.get((*base_scene, "jkr"), [])
            old = next((g for g in group if g.seed == 1), None) or _base_run(base_scene)
            if r is None or old is None or len(group) < min_seeds:
                checks.append(
                    Check(
                        f"{label} against the old step: run and {min_seeds} seeds committed",
                        0.0,
                        1.0,
                        0.0,
                        kind="absolute",
                        required=False,
                        note=f"{len(group)} seeds; run {'missing' if r is None else r.name}",
                    )
                )
                continue
            sd = spread(seed_table(group, fast=True)).set_index("quantity")["std"]
            new_row = seed_table([r], fast=True).iloc[0]
            old_row = seed_table([old], fast=True).iloc[0]
            row: dict = {"switch": switch, "adhesion": base_scene[1], "seeds": len(group)}
            for q in OLD_STEP_QUANTITIES:
                sigma = float(sd[q])
                row[q] = float(new_row[q])
                row[f"{q}_old"] = float(old_row[q])
                row[f"{q}_sigma"] = sigma
                row[f"{q}_sigmas"] = _in_sigmas(row[q] - row[f"{q}_old"], sigma)
            rows.append(row)
            zs = {q: row[f"{q}_sigmas"] for q in OLD_STEP_QUANTITIES}
            checks.append(
                _within_three(
                    f"{label} against the old step: Γ/Γ0, κ(t = 5–20), sticking within 3σ of "
                    f"its {len(group)} seeds",
                    zs,
                    "σ",
                )
            )
    return rows, checks


def _shortcut_ensembles() -> dict[tuple[str, tuple[float, float]], list[ReferenceRun]]:
    """The committed ablation runs of every seed, by (switch, (St_k, Ad))."""
    out: dict[tuple[str, tuple[float, float]], list[ReferenceRun]] = {}
    for r in paper_runs(contacts=("jkr",), seeds=None, ablations=True):
        out.setdefault((r.ablation, (r.stokes, r.adhesion)), []).append(r)
    return {k: sorted(v, key=lambda r: r.seed) for k, v in out.items()}


def seeds_against_old_step(
    fast: bool,
    min_seeds: int = MIN_SEEDS,
    shortcut_runs: dict[tuple[str, tuple[float, float]], list[ReferenceRun]] | None = None,
) -> tuple[list[dict], list[Check]]:
    """Each shortcut of :data:`SHORTCUT_SEEDS` on its bases: the mean of its seeds against the
    mean of the old step's seeds of the same scene, for every quantity of
    :data:`OLD_STEP_QUANTITIES`, in the standard error of the difference
    √(s_new²/n_new + s_old²/n_old) (sample std s, n seeds); one row and one check (the largest
    |Δ|/SE within 3) per shortcut and base, open while either side has fewer than ``min_seeds``
    seeds. ``shortcut_runs`` defaults to the committed ablation runs of every seed."""
    runs = _shortcut_ensembles() if shortcut_runs is None else shortcut_runs
    groups = ensembles()
    rows: list[dict] = []
    checks: list[Check] = []
    for switch, bases in SHORTCUT_SEEDS.items():
        for base_scene in bases:
            new = runs.get((switch, tuple(base_scene)), [])
            old = groups.get((*base_scene, "jkr"), [])
            label = _label({"switch": switch, "adhesion": base_scene[1]})
            name = f"{label}: mean of its seeds against the old step's seeds"
            if len(new) < min_seeds or len(old) < min_seeds:
                checks.append(
                    Check(
                        f"{name}, {min_seeds} seeds each committed",
                        0.0,
                        1.0,
                        0.0,
                        kind="absolute",
                        required=False,
                        note=f"{len(new)} seeds of the shortcut, {len(old)} of the old step",
                    )
                )
                continue
            new_stats = spread(seed_table(new, fast=True)).set_index("quantity")
            old_stats = spread(seed_table(old, fast=True)).set_index("quantity")
            row: dict = {
                "switch": switch,
                "adhesion": base_scene[1],
                "seeds": len(new),
                "seeds_old": len(old),
            }
            for q in OLD_STEP_QUANTITIES:
                m_new, s_new = (float(new_stats.loc[q, c]) for c in ("mean", "std"))
                m_old, s_old = (float(old_stats.loc[q, c]) for c in ("mean", "std"))
                se = math.sqrt(s_new**2 / len(new) + s_old**2 / len(old))
                row[q] = m_new
                row[f"{q}_old"] = m_old
                row[f"{q}_se"] = se
                row[f"{q}_ses"] = _in_sigmas(m_new - m_old, se)
            rows.append(row)
            zs = {q: row[f"{q}_ses"] for q in OLD_STEP_QUANTITIES}
            checks.append(
                _within_three(
                    f"{name} ({len(new)} and {len(old)}): Γ/Γ0, κ(t = 5–20), sticking within "
                    "3 standard errors",
                    zs,
                    " SE",
                )
            )
    return rows, checks


def run(settings: Settings = Settings()) -> CaseResult:
    base, noise = _base_and_noise(settings.fast)
    variants = {
        (r.ablation, (r.stokes, r.adhesion)): r
        for r in paper_runs(contacts=("jkr", "hit-and-stick"), ablations=True)
    }
    wanted = [(switch, ABLATION_BASE) for switch in ABLATIONS]
    wanted += [(switch, b) for switch, bases in SHORTCUT_CHECKS.items() for b in bases]
    checks: list[Check] = []
    rows: list[dict] = []
    noises: dict[tuple[float, float], pd.Series] = {}
    if base is not None:
        ensemble_row = seed_table([base], fast=settings.fast).iloc[0]
        for switch, base_scene in wanted:
            r = variants.get((switch, tuple(base_scene)))
            this_base = base if tuple(base_scene) == tuple(ABLATION_BASE) else None
            this_base = this_base or _base_run(base_scene)
            if switch in ABLATION_REFERENCE:
                this_base = variants.get((ABLATION_REFERENCE[switch], tuple(base_scene)))
            if r is None or this_base is None:
                continue
            base_row = seed_table([this_base], fast=settings.fast).iloc[0]
            sigma, source = _noise_for(
                tuple(base_scene), noise, ensemble_row, base_row, noises, settings.fast
            )
            row = compare(r, base_row, this_base.wall_time, sigma, settings.fast)
            rows.append({**row, "sigma_from": source})
    frame = pd.DataFrame(rows)
    for row in rows:
        kind = "shortcut" if row["switch"] in SHORTCUTS else "physics term"
        for q in ("gamma_over_gamma0", "kappa_m0_t20"):
            z = row[f"{q}_sigmas"]
            checks.append(
                Check(
                    f"{QUANTITIES[q]} with {_label(row)} within "
                    f"{settings.sigmas:g}σ of {_against(row)} ({kind})",
                    abs(z),
                    0.0,
                    settings.sigmas,
                    kind="at-most",
                    required=False,
                    note=f"change {row[f'{q}_change']:+.1%}; " + _verdict(kind, abs(z), settings),
                )
            )
    done = {(r["switch"], r["adhesion"]) for r in rows}
    for switch, base_scene in wanted:
        if (switch, base_scene[1]) not in done:
            label = switch.replace("_", " ")
            if tuple(base_scene) != tuple(ABLATION_BASE):
                label += f" at Ad = {base_scene[1]:g}"
            checks.append(
                Check(
                    f"ablation run committed: {label}",
                    0.0,
                    1.0,
                    0.0,
                    kind="absolute",
                    required=False,
                    note=f"python -m validation refresh {_refresh_name(switch, base_scene)}",
                )
            )
    checks.append(
        Check(
            "seed spread σ of Γ/Γ0 known for the base scene (≥ 2 seeds)",
            float(np.isfinite(noise.get("gamma_over_gamma0", math.nan))),
            1.0,
            0.0,
            kind="absolute",
            note="the error bar every ablation difference is measured in",
        )
    )
    old_rows, old_checks = against_old_step(variants, settings.fast)
    checks += old_checks
    seed_rows, seed_checks = seeds_against_old_step(settings.fast)
    checks += seed_checks
    fig, (ax,) = new_figure(width=6.0)
    if rows:
        qs = list(QUANTITIES)
        width = 0.8 / len(qs)
        x = np.arange(len(rows))
        for k, q in enumerate(qs):
            ax.bar(x + k * width, [r[f"{q}_sigmas"] for r in rows], width, label=QUANTITIES[q])
        ax.axhspan(-settings.sigmas, settings.sigmas, color="0.9", zorder=0)
        ax.set_xticks(x + 0.4 - width / 2, [_label(r).replace(" ", "\n") for r in rows])
        ax.set_ylabel("change against the base run [seed σ]")
        ax.legend(fontsize=6)
    else:
        ax.text(0.5, 0.5, "no ablation run committed yet", ha="center", transform=ax.transAxes)
        ax.set_axis_off()
    text = (
        f"Base: {base.label if base else 'missing'}, wall time "
        f"{base.wall_time / 60.0 if base else math.nan:.0f} min. The grey band is "
        f"±{settings.sigmas:g} seed σ.\n\n"
    )
    text += markdown_table(frame) if rows else "No ablation run is committed yet.\n"
    old_frame = pd.DataFrame(old_rows)
    text += (
        "\n### The shortcuts against the old step, in the seed spread of each scene\n\n"
        "Each run against the old step's seed-1 run; σ is the std of the scene's own seeds of "
        "the old step.\n\n"
    )
    text += markdown_table(old_frame) if old_rows else "No scene has its seeds committed yet.\n"
    seed_frame = pd.DataFrame(seed_rows)
    text += (
        "\n### Shortcuts with seeds of their own against the old step's seeds\n\n"
        "The mean of the shortcut's seeds against the mean of the old step's; SE is the "
        "standard error of that difference, √(s_new²/n_new + s_old²/n_old).\n\n"
    )
    text += (
        markdown_table(seed_frame)
        if seed_rows
        else "No shortcut has its seeds committed yet (``validation.matrix.SHORTCUT_SEEDS``).\n"
    )
    tables = {
        "ablation": frame,
        "against_old_step": old_frame,
        "seeds_against_old_step": seed_frame,
    }
    return CaseResult("ablation", TITLE, checks, tables, {"ablation": fig}, text)
