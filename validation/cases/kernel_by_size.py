"""The collision kernel by agglomerate sizes, Γ(i, j), measured in the DNS-DEM against smolagg's
ZWW kernel with gyration-radius collision spheres (Eqs. 13, 15).

From the collision log (the sizes of the two agglomerates just before each collision) and
the size distribution (every unit time): Γ(i, j) = C_ij / ∫ V n_i n_j s_ij dt over t ≥ t_from,
with C_ij the collisions between sizes i and j, n_i = N_i/V linearly interpolated between the
snapshots, and s_ij = 1/2 for i = j (unordered pairs). This is the Γ(i, j) that Eq. (11)
needs; where it departs from the model, κ(t) departs too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from validation.case import CaseResult, Check, markdown_table, new_figure
from validation.predict import KERNELS
from validation.reference import BOX_LENGTH, ReferenceRun, paper_runs, smolagg_scene

TITLE = "Γ(i, j) by agglomerate sizes: DNS-DEM against the ZWW gyration-radius kernel"


@dataclass(frozen=True)
class Settings:
    stokes: float = 5.8
    max_size: int = 4
    t_from: float = 1.0
    min_collisions: int = 30
    tolerance: float = 0.10
    fast: bool = False


def measured_kernel(run: ReferenceRun, max_size: int, t_from: float) -> pd.DataFrame:
    """Γ(i, j)/Γ0 [-] and the collision count for 1 ≤ i ≤ j ≤ max_size."""
    times, x = run.distribution_matrix(max_size)
    counts = x * run.n_particles  # agglomerates of each size
    vol = BOX_LENGTH**3
    c = run.primary_collisions(t_from)
    lo = np.minimum(c["size_i"], c["size_j"]).to_numpy()
    hi = np.maximum(c["size_i"], c["size_j"]).to_numpy()
    keep = times >= t_from
    tt, nn = times[keep], counts[keep] / vol
    rows = []
    for i in range(1, max_size + 1):
        for j in range(i, max_size + 1):
            prod = nn[:, i - 1] * nn[:, j - 1] * (0.5 if i == j else 1.0)
            exposure = vol * np.trapezoid(prod, tt)
            n_c = int(np.sum((lo == i) & (hi == j)))
            g = n_c / exposure if exposure > 0 else np.nan
            rows.append({"i": i, "j": j, "collisions": n_c, "dns": g / run.gamma0})
    return pd.DataFrame(rows)


def run(settings: Settings = Settings()) -> CaseResult:
    runs = [r for r in paper_runs() if r.stokes == settings.stokes and r.contact != "ghost"]
    frames, checks = [], []
    for r in runs:
        f = measured_kernel(r, settings.max_size, settings.t_from)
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
                    f"Γ({row.i},{row.j})/Γ0 ZWW vs DNS-DEM, Ad = {r.adhesion:g} "
                    f"({row.collisions} collisions)",
                    row.zww,
                    row.dns,
                    settings.tolerance,
                    required=False,
                )
            )
            checks.append(
                Check(
                    f"Γ({row.i},{row.j})/Γ0 calibrated vs DNS-DEM, Ad = {r.adhesion:g}",
                    row.calibrated,
                    row.dns,
                    0.15,
                    required=False,
                    note="calibrated on this run" if r.adhesion >= 50 else "out of sample",
                )
            )
        w = f["collisions"].to_numpy()
        rms = float(np.sqrt(np.sum(w * np.log(f["calibrated_over_dns"]) ** 2) / np.sum(w)))
        checks.append(
            Check(
                f"calibrated Γ(i, j): collision-weighted rms log error, Ad = {r.adhesion:g}",
                rms,
                0.0,
                0.10,
                kind="at-most",
                required=r.adhesion >= 50,
                note="the calibration run" if r.adhesion >= 50 else "out of sample",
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
