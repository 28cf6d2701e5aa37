"""Smoluchowski solvers: error against run time (`docs/pbe.md`).

Tables printed, all measured in this run:

1. work-precision: max |n − n_ref|/n0 against wall time per solver over a tolerance sweep,
   for the constant kernel (N = 50 and 1000, against the exact solution) and for the paper
   scene (ZWW kernel with gyration radii, St_k = 5.8, Ad = 64, N = 50, t ≤ 20 T0 = 2 ms,
   against a tight LSODA reference);
2. speed of ``cvode`` (analytic Jacobian) against scipy BDF with its finite-difference
   Jacobian (``bdf-fd``, the same right-hand side) at N = 50, 500, 2000 on the paper kernel;
3. the fast low-rank FFT solver at N = 2¹⁴, 2¹⁷, 2²⁰ (constant kernel, τ = K n0 t = 1000,
   against the exact solution);
4. the stiff case: the paper's kernel at N = 1000 through gelation (t ≤ 200 T0);
5. the fast solver through gelation at N = 10⁴ and 10⁵ (gyration-radius kernel of rank 4),
   with BDF order ≤ 3 (its default) against ≤ 5 in the same run;
6. FFT plans at N = 2²⁰: the constant-kernel run with FFTW_ESTIMATE plans (no wisdom) against
   measured plans from the wisdom cache (:mod:`smolagg.fftplan`), the time per transform of
   both, and the one-off cost of measuring when the cache is cold.

Goals (`docs/benchmarks.md`): ≥ 10× over bdf-fd at N = 500; paper scene < 5 ms; stiff
N = 1000 < 1 s; N = 2²⁰ < 174 s. Set ``OPENBLAS_NUM_THREADS=1`` for the timings
(oversubscription on a shared 2-core machine slows LAPACK calls by up to 10×);
``SMOLAGG_BENCH_QUICK=1`` skips N = 2²⁰.
"""

from __future__ import annotations

import os
import time
import warnings

import numpy as np

from smolagg.fftplan import RealConvolutionPlan, default_wisdom_path
from smolagg.fractal import gyration_radius
from smolagg.pbe import METHODS, GelationWarning, constant_kernel_solution, solve_pbe
from smolagg.pbe.lowrank import low_rank_kernel, solve_fast

TOLERANCES = (1e-4, 1e-6, 1e-8, 1e-10)


def _best(fn, repeat: int) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _paper_kernel():
    from smolagg.kernels import ZWWKernel
    from smolagg.params import Scene

    scene = Scene.paper(St_k=5.8, Ad=64)
    return ZWWKernel.for_scene(scene), scene.number_density


def _work_precision(
    title: str,
    kernel: np.ndarray,
    n0: float,
    t: np.ndarray,
    exact,
    methods,
    tols=TOLERANCES,
    repeat: int = 1,
) -> None:
    print(f"\n{title}")
    print(f"  {'method':<13}" + "".join(f"  rtol={r:<8.0e}" for r in tols))
    print(f"  {'':<13}" + "".join(f"  {'err':>7} {'ms':>6}" for _ in tols))
    for m in methods:
        row = f"  {m:<13}"
        for rt in tols:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", GelationWarning)
                wall, res = _best(
                    lambda rt=rt, m=m: solve_pbe(kernel, n0, t, method=m, rtol=rt, atol=rt * 1e-4),
                    repeat,
                )
            err = float(np.max(np.abs(res.n - exact))) / n0
            row += f"  {err:7.1e} {wall * 1e3:6.1f}"
        print(row)


