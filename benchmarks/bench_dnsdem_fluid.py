"""dnsdem fluid step against its FFT floor (``make bench``).

For N = 64 and 128 and 1 and 2 threads, times in one run and with the same plans:

* **floor**: the 9 real 3-D FFTs a rotational-form step needs (6 c2r: u, ω; 3 r2c: u × ω),
  as full transforms;
* **band**: the same 9 transforms band-limited to the dealiased modes (the pruned plans that
  the step uses, :meth:`dnsdem.fft.SpectralPlan.backward_band`);
* **step**: one fused IF-AB2 step of :class:`dnsdem.timestepping.FluidSolver` (forced);
* **numpy**: the naive step of :mod:`dnsdem.reference` (``numpy.fft``, temporaries), 1 thread.

Reports the median of repeats and the ratios step/floor (goal ≤ 1.3) and step/band (the
element-wise work against the transforms the step actually runs). Run alone:
``.venv/bin/python -m benchmarks.bench_dnsdem_fluid [N ...]``.
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np


def _median_time(fn, repeats: int) -> float:
    fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def _measure(N: int, threads: int, repeats: int) -> tuple[float, float, float]:
    from dnsdem.navier_stokes import FluidConfig
    from dnsdem.timestepping import FluidSolver

    solver = FluidSolver(FluidConfig(N=N), threads=threads)
    solver.initialize_random()
    solver.advance(2)
    plan = solver.plan
    spec6, real6 = plan.buffer_spectral(6), plan.buffer_real(6)
    spec3, real3 = plan.buffer_spectral(3), plan.buffer_real(3)
    keep = spec6.copy()

    def floor():
        plan.backward_destroy(spec6, real6)
        plan.forward_raw(real3, spec3)

    band = solver.grid.band

    def band_floor():
        plan.backward_band(spec6, real6, band)
        plan.forward_band(real3, spec3, band)

    def fresh(transforms):
        spec6[...] = keep  # not timed: c2r destroys its input
        t0 = time.perf_counter()
        transforms()
        return time.perf_counter() - t0

    fresh(floor)
    fresh(band_floor)
    t_floor = statistics.median(fresh(floor) for _ in range(repeats))
    t_band = statistics.median(fresh(band_floor) for _ in range(repeats))
    spec6[...] = keep  # the solver's next step reads it
    t_step = _median_time(solver.step, repeats)
    return t_step, t_floor, t_band


def _measure_numpy(N: int, repeats: int) -> float:
    from dnsdem import reference
    from dnsdem.fft import make_plan
    from dnsdem.grid import SpectralGrid
    from dnsdem.initial import random_solenoidal

    plan = make_plan(N, 1, "numpy")
    uh = random_solenoidal(plan, SpectralGrid.from_plan(plan), 0.1176, 2.5, 0)
    nprev = np.zeros_like(uh)
    return _median_time(
        lambda: reference.ab2_step(uh, nprev, 0.001, 0.005, 0.01, 25.0, False), max(2, repeats // 3)
    )


def main(argv: list[str] | None = None) -> None:
    """Print the table of step and FFT-floor times for the grid sizes in ``argv``
    (default 64 and 128; ``benchmarks/run.py`` calls it without arguments)."""
    sizes = [int(a) for a in (argv or [])] or [64, 128]
    print("dnsdem fluid step (IF-AB2, forced, rotational form) vs the 9-FFT floor, same plans")
    print(f"{'N':>5} {'threads':>7} {'floor ms':>9} {'band ms':>8} {'step ms':>8} "
          f"{'step/floor':>10} {'step/band':>9} {'numpy ms':>9} {'numpy/step':>10}")  # fmt: skip
    for N in sizes:
        repeats = 15 if N <= 64 else 7
        t_np = _measure_numpy(N, repeats)
        for threads in (1, 2):
            t_step, t_floor, t_band = _measure(N, threads, repeats)
            print(
                f"{N:>5} {threads:>7} {1e3 * t_floor:9.1f} {1e3 * t_band:8.1f} "
                f"{1e3 * t_step:8.1f} {t_step / t_floor:10.2f} {t_step / t_band:9.2f} "
                f"{1e3 * t_np:9.1f} {t_np / t_step:10.1f}"
            )


if __name__ == "__main__":
    main(sys.argv[1:])
