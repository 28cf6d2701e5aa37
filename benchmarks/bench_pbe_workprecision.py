"""Work–precision of the population-balance solvers: error against wall time.

For the kernels with exact solutions from a monodisperse start — constant (K = 1, τ = K n0 t =
20), additive (b (i + j), τ = 1) and product (b i j, τ = 0.7, before gelation) — each solver
runs over its accuracy knob: the tolerance for the discrete (``solve_pbe``, N = 1000) and the
low-rank (``solve_fast``, N = 1000) solvers, the cell ratio for the sectional schemes
(``solve_sectional`` on hybrid grids: sizes 1…16 exact, then geometric). The error is the
relative L2 error of the mass per bin at τ, on bins of ~10 per decade whose edges fall between
integers, against the exact solution (seed Eq. 11). The sectional schemes approximate the
continuous limit: where a cell holds only a few integer sizes their bins also carry an
aliasing error of up to ~1 % that finer cells do not remove monotonically.

Then the continuous Golovin problem (additive kernel, exponential start, τ = b N0 X0 t = 5,
mean mass ×150): the relative L2 error of dM/d ln R on 20 bins per decade of radius for the
three-moment, cell-average and fixed-pivot schemes (best wall time of 3 runs), against the
goal 1e-3 in 1 s.

Writes the table to ``output/bench_pbe_workprecision.csv`` and the diagrams to
``output/bench_pbe_workprecision.png``. Times on a shared machine vary by ±20–50 %.
"""

from __future__ import annotations

import csv
import itertools
import time
import warnings
from pathlib import Path

import numpy as np

from smolagg.pbe.analytic import (
    additive_kernel_solution,
    constant_kernel_solution,
    golovin_solution,
    product_kernel_solution,
)
from smolagg.pbe.discrete import solve_pbe
from smolagg.pbe.grids import geometric_grid, hybrid_grid, integrate_density
from smolagg.pbe.lowrank import solve_fast
from smolagg.pbe.result import GelationWarning
from smolagg.pbe.sectional import solve_sectional

OUT = Path("output")
N = 1000
PROBLEMS = {
    # name: (kernel on sizes, τ, exact n(A, τ))
    "constant": (lambda i, j: np.ones(np.broadcast(i, j).shape), 20.0, constant_kernel_solution),
    "additive": (lambda i, j: i + j, 1.0, additive_kernel_solution),
    "product": (lambda i, j: i * j, 0.7, product_kernel_solution),
}
TOLERANCES = (1e-4, 1e-6, 1e-8, 1e-10)
RATIOS = (2 ** (1 / 2), 2 ** (1 / 4), 2 ** (1 / 8), 2 ** (1 / 16))


def _bins(n_max: int) -> np.ndarray:
    """Edges between integers, ~10 per decade (every integer below 10)."""
    ints = np.unique(np.round(np.geomspace(1, n_max, 10 * int(np.log10(n_max)) + 1)))
    return np.r_[ints - 0.5, ints[-1] + 0.5]


def _exact_bin_mass(exact, tau: float, bins: np.ndarray) -> np.ndarray:
    a = np.arange(1.0, bins[-1])
    mass = a * exact(a, tau)
    return np.array([mass[(a > lo) & (a < hi)].sum() for lo, hi in itertools.pairwise(bins)])


def _rel_l2(got: np.ndarray, ref: np.ndarray) -> float:
    return float(np.sqrt(np.sum((got - ref) ** 2) / np.sum(ref**2)))


def _timed(fn):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GelationWarning)
        t0 = time.perf_counter()
        res = fn()
    return time.perf_counter() - t0, res


def work_precision() -> list[dict]:
    rows: list[dict] = []
    bins = _bins(N)
    a = np.arange(1.0, N + 1)
    for name, (kernel, tau, exact) in PROBLEMS.items():
        ref = _exact_bin_mass(exact, tau, bins)
        t = [0.0, tau]
        kmat = kernel(a[:, None], a[None, :]).astype(float)
        for rtol in TOLERANCES:
            wall, res = _timed(
                lambda rtol=rtol, k=kmat, t=t: solve_pbe(k, 1.0, t, rtol=rtol, atol=rtol * 1e-6)
            )
            rows.append(_row(name, "discrete cvode", f"rtol {rtol:g}", wall, res, bins, ref))
            for integ in ("cvode", "dop853"):
                wall, res = _timed(
                    lambda rtol=rtol, integ=integ, kernel=kernel, t=t: solve_fast(
                        kernel, N, 1.0, t, integrator=integ, rtol=rtol, atol=max(rtol * 1e-6, 1e-14)
                    )
                )
                rows.append(_row(name, f"low-rank {integ}", f"rtol {rtol:g}", wall, res, bins, ref))
        for scheme in ("three-moment", "cell-average", "fixed-pivot"):
            for ratio in RATIOS:
                x = hybrid_grid(N, ratio=ratio, discrete_up_to=16)
                wall, res = _timed(
                    lambda x=x, scheme=scheme, kernel=kernel, t=t: solve_sectional(
                        kernel, x, t, n0=1.0, scheme=scheme, rtol=1e-8, atol=1e-14
                    )
                )
                label = f"ratio 2^(1/{round(np.log(2) / np.log(ratio))}), M = {x.size}"
                rows.append(_row(name, f"sectional {scheme}", label, wall, res, bins, ref))
    return rows


