"""Kernel matrix and lookup-table throughput (`docs/kernels.md`)."""

from __future__ import annotations

import time

import numpy as np

from smolagg.kernels import ZWWKernel
from smolagg.lookup import KernelTable
from smolagg.params import Scene


def best_of(fn, repeat: int = 5) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    k = ZWWKernel.for_scene(Scene.paper())
    k.matrix(8)  # compile
    t_c = best_of(lambda: k.matrix(1000))
    t_np = best_of(lambda: k.matrix(1000, compiled=False), repeat=3)
    print("ZWW kernel matrix 1000 x 1000 with gyration radii (goal < 0.1 s)")
    print(f"  compiled pair loop : {t_c * 1e3:8.1f} ms")
    print(f"  numpy (reference)  : {t_np * 1e3:8.1f} ms   ratio {t_np / t_c:5.1f}x")

    t0 = time.perf_counter()
    table = KernelTable.build(sizes=50)
    t_build = time.perf_counter() - t0
    e = table.interpolation_error
    print(
        f"KernelTable N = 50, {table.stokes.size} St_k x {table.re_lambda.size} Re_lambda: "
        f"built and checked in {t_build:.2f} s; interpolation error max "
        f"{e['max_relative']:.2%}, rms {e['rms_relative']:.3%}"
    )
    rng = np.random.default_rng(0)
    m = 10**6
    i, j = rng.integers(1, 51, m), rng.integers(1, 51, m)
    s = np.exp(rng.uniform(np.log(0.05), np.log(100.0), m))
    r = np.exp(rng.uniform(np.log(30.0), np.log(1000.0), m))
    table.ratio(i[:10], j[:10], s[:10], r[:10])
    t_l = best_of(lambda: table.ratio(i, j, s, r), repeat=3)
    t_ln = best_of(lambda: table.ratio(i, j, s, r, compiled=False), repeat=2)
    print("10^6 look-ups (i, j, St_k, Re_lambda) (goal < 0.5 s)")
    print(f"  compiled           : {t_l * 1e3:8.1f} ms")
    print(f"  numpy (reference)  : {t_ln * 1e3:8.1f} ms   ratio {t_ln / t_l:5.1f}x")


if __name__ == "__main__":
    main()
