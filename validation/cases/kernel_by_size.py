"""The collision kernel by agglomerate sizes, Γ(i, j), measured in the DNS-DEM against smolagg's
ZWW kernel with gyration-radius collision spheres (Eqs. 13, 15).

Γ(i, j) over t ≥ t_from as :func:`validation.collision_rates.measured_kernel` measures it; where
it departs from the model, κ(t) departs too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from validation.calibration import calibration_runs
from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.collision_rates import measured_kernel
from validation.predict import KERNELS
from validation.reference import paper_runs, smolagg_scene

TITLE = "Γ(i, j) by agglomerate sizes: DNS-DEM against the ZWW gyration-radius kernel"


@dataclass(frozen=True)
class Settings:
    stokes: float | None = None  # None: every St_k
    max_size: int = 4
    t_from: float = 1.0
    min_collisions: int = 30
    tolerance: float = 0.10
    fast: bool = False


def run(settings: Settings = Settings()) -> CaseResult:
    runs = [r for r in paper_runs() if r.contact != "ghost" and settings.stokes in (None, r.stokes)]
    calibration = set(calibration_runs().values())
    frames, checks = [], []
    for r in runs:
        f = measured_kernel(r, settings.max_size, settings.t_from)
        where = f"St_k = {r.stokes:g}, Ad = {r.adhesion:g}"
        fitted = r.name in calibration
        own = "calibrated on this run" if fitted else "out of sample"
        scene = smolagg_scene(r)
        g0 = scene.saffman_turner_kernel
        for kname, col in (("a-priori", "zww"), ("calibrated", "calibrated")):
            g = KERNELS[kname].kernel(scene).matrix(settings.max_size) / g0
            f[col] = [g[i - 1, j - 1] for i, j in zip(f["i"], f["j"], strict=True)]
        f["zww_over_dns"] = f["zww"] / f["dns"]
        f["calibrated_over_dns"] = f["calibrated"] / f["dns"]
        f.insert(0, "run", r.label)
        f = f[f["collisions"] >= settings.min_collisions]
        frames.append(f)
        for row in f.itertuples():
            checks.append(
                Check(
                    f"Γ({row.i},{row.j})/Γ0 ZWW vs DNS-DEM, {where} ({row.collisions} collisions)",
                    row.zww,
                    row.dns,
                    settings.tolerance,
                    required=False,
                )
            )
            checks.append(
                Check(
                    f"Γ({row.i},{row.j})/Γ0 calibrated vs DNS-DEM, {where}",
                    row.calibrated,
                    row.dns,
                    0.15,
                    required=False,
                    note=own,
                )
            )
        w = f["collisions"].to_numpy()
        rms = float(np.sqrt(np.sum(w * np.log(f["calibrated_over_dns"]) ** 2) / np.sum(w)))
        checks.append(
            Check(
                f"calibrated Γ(i, j): collision-weighted rms log error, {where}",
                rms,
                0.0,
                0.10,
                kind="at-most",
                required=fitted,
                note=own,
            )
        )
    frame = pd.concat(frames, ignore_index=True)
    fig, (ax,) = new_figure(width=6.0)
    pairs = sorted({(int(i), int(j)) for i, j in zip(frame["i"], frame["j"], strict=True)})
    where = {p: n for n, p in enumerate(pairs)}
    for k, (name, sub) in enumerate(frame.groupby("run", sort=False)):
        x = np.array([where[(i, j)] for i, j in zip(sub["i"], sub["j"], strict=True)]) + 0.2 * k
        ax.semilogy(x, sub["dns"], "o", color=f"C{k}", label=f"DNS-DEM {name}")
        ax.semilogy(x, sub["zww"], "_", ms=14, mew=2, color=f"C{k}", label=f"ZWW {name}")
        ax.semilogy(x, sub["calibrated"], "x", color=f"C{k}", label=f"calibrated {name}")
    ax.set_xticks(np.arange(len(pairs)), [f"({i},{j})" for i, j in pairs], fontsize=7)
    ax.set_xlabel("(i, j)")
    ax.set_ylabel("Γ(i, j)/Γ0")
    ax.legend(fontsize=6)
    text = markdown_table(frame)
    return CaseResult(
        "kernel_by_size", TITLE, checks, {"kernel_by_size": frame}, {"gamma_ij": fig}, text
    )