def work_precision_tables() -> None:
    for n in (50, 1000):
        t = np.array([0.0, 1.0, 3.0]) if n == 50 else np.array([0.0, 1.0, 3.0, 10.0])
        k = np.ones((n, n))
        exact = constant_kernel_solution(np.arange(1, n + 1), t[:, None])
        methods = sorted(METHODS) if n == 50 else ["cvode", "cvode-krylov", "bdf", "lsoda", "radau"]
        tols = TOLERANCES if n == 50 else TOLERANCES[:3]
        _work_precision(
            f"1. constant kernel K = 1, n0 = 1, N = {n}, τ = {t[1:].tolist()}: max|n − exact|/n0 "
            "and wall ms (best of 3)"
            if n == 50
            else f"1. constant kernel K = 1, n0 = 1, N = {n}, τ = {t[1:].tolist()} (one run each)",
            k,
            1.0,
            t,
            exact,
            methods,
            tols,
            repeat=3 if n == 50 else 1,
        )
    kern, n0 = _paper_kernel()
    k50 = kern.matrix(50)
    t = np.linspace(0.0, 2e-3, 21)  # 0 … 20 T0
    ref = solve_pbe(k50, n0, t, method="lsoda", rtol=1e-12, atol=1e-18)
    _work_precision(
        "1. paper scene (ZWW, St_k = 5.8, Ad = 64, N = 50, t = 0..20 T0 every T0, drop): "
        "error vs LSODA rtol 1e-12; wall ms best of 5",
        k50,
        n0,
        t,
        ref.n,
        sorted(METHODS),
        repeat=5,
    )
    wall, res = _best(lambda: solve_pbe(k50, n0, t), 7)
    print(
        f"  default solve_pbe (cvode, rtol 1e-8): {wall * 1e3:.2f} ms (goal < 5 ms), "
        f"{res.nfev} rhs, {res.njev} Jacobians, "
        f"loss past N at 20 T0 = {res.truncation_loss[-1]:.2%}"
    )


def speed_ratio_table() -> None:
    kern, n0 = _paper_kernel()
    t = np.linspace(0.0, 2e-3, 11)
    print(
        "\n2. cvode + analytic Jacobian vs scipy BDF + finite-difference Jacobian (same rhs), "
        "paper kernel, t = 0..20 T0, rtol 1e-6, atol 1e-12"
    )
    print(
        f"  {'N':>6} {'cvode ms':>10} {'bdf-fd ms':>10} {'ratio':>7} {'rhs cv/fd':>12} "
        f"{'max|diff|/n0':>13}  (goal ≥ 10x at N = 500)"
    )
    for n in (50, 500, 2000):
        k = kern.matrix(n)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", GelationWarning)
            tc, rc = _best(
                lambda k=k: solve_pbe(k, n0, t, rtol=1e-6, atol=1e-12), 3 if n < 2000 else 1
            )
            tf, rf = _best(
                lambda k=k: solve_pbe(k, n0, t, method="bdf-fd", rtol=1e-6, atol=1e-12), 1
            )
        diff = float(np.max(np.abs(rc.n - rf.n))) / n0
        print(
            f"  {n:>6} {tc * 1e3:10.1f} {tf * 1e3:10.1f} {tf / tc:6.1f}x "
            f"{rc.nfev:>5}/{rf.nfev:<6} {diff:13.1e}"
        )


def fast_table() -> None:
    quick = os.environ.get("SMOLAGG_BENCH_QUICK", "") not in ("", "0")
    tau = 1000.0
    t = np.array([0.0, 10.0, 100.0, tau])
    print(
        f"\n3. fast low-rank FFT solver, constant kernel (rank 1), τ = 0..{tau:g}, vs exact "
        "(FFT threads as listed; literature anchor: 2^20 in 174 s on 32 threads, explicit)"
    )
    print(
        f"  {'N':>9} {'integrator':<11} {'thr':>3} {'wall s':>8} {'setup s':>8} {'rhs':>6} "
        f"{'FFTs':>7} {'max rel err (n>1e-8)':>21} {'max|err|/n0':>12}"
    )
    sizes = (2**14, 2**17) if quick else (2**14, 2**17, 2**20)
    for n in sizes:
        # cvode (stiff-safe, lower-triangular preconditioner) is slow on this non-stiff kernel;
        # both cores only at 2^20, where the FFTs are long enough to share
        runs = [("dop853", 1), ("cvode", 1)] if n <= 2**14 else [("dop853", 1)]
        if n == 2**20:
            runs.append(("dop853", 2))
        for integ, threads in runs:
            res = solve_fast(
                lambda i, j: np.ones(np.broadcast(i, j).shape),
                n,
                1.0,
                t,
                integrator=integ,
                threads=threads,
                rtol=1e-8,
                atol=1e-14,  # above the FFT round-off floor (1e-16 forced 10x more steps)
            )
            exact = constant_kernel_solution(np.arange(1, n + 1), t[:, None])
            m = exact > 1e-8
            rel = float(np.max(np.abs(res.n[m] / exact[m] - 1.0)))
            ab = float(np.max(np.abs(res.n - exact)))
            print(
                f"  {n:>9} {integ:<11} {threads:>3} {res.wall_time:8.2f} {res.setup_time:8.2f} "
                f"{res.nfev:>6} {res.nfft:>7} {rel:21.1e} {ab:12.1e}"
            )
    if quick:
        print("  (N = 2^20 skipped: SMOLAGG_BENCH_QUICK)")


