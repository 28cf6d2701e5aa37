"""A sweep's report: quantile and Sobol tables (CSV), plots of the output distributions and of
the sensitivity indices, and a Markdown summary, written next to the dataset."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from smolagg.io import write_table, write_text
from smolagg.sweep.analysis import output_quantiles, sobol_indices
from smolagg.sweep.spec import SweepSpec

#: Most panels in one figure; further outputs are in the tables only.
MAX_PANELS = 12


def write_report(spec: SweepSpec, results: pd.DataFrame, out: str | Path) -> dict[str, Path]:
    """Analyse ``results`` and write quantiles.csv, sobol.csv (Saltelli sweeps),
    distributions.png, sensitivity.png and summary.md into ``out``."""
    d = Path(out)
    columns = spec.outputs.columns + ["solver_error"] * spec.outputs.solver_error
    quantiles = output_quantiles(results, columns)
    paths = {"quantiles": write_table(quantiles, d / "quantiles.csv")}
    sobol = None
    complete = len(results) == spec.n_points
    if spec.method == "saltelli" and complete:
        sobol = sobol_indices(spec, results)
        paths["sobol"] = write_table(sobol, d / "sobol.csv")
    paths["plot_distributions"] = plot_distributions(
        results, spec.outputs.columns, d / "distributions.png"
    )
    if sobol is not None:
        paths["plot_sensitivity"] = plot_sensitivity(sobol, d / "sensitivity.png")
    text = summary_markdown(spec, results, quantiles, sobol, paths)
    paths["summary"] = write_text(text, d / "summary.md")
    return paths


def _grid(n: int):
    """A figure of n panels, made without pyplot (the user's backend is never touched)."""
    from matplotlib.figure import Figure

    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, axes.flat


def plot_distributions(results: pd.DataFrame, columns: list[str], path: Path) -> Path:
    """Histograms of the outputs over the points, with the median and the 5–95 % band."""
    columns = columns[:MAX_PANELS]
    ok = results[results["status"] == "ok"]
    fig, axes = _grid(len(columns))
    for ax, col in zip(axes, columns, strict=False):
        x = ok[col].to_numpy(dtype=float)
        x = x[np.isfinite(x)]
        if x.size:
            ax.hist(x, bins=min(40, max(5, int(np.sqrt(x.size)))), color="C0", alpha=0.75)
            q05, q50, q95 = np.quantile(x, (0.05, 0.5, 0.95))
            ax.axvline(q50, color="k", lw=1.2, label=f"median {q50:.3g}")
            ax.axvspan(q05, q95, color="C1", alpha=0.15, label="5–95 %", zorder=0)
            ax.legend(fontsize=7)
        ax.set_xlabel(col)
        ax.set_ylabel("points")
    fig.suptitle(f"Output distributions over {len(ok)} design points")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def plot_sensitivity(sobol: pd.DataFrame, path: Path) -> Path:
    """Bar chart of first-order and total Sobol indices with their confidence intervals."""
    outputs = list(dict.fromkeys(sobol["output"]))[:MAX_PANELS]
    fig, axes = _grid(len(outputs))
    for ax, name in zip(axes, outputs, strict=False):
        s = sobol[sobol["output"] == name]
        y = np.arange(len(s))
        note = str(s["note"].iloc[0]) if "note" in s else ""
        if note:
            ax.text(0.5, 0.5, f"no indices:\n{note}", ha="center", va="center",
                    transform=ax.transAxes, fontsize=8, color="0.3")  # fmt: skip
        ax.barh(y - 0.2, s["S1"], 0.4, xerr=s["S1_conf"], label="first order S_i", color="C0")
        ax.barh(y + 0.2, s["ST"], 0.4, xerr=s["ST_conf"], label="total S_Ti", color="C3")
        ax.set_yticks(y, [p.split(".", 1)[-1] for p in s["parameter"]], fontsize=8)
        ax.axvline(0, color="0.5", lw=0.6)
        ax.set_xlim(-0.1, 1.1)
        ax.set_title(name, fontsize=9)
        ax.invert_yaxis()
    axes[0].legend(fontsize=7, loc="lower right")
    fig.suptitle("Sobol sensitivity indices (bars: 95 % confidence)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def summary_markdown(
    spec: SweepSpec,
    results: pd.DataFrame,
    quantiles: pd.DataFrame,
    sobol: pd.DataFrame | None,
    paths: dict[str, Path],
) -> str:
    """The Markdown summary of a sweep."""
    failed = results[results["status"] != "ok"]
    lines = [
        f"# smolagg sweep `{spec.name}`",
        "",
        f"{len(results)} of {spec.n_points} design points ({spec.method} sample"
        + (f", n = {spec.n}, seed {spec.seed}" if spec.method != "grid" else "")
        + f"), {len(failed)} failed. Mean cost of a design call "
        f"{results['run_time'].mean() * 1e3:.1f} ms.",
        "",
        "## Inputs",
        "",
        "| parameter | distribution | min | median | max |",
        "|---|---|---|---|---|",
    ]
    for p in spec.parameters:
        x = results[p.name].to_numpy(dtype=float)
        if spec.method == "grid":
            desc = f"grid of {p.grid_values().size}"
        else:
            extra = {
                k: getattr(p, k)
                for k in ("range", "mean", "std", "median", "sigma", "mode")
                if getattr(p, k) is not None
            }
            desc = p.distribution + " " + ", ".join(f"{k} {v}" for k, v in extra.items())
        lines.append(
            f"| `{p.name}` | {desc} | {x.min():.4g} | {np.median(x):.4g} | {x.max():.4g} |"
        )
    lines += [
        "",
        "## Output quantiles",
        "",
        "| output | mean | std | 5 % | 25 % | median | 75 % | 95 % |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in quantiles.itertuples():
        if r.count:
            lines.append(
                f"| `{r.output}` | {r.mean:.4g} | {r.std:.3g} | {r.q05:.4g} | {r.q25:.4g} | "
                f"{r.q50:.4g} | {r.q75:.4g} | {r.q95:.4g} |"
            )
    if sobol is not None:
        lines += [
            "",
            "## Sobol sensitivity indices",
            "",
            "First order S_i (variance explained by the input alone) and total S_Ti "
            "(interactions included), ± the half-width of the 95 % bootstrap interval.",
            "",
            "| output | " + " | ".join(f"`{n}` S_i / S_Ti" for n in spec.names) + " |",
            "|---|" + "---|" * len(spec.names),
        ]
        for name, s in sobol.groupby("output", sort=False):
            note = str(s["note"].iloc[0]) if "note" in s else ""
            if note:
                lines.append(f"| `{name}` | no indices: {note} |" + " |" * (len(spec.names) - 1))
                continue
            cells = [
                f"{r.S1:.2f} ± {r.S1_conf:.2f} / {r.ST:.2f} ± {r.ST_conf:.2f}"
                for r in s.itertuples()
            ]
            lines.append(f"| `{name}` | " + " | ".join(cells) + " |")
    lines += _model_error_lines(results)
    if len(failed):
        lines += ["", "## Failed points", ""]
        for r in failed.head(10).itertuples():
            lines.append(f"- point {r.point_id}: {r.message}")
        if len(failed) > 10:
            lines.append(f"- … and {len(failed) - 10} more (see the dataset's `message`)")
    lines += ["", "## Files", ""]
    lines += [f"- {k}: `{Path(p).name}`" for k, p in paths.items()]
    lines += ["- points: `points/` (parquet dataset, one row per design point)"]
    lines += ["", "![output distributions](distributions.png)"]
    if sobol is not None:
        lines += ["", "![Sobol indices](sensitivity.png)"]
    return "\n".join(lines) + "\n"


def _model_error_lines(results: pd.DataFrame) -> list[str]:
    """Where the points stand against the validation (the rows' model-error columns)."""
    if "model_validity" not in results:
        return []
    ok = results[results["status"] == "ok"]
    validity = ok["model_validity"].value_counts()
    inside = ok[ok["model_validity"] == "validated"]
    lines = [
        "",
        "## Validated model error",
        "",
        f"{validity.get('validated', 0)} of {len(ok)} points lie in the region validated "
        f"against the DNS-DEM, {validity.get('extrapolated', 0)} are extrapolated, "
        f"{validity.get('none', 0)} have a given Θ (no model error).",
    ]
    if len(inside):
        lines.append(
            f"Inside: the κ error (Eq. 14 fit) of the nearest validated run is up to "
            f"{inside['model_error_kappa'].max():.0%}, that of the agglomerated fraction up to "
            f"{inside['model_error_agglomerated'].abs().max():.0%} (columns `model_error_*`)."
        )
    reasons = ok.loc[ok["model_validity"] == "extrapolated", "model_error_basis"]
    if len(reasons):
        first = reasons.str.split("; ").explode().str.split(" = ").str[0].value_counts()
        lines.append(
            "Extrapolated in: "
            + ", ".join(f"{name} ({count} points)" for name, count in first.items())
            + " (column `model_error_basis`)."
        )
    return lines
