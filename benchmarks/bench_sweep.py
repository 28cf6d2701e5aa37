"""Design-sweep throughput: design calls per second of the paper scene (N = 50) serially and
on a local Dask cluster of 1 and 2 worker processes, the cost of one Dask task, and the
throughput a cluster would give from the measured per-point cost.

Run alone with ``.venv/bin/python -m benchmarks.run bench_sweep`` (about 2 minutes). The
cluster rows are steady-state rates: workers are started and warmed (imports, compiled
kernels) before the clock starts; cluster start-up is quoted on its own.
"""

from __future__ import annotations

import logging
import math
import time

from smolagg.sweep.engine import MIN_TASK_SECONDS, choose_batch_size
from smolagg.sweep.evaluate import evaluate_batch
from smolagg.sweep.spec import SweepSpec

#: Points of the benchmark sweep (a Sobol sample of γ and n0 around the paper scene).
N_POINTS = 96
#: Trivial tasks timed for the per-task overhead.
N_NOOP = 2000


def paper_spec(n: int, solver_error: bool) -> SweepSpec:
    return SweepSpec.from_mapping(
        {
            "name": "bench",
            "base": {"preset": "paper", "St_k": 5.8, "Ad": 64.0, "run": {"sizes": 50}},
            "sample": {"method": "sobol", "n": n, "seed": 0},
            "parameters": {
                "particles.surface_energy": {"distribution": "loguniform", "range": [1e-4, 0.1]},
                "scene.number_density": {"distribution": "loguniform", "range": [8e10, 3.2e11]},
            },
            "outputs": {
                "quantities": ["kappa", "fraction_in_agglomerates", "mean_size", "theta"],
                "times": [1e-3, 2e-3],
                "solver_error": solver_error,
            },
        }
    )


def _args(spec: SweepSpec, design, rows=slice(None)):
    d = design.iloc[rows]
    return (
        spec.design_base(),
        spec.outputs,
        spec.names,
        d["point_id"].to_numpy(),
        d[spec.names].to_numpy(),
    )


def serial_rate(spec: SweepSpec, design) -> float:
    """Design points per second in this process (after one warm-up point)."""
    evaluate_batch(*_args(spec, design, slice(0, 1)))
    start = time.perf_counter()
    evaluate_batch(*_args(spec, design))
    return len(design) / (time.perf_counter() - start)


def _noop(x):
    return x


def cluster_rates(spec: SweepSpec, design, batch: int) -> dict[str, float]:
    """Steady-state points per second on one warmed local cluster of two worker processes:
    with every task pinned to one worker, then spread over both; and the cost of one empty
    task (2000 of them on one worker)."""
    from distributed import Client, LocalCluster, wait

    start = time.perf_counter()
    with (
        LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as client,
    ):
        client.run(evaluate_batch, *_args(spec, design, slice(0, 1)))  # imports, kernels
        startup = time.perf_counter() - start
        first = sorted(client.scheduler_info()["workers"])[:1]
        rates = {}
        for label, where in (("one", first), ("two", None)):
            t0 = time.perf_counter()
            futures = [
                client.submit(
                    evaluate_batch,
                    *_args(spec, design, slice(k, k + batch)),
                    pure=False,
                    workers=where,
                )
                for k in range(0, len(design), batch)
            ]
            wait(futures)
            rates[label] = len(design) / (time.perf_counter() - t0)
            del futures
        t0 = time.perf_counter()
        wait(client.map(_noop, range(N_NOOP), pure=False, workers=first))
        overhead = (time.perf_counter() - t0) / N_NOOP
    return {**rates, "overhead": overhead, "startup": startup}


def main() -> None:
    print(
        f"Design sweep of the paper scene (N = 50, outputs at 1 and 2 ms), {N_POINTS} points "
        "of a Sobol sample of gamma and n0"
    )
    results = {}
    for solver_error in (False, True):
        spec = paper_spec(N_POINTS, solver_error)
        design = spec.design_matrix()
        results[solver_error] = serial_rate(spec, design)
    rate0 = results[False]
    cost = 1.0 / rate0
    print(f"  serial, in process        : {rate0:7.1f} design calls/s ({cost * 1e3:.1f} ms each)")
    print(
        f"  serial, with solver error : {results[True]:7.1f} design calls/s "
        f"(extra solve at 10x tighter tolerance)"
    )
    spec = paper_spec(N_POINTS, False)
    design = spec.design_matrix()
    batch = choose_batch_size(cost, N_POINTS, 2)
    r = cluster_rates(spec, design, batch)
    for workers, key in ((1, "one"), (2, "two")):
        print(
            f"  Dask, {workers} local worker{'s' if workers > 1 else ' '}    : "
            f"{r[key]:7.1f} design calls/s   ratio to serial {r[key] / rate0:4.2f}   "
            f"({batch} points per task)"
        )
    print(f"  (cluster of 2 worker processes started and warmed in {r['startup']:.1f} s)")
    eff = r["two"] / (2 * r["one"])
    overhead = r["overhead"]
    print(f"  parallel efficiency 1 -> 2 workers: {eff:.0%} (goal >= 80 %)")
    print(
        f"  Dask cost of one empty task: {overhead * 1e3:.2f} ms "
        f"({overhead / MIN_TASK_SECONDS:.1%} of a {MIN_TASK_SECONDS * 1e3:.0f} ms task)"
    )
    batch = max(1, math.ceil(0.25 / cost))
    per_point = cost + overhead / batch
    print(
        f"Projected throughput from the measured cost ({cost * 1e3:.1f} ms per point, "
        f"{batch} points per task, the measured 1 -> 2 efficiency {min(eff, 1):.0%} for every "
        "core, the scheduler placing at most 1/(task cost) tasks per second):"
    )
    print("  cores |  calls/s  | 10^4 points | 10^6 points")
    for cores in (2, 16, 64, 256):
        rate = cores * min(1.0, eff) / per_point
        rate = min(rate, batch / max(overhead, 1e-4))
        print(f"  {cores:5d} | {rate:9.0f} | {1e4 / rate:9.1f} s | {1e6 / rate / 60:8.1f} min")


if __name__ == "__main__":
    main()