def stiff_table() -> None:
    kern, n0 = _paper_kernel()
    n = 1000
    k = kern.matrix(n)
    t = np.linspace(0.0, 2e-2, 51)  # 0 … 200 T0: the 1 % loss comes at ≈ 80 T0
    # the ZWW kernel has a kink along i = j (|St_i − St_j| terms): low rank is approximate
    lr = low_rank_kernel(kern, n, tol=1e-4)
    print(
        f"\n4. stiff: paper kernel (gyration radii, homogeneity ≈ 1.8), N = {n}, t = 0..200 T0, "
        "rtol 1e-6, atol 1e-12 (goal < 1 s; env notes: naive LSODA > 18 min, CVODE with a "
        "Python Jacobian 30 s)"
    )
    print(
        f"  {'solver':<22} {'wall s':>8} {'rhs':>7} {'jac':>5} {'1 % loss at T0':>15} "
        f"{'loss at 200 T0':>14} {'M2 growth':>10}"
    )
    rows = [
        ("cvode (default)", lambda: solve_pbe(k, n0, t, rtol=1e-6, atol=1e-12)),
        ("cvode-krylov", lambda: solve_pbe(k, n0, t, method="cvode-krylov", rtol=1e-6, atol=1e-12)),
        ("bdf (analytic J)", lambda: solve_pbe(k, n0, t, method="bdf", rtol=1e-6, atol=1e-12)),
        (f"fast, rank {lr.rank} (cvode)", lambda: solve_fast(lr, n, n0, t, rtol=1e-6, atol=1e-12)),
    ]
    for name, fn in rows:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", GelationWarning)
            wall, res = _best(fn, 1)
        lt = res.loss_time / 1e-4 if res.loss_time is not None else float("nan")
        njev = getattr(res, "njev", -1)
        m2 = res.moments[-1, 2] / res.moments[0, 2]
        print(
            f"  {name:<22} {wall:8.2f} {res.nfev:>7} {njev:>5} {lt:15.3f} "
            f"{res.truncation_loss[-1]:14.2%} {m2:10.3g}"
        )
    print(f"  (fast: low-rank ZWW kernel max rel error {lr.max_rel_error:.1%} on the diagonal)")


def _gyration_cubed(i: np.ndarray, j: np.ndarray) -> np.ndarray:
    # Saffman–Turner-like (R_g(i) + R_g(j))³ with the paper's R_g (seed Eq. 13), r_p = 1:
    # exactly rank 4, homogeneous of degree 3/D_f ≈ 1.8 for large sizes
    return 3.691e-9 * ((gyration_radius(i, 1.0) + gyration_radius(j, 1.0)) / 2.0) ** 3


