"""Error against run time: what smolagg's milliseconds buy against the DNS-DEM's half hour.

For every reference run and every smolagg configuration (kernel × source of Θ, with or
without the head-on breakage law × truncation size N), the prediction's largest relative κ
error over 2 ≤ t ≤ 20 (Eq. 14 fit and κ from M0), the error of the agglomerated fraction at
t = 20, the error of the mean Γ/Γ0 over t = 1–20, and the run time of the prediction (kernel
matrix, solve and estimators), beside the DNS-DEM run's wall time, and the reference's own
error bar: the seed-to-seed spread of the same measures (:mod:`validation.ensemble`), drawn as
a band in the figure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pandas as pd
from matplotlib import colormaps

from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.ensemble import reference_spread
from validation.predict import KERNELS, prediction_errors
from validation.reference import paper_runs

TITLE = "Error against run time: smolagg configurations against the DNS-DEM runs"
#: The two models of the summary figure: (kernel, Θ source, label, marker).
SUMMARY_MODELS = (
    ("calibrated", "headon-gamma+breakage", "smolagg, default model", "o"),
    ("a-priori", "eq21-apriori", "smolagg, the paper's model", "^"),
)
COLORS = colormaps["tab20"]


@dataclass(frozen=True)
class Settings:
    sizes: tuple[int, ...] = (50, 200)
    sources: tuple[str, ...] = (
        "eq21-apriori",
        "eq21-measured",
        "headon-gamma",
        "headon-gamma+breakage",
        "eq16",
    )
    kernels: tuple[str, ...] = tuple(KERNELS)
    fast: bool = False


def run(settings: Settings = Settings()) -> CaseResult:
    rows = []
    sizes = settings.sizes[:1] if settings.fast else settings.sizes
    runs = [r for r in paper_runs() if r.contact != "ghost"]
    for r in runs:
        for kname in settings.kernels:
            for src in settings.sources:
                for n in sizes:
                    e = prediction_errors(r, kname, src, n)
                    rows.append(
                        {"run": r.label, "kernel": kname, "theta_source": src, "N": n}
                        | e
                        | {"dnsdem_s": r.wall_time}
                    )
    frame = pd.DataFrame(rows)
    noise = reference_spread()
    for key in ("kappa_fit", "kappa_m0", "agglomerated"):
        frame[f"seed_spread_{key}"] = noise.get(key, float("nan"))
    best = frame.loc[frame.groupby("run")["err_kappa_fit"].idxmin()]
    checks = []
    spread_note = (
        f"the DNS-DEM's seed spread ±{noise['kappa_fit']:.1%} ({noise['basis']})" if noise else ""
    )
    for row in best.itertuples():
        checks.append(
            Check(
                f"best κ-fit error over 2 ≤ t ≤ 20, {row.run} "
                f"({row.kernel}, {row.theta_source}, N = {row.N})",
                row.err_kappa_fit,
                0.0,
                0.10,
                kind="at-most",
                required=False,
                note=spread_note,
            )
        )
    speed = float((frame["dnsdem_s"] / frame["smolagg_s"]).min())
    checks.append(
        Check(
            "DNS-DEM wall time / slowest smolagg prediction ≥ 1000",
            1000.0 / speed,
            0.0,
            1.0,
            kind="at-most",
        )
    )
    fig = error_runtime_figure(frame, noise)
    summary = summary_figure(frame, noise)
    text = (
        f"Slowest smolagg prediction against the fastest DNS-DEM run: {speed:.3g}× faster.\n\n"
        + (
            f"The reference's own error bar ({noise['basis']}): seed-to-seed spread of κ "
            f"±{noise['kappa_fit']:.1%} (Eq. 14 fit) and ±{noise['kappa_m0']:.1%} (from M0), of "
            f"the agglomerated fraction at t = 20 ±{noise['agglomerated']:.1%}.\n\n"
            if noise
            else ""
        )
        + markdown_table(frame)
    )
    return CaseResult(
        "error_vs_runtime",
        TITLE,
        checks,
        {"error_vs_runtime": frame},
        {"error_vs_runtime": fig, "summary": summary},
        text,
    )


def _decade_below(value: float) -> float:
    # the power of ten at or below a positive value
    return 10.0 ** math.floor(math.log10(value))


def error_runtime_figure(frame: pd.DataFrame, noise: dict):
    """One log-log panel per run: smolagg's largest κ-fit error [%] against its run time [s],
    per configuration (marker o: N = 50, □: N = 200), the DNS-DEM's wall time (dotted), the
    10 % goal and the seed-spread band. The axes hold every point: the time axis starts at the
    decade below the fastest prediction, the error axis at the decade below the smallest
    error (errors under 0.01 % are drawn at 0.01 %)."""
    runs_in = list(dict.fromkeys(frame["run"]))
    ncols = min(len(runs_in), 4)
    nrows = -(-len(runs_in) // ncols)
    fig, axes = new_figure(ncols=ncols, width=4.2, height=3.4, nrows=nrows)
    for ax in axes[len(runs_in) :]:
        ax.set_visible(False)
    markers = {50: "o", 200: "s"}
    err = (100 * frame["err_kappa_fit"].abs()).clip(lower=0.01)
    t_low = _decade_below(float(frame["smolagg_s"].min()))
    e_low = min(1.0, _decade_below(float(err.min())))
    for ax, name in zip(axes, runs_in, strict=False):
        sub_run = frame[frame["run"] == name]
        for k, ((kname, src), sub) in enumerate(
            sub_run.groupby(["kernel", "theta_source"], sort=False)
        ):
            for n, s2 in sub.groupby("N"):
                ax.loglog(
                    s2["smolagg_s"],
                    err[s2.index],
                    markers.get(n, "^"),
                    color=COLORS(k % 20),
                    label=f"{kname}, {src}" if n == min(sub["N"]) else None,
                )
        wall = float(sub_run["dnsdem_s"].iloc[0])
        ax.axvline(wall, color="k", ls=":", lw=1.5, label="DNS-DEM wall time")
        ax.axhline(10.0, color="0.6", lw=0.8, label="10 % goal")
        if noise:
            ax.axhspan(
                e_low, 100 * noise["kappa_fit"], color="0.85", zorder=0, label="DNS-DEM seed spread"
            )
        top = max(20.0, 2.0 * float(err[sub_run.index].max()))
        ax.set_ylim(e_low, top)
        ax.set_xlim(t_low, 3 * wall)
        ax.set_title(f"{name} (DNS-DEM {wall / 60:.0f} min)", fontsize=9)
        ax.set_xlabel("run time [s] (o: N = 50, □: N = 200)")
        ax.set_ylabel("max κ error, 2 ≤ t ≤ 20 [%]")
    # one legend for all panels: the configurations are the same in each
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=4, fontsize=7)
    return fig


def summary_figure(frame: pd.DataFrame, noise: dict, sizes: int = 50):
    """One log-log plot of every run: the largest κ-fit error [%] of smolagg's default and
    paper models (N = ``sizes``) at their run time [s], and each DNS-DEM run at its wall time
    with its own error bar, the seed-to-seed spread of κ (drawn at 1 % without one). A grey
    line joins each run's default prediction to its DNS-DEM run."""
    fig, (ax,) = new_figure(ncols=1, width=7.0, height=4.6)
    d = frame[frame["N"] == sizes]
    err = (100 * d["err_kappa_fit"].abs()).clip(lower=0.01)
    spread = 100 * noise["kappa_fit"] if noise else 1.0
    walls = d.groupby("run", sort=False)["dnsdem_s"].first()
    for k, (kname, src, label, marker) in enumerate(SUMMARY_MODELS):
        sel = (d["kernel"] == kname) & (d["theta_source"] == src)
        ax.loglog(d.loc[sel, "smolagg_s"], err[sel], marker, color=COLORS(2 * k), label=label)
        if k == 0:
            for row in d[sel].itertuples():
                ax.plot([row.smolagg_s, row.dnsdem_s], [err[row.Index], spread], color="0.85",
                        lw=0.6, zorder=0)  # fmt: skip
    ax.loglog(walls.to_numpy(), [spread] * len(walls), "ks", label="DNS-DEM (its seed spread)")
    ax.axhline(10.0, color="0.6", lw=0.8, ls="--", label="10 % goal")
    ax.set_xlim(_decade_below(float(d["smolagg_s"].min())), 3 * float(walls.max()))
    ax.set_ylim(min(1.0, _decade_below(float(err.min()))), 2 * max(float(err.max()), spread))
    ax.set_xlabel("run time [s]")
    ax.set_ylabel("max κ error, 2 ≤ t ≤ 20 [%]")
    ax.set_title(
        f"{len(walls)} reference runs at 128³: smolagg (N = {sizes}) against DNS-DEM", fontsize=9
    )
    ax.legend(fontsize=8, loc="upper center")
    return fig