def _row(problem, solver, knob, wall, res, bins, ref) -> dict:
    got = res.bin_mass(bins)[-1]
    return {
        "problem": problem,
        "solver": solver,
        "setting": knob,
        "wall_s": wall,
        "rel_l2_error": _rel_l2(got, ref),
        "nfev": res.nfev,
    }


#: Golovin runs: (scheme, numbers of cells); best wall time of REPEAT runs
GOLOVIN_RUNS = (
    ("three-moment", (100, 150, 200, 300)),
    ("cell-average", (150, 300, 600)),
    ("fixed-pivot", (150, 300)),
)
REPEAT = 3


def _best_of(repeat: int, fn):
    best, res = _timed(fn)
    for _ in range(repeat - 1):
        best = min(best, _timed(fn)[0])
    return best, res


def golovin() -> list[dict]:
    tau = 5.0
    bins = np.geomspace(1e-3, 1e7, 68)  # 20 per decade of radius
    exact = integrate_density(lambda v: golovin_solution(v, tau), bins, power=1)
    exact /= np.diff(np.log(bins)) / 3.0
    hold = exact > 1e-6 * exact.max()
    rows = []
    for scheme, sizes in GOLOVIN_RUNS:
        # compile the kernels outside the timings (40 cells lose 2 % past the grid: no matter)
        _timed(lambda scheme=scheme: solve_sectional(
            lambda u, v: u + v, geometric_grid(1e7, 40, 1e-3), [0, tau], n0=None,
            density=lambda v: np.exp(-v), scheme=scheme,
        ))  # fmt: skip
        for m in sizes:
            x = geometric_grid(1e7, m, x_min=1e-3)
            wall, res = _best_of(
                REPEAT,
                lambda x=x, scheme=scheme: solve_sectional(
                    lambda u, v: u + v, x, [0.0, tau], density=lambda v: np.exp(-v),
                    scheme=scheme, rtol=1e-5, atol=1e-9,
                ),
            )  # fmt: skip
            got = res.mass_per_log_radius(bins)[-1]
            err = _rel_l2(got[hold], exact[hold])
            rows.append({"problem": "golovin", "solver": f"sectional {scheme}",
                         "setting": f"M = {m}", "wall_s": wall, "rel_l2_error": err,
                         "nfev": res.nfev})  # fmt: skip
    return rows


def golovin_summary(rows: list[dict]) -> str:
    """One line: the fastest Golovin run within the goal's error, else the most accurate."""
    gol = [r for r in rows if r["problem"] == "golovin"]
    good = [r for r in gol if r["rel_l2_error"] <= 1e-3]
    best = (
        min(good, key=lambda r: r["wall_s"]) if good else min(gol, key=lambda r: r["rel_l2_error"])
    )
    met = best["rel_l2_error"] <= 1e-3 and best["wall_s"] <= 1.0
    return (
        f"Golovin goal (1e-3 in 1 s): {best['solver']} {best['rel_l2_error']:.2e} in "
        f"{best['wall_s']:.2f} s ({best['setting']}); goal " + ("met" if met else "NOT met")
    )


def _plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    problems = list(dict.fromkeys(r["problem"] for r in rows))
    solvers = list(dict.fromkeys(r["solver"] for r in rows))
    colors = {name: f"C{k}" for k, name in enumerate(solvers)}  # one colour per solver
    fig, axes = plt.subplots(1, len(problems), figsize=(4.2 * len(problems), 4.2))
    for ax, prob in zip(np.atleast_1d(axes), problems, strict=True):
        sub = [r for r in rows if r["problem"] == prob]
        for solver in dict.fromkeys(r["solver"] for r in sub):
            pts = sorted((r["wall_s"], r["rel_l2_error"]) for r in sub if r["solver"] == solver)
            ax.loglog([p[0] for p in pts], [p[1] for p in pts], "o-", color=colors[solver], ms=4)
        if prob == "golovin":
            ax.plot([1.0], [1e-3], "k*", ms=12)
            ax.annotate("goal", (1.0, 1e-3), textcoords="offset points", xytext=(6, -4))
        ax.set_title(prob)
        ax.set_xlabel("wall time [s]")
        ax.grid(True, which="both", alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("relative L2 error of the mass per bin")
    handles = [plt.Line2D([], [], color=colors[s], marker="o", label=s) for s in solvers]
    fig.legend(handles=handles, loc="lower center", ncol=len(solvers), fontsize=8)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    rows = work_precision() + golovin()
    print(
        f"{'problem':<9} {'solver':<24} {'setting':<26} {'wall s':>8} {'rel L2 err':>11} {'rhs':>6}"
    )
    for r in rows:
        print(
            f"{r['problem']:<9} {r['solver']:<24} {r['setting']:<26} {r['wall_s']:8.3f} "
            f"{r['rel_l2_error']:11.2e} {r['nfev']:>6}"
        )
    print(golovin_summary(rows))
    OUT.mkdir(exist_ok=True)
    with open(OUT / "bench_pbe_workprecision.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    _plot(rows, OUT / "bench_pbe_workprecision.png")
    print(f"table: {OUT}/bench_pbe_workprecision.csv, diagrams: {OUT}/bench_pbe_workprecision.png")


if __name__ == "__main__":
    main()