def gelling_fast_table() -> None:
    quick = os.environ.get("SMOLAGG_BENCH_QUICK", "") not in ("", "0")
    n0 = 1.6126e11  # [1/m³]
    t = np.linspace(0.0, 5e-3, 6)  # the 1 % loss comes at ≈ 2.5e-3 s
    print(
        "\n5. fast solver through gelation: (R_g(i) + R_g(j))³ kernel (rank 4), t = 0..5 ms, "
        "rtol 1e-6, atol 1e-12, BDF order ≤ 3 (default) and ≤ 5"
    )
    print(
        f"  {'N':>7} {'order':>5} {'wall s':>8} {'rhs':>6} {'1 % loss ms':>12} "
        f"{'lost at 5 ms':>13} {'max|defect|':>12} {'min n/n_s':>10}"
    )
    runs = ((10_000, 3), (10_000, 5)) if quick else ((10_000, 3), (10_000, 5), (100_000, 3))
    for n, order in runs:  # order 5 at N = 10⁵ took > 15 min (steps of 1e-10 s)
        lr = low_rank_kernel(_gyration_cubed, n)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", GelationWarning)
            res = solve_fast(lr, n, n0, t, rtol=1e-6, atol=1e-12, max_order=order)
        lt = res.loss_time * 1e3 if res.loss_time is not None else float("nan")
        print(
            f"  {n:>7} {order:>5} {res.wall_time:8.1f} {res.nfev:>6} {lt:12.4f} "
            f"{res.truncation_loss[-1]:13.4%} {np.max(np.abs(res.mass_defect)):12.1e} "
            f"{res.min_concentration:10.1e}"
        )
    if quick:
        print("  (N = 10^5 skipped: SMOLAGG_BENCH_QUICK)")


def _transform_ms(plan: RealConvolutionPlan, repeat: int = 5) -> tuple[float, float]:
    w = np.random.default_rng(0).random((plan.rank, plan.n))
    spec = plan.forward(w)[0]
    fwd = _best(lambda: plan.forward(w), repeat)[0]
    inv = _best(lambda: plan.inverse(spec), repeat)[0]
    return fwd * 1e3, inv * 1e3


def fft_plan_table() -> None:
    quick = os.environ.get("SMOLAGG_BENCH_QUICK", "") not in ("", "0")
    n = 2**16 if quick else 2**20
    t = np.array([0.0, 10.0, 100.0, 1000.0])
    print(
        f"\n6. FFT plans, N = {n}, constant kernel, dop853, τ = 0..1000, 1 thread: ESTIMATE plans "
        f"(no wisdom) against measured plans (wisdom cache {default_wisdom_path()})"
    )
    t0 = time.perf_counter()
    measured = RealConvolutionPlan(n, 1, planner_effort="FFTW_MEASURE")
    plan_s = time.perf_counter() - t0
    estimated = RealConvolutionPlan(n, 1, planner_effort="FFTW_ESTIMATE")
    print(
        f"  planning FFTW_MEASURE: {plan_s:.2f} s "
        + ("(from the cache)" if plan_s < 0.5 else "(cold cache: measured and stored)")
    )
    print(
        f"  {'plans':<14} {'fwd ms':>7} {'inv ms':>7} {'wall s':>8} {'rhs':>6} {'max rel err':>12}"
    )
    walls = {}
    for effort, plan in (("FFTW_ESTIMATE", estimated), ("FFTW_MEASURE", measured)):
        fwd, inv = _transform_ms(plan)
        res = solve_fast(
            lambda i, j: np.ones(np.broadcast(i, j).shape),
            n,
            1.0,
            t,
            integrator="dop853",
            threads=1,
            rtol=1e-8,
            atol=1e-14,
            planner_effort=effort,
        )
        exact = constant_kernel_solution(np.arange(1, n + 1), t[:, None])
        m = exact > 1e-8
        rel = float(np.max(np.abs(res.n[m] / exact[m] - 1.0)))
        walls[effort] = res.wall_time
        print(
            f"  {effort:<14} {fwd:7.2f} {inv:7.2f} {res.wall_time:8.2f} {res.nfev:>6} {rel:12.1e}"
        )
    ratio = walls["FFTW_ESTIMATE"] / walls["FFTW_MEASURE"]
    print(f"  measured plans {ratio:.2f}x faster than ESTIMATE (goal at 2^20: <= 25 s)")


def main() -> None:
    work_precision_tables()
    speed_ratio_table()
    stiff_table()
    fast_table()
    gelling_fast_table()
    fft_plan_table()


if __name__ == "__main__":
    main()
