"""Error against run time: what smolagg's milliseconds buy against the DNS-DEM's half hour.

For every reference run and every smolagg configuration (kernel × source of Θ, with or
without the head-on breakage law × truncation size N), the prediction's largest relative κ
error over 2 ≤ t ≤ 20 (Eq. 14 fit and κ from M0), the error of the agglomerated fraction at
t = 20, the error of the mean Γ/Γ0 over t = 1–20, and the run time of the prediction (kernel
matrix, solve and estimators), beside the DNS-DEM run's wall time.
"""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.predict import KERNELS, prediction_errors
from validation.reference import paper_runs

TITLE = "Error against run time: smolagg configurations against the DNS-DEM runs"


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
    best = frame.loc[frame.groupby("run")["err_kappa_fit"].idxmin()]
    checks = []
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
    runs_in = list(dict.fromkeys(frame["run"]))
    fig, axes = new_figure(ncols=len(runs_in), width=4.8)
    markers = {50: "o", 200: "s"}
    for ax, name in zip(axes, runs_in, strict=True):
        sub_run = frame[frame["run"] == name]
        for k, ((kname, src), sub) in enumerate(
            sub_run.groupby(["kernel", "theta_source"], sort=False)
        ):
            for n, s2 in sub.groupby("N"):
                ax.loglog(
                    s2["smolagg_s"],
                    100 * s2["err_kappa_fit"],
                    markers.get(n, "^"),
                    color=f"C{k}",
                    label=f"{kname}, {src}" if n == min(sub["N"]) else None,
                )
        wall = float(sub_run["dnsdem_s"].iloc[0])
        ax.axvline(wall, color="k", ls=":", lw=1.5, label=f"DNS-DEM wall time {wall / 60:.0f} min")
        ax.axhline(10.0, color="0.6", lw=0.8, label="10 % goal")
        ax.set_xlim(0.05, 3 * wall)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("run time [s] (o: N = 50, □: N = 200)")
        ax.set_ylabel("max κ error, 2 ≤ t ≤ 20 [%]")
        ax.legend(fontsize=6)
    text = (
        f"Slowest smolagg prediction against the fastest DNS-DEM run: {speed:.3g}× faster.\n\n"
        + markdown_table(frame)
    )
    return CaseResult(
        "error_vs_runtime",
        TITLE,
        checks,
        {"error_vs_runtime": frame},
        {"error_vs_runtime": fig},
        text,
    )
