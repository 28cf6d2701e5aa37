"""Design-sweep throughput: design points per second of the paper scene (N = 50) serially and
on a local Dask cluster of 1 and 2 worker processes, against the full design call measured in
the same run, the cost of one Dask task, and the throughput a cluster would give from the
measured per-point cost.

Then the goal itself, end to end: ``smolagg sweep`` of 10⁴ points of that scene on a local
cluster of 2 workers, from a fresh process to the written parquet dataset and summary.

Last, the engineer's uncertainty analysis end to end: ``smolagg sweep
examples/sweep_engineer.toml`` (896 design calls of a Saltelli sample of five inputs, Sobol
indices, plots and summary) on a local cluster of 2 workers, from a fresh process to the
written report, against its goal of one minute.

Run alone with ``.venv/bin/python -m benchmarks.run bench_sweep`` (about 3 minutes). The
serial paths are timed in alternating rounds, and the 1- and 2-worker rates in alternating
rounds on one warmed cluster, so that a change of the machine's load between them shows as
noise, not as a ratio. The cluster rows are steady-state rates: workers are started and warmed
(imports, compiled kernels) before the clock starts; cluster start-up is quoted on its own.
"""

from __future__ import annotations

import logging
import math
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

from smolagg.design import design_call
from smolagg.sweep.engine import MIN_TASK_SECONDS, choose_batch_size
from smolagg.sweep.evaluate import _collected_logs, evaluate_batch, result_outputs
from smolagg.sweep.parameters import apply_parameters
from smolagg.sweep.spec import SweepSpec

#: Points of the serial timings (a Sobol sample of γ and n0 around the paper scene).
N_POINTS = 128
#: Points of the 1- and 2-worker timings: enough tasks per worker that the tail of a round
#: (the last task on one worker while the other idles) does not set the efficiency.
N_CLUSTER_POINTS = 1024
#: Alternating rounds of each timing.
ROUNDS = 3
#: Trivial tasks timed for the per-task overhead.
N_NOOP = 400
#: The goal: this many points in ``GOAL_SECONDS`` on two cores.
GOAL_POINTS, GOAL_SECONDS = 10_000, 60.0
#: The engineer's sweep file and its goal [s] for the whole analysis on two cores.
ENGINEER_SWEEP = Path(__file__).resolve().parents[1] / "examples" / "sweep_engineer.toml"
ENGINEER_GOAL_SECONDS = 60.0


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


def full_design_calls(spec: SweepSpec, design) -> None:
    """The baseline: each point through the full design call (tables, distributions) with
    its warnings and log gathered, as a sweep point cost before the lean path."""
    base = spec.design_base()
    for values in design[spec.names].to_dict("records"):
        with warnings.catch_warnings(record=True), _collected_logs():
            warnings.simplefilter("always")
            result_outputs(design_call(apply_parameters(base, values)), spec.outputs)


def _timed_batch(*args):
    """evaluate_batch and the CPU seconds it took in the worker."""
    start = time.process_time()
    frame = evaluate_batch(*args)
    return frame, time.process_time() - start


def serial_costs(specs: dict[str, SweepSpec]) -> dict[str, tuple[float, float]]:
    """Wall and CPU seconds per point of each path, timed in ``ROUNDS`` alternating rounds
    over the same points (after one warm-up point each)."""
    paths = {}
    for label, spec in specs.items():
        design = spec.design_matrix()
        if label == "full design call":
            paths[label] = (lambda s=spec, d=design: full_design_calls(s, d), len(design))
        else:
            paths[label] = (lambda s=spec, d=design: evaluate_batch(*_args(s, d)), len(design))
        evaluate_batch(*_args(spec, design, slice(0, 1)))
    totals = {label: [0.0, 0.0, 0] for label in paths}
    for _ in range(ROUNDS):
        for label, (run, n) in paths.items():
            w0, c0 = time.perf_counter(), time.process_time()
            run()
            acc = totals[label]
            acc[0] += time.perf_counter() - w0
            acc[1] += time.process_time() - c0
            acc[2] += n
    return {label: (w / n, c / n) for label, (w, c, n) in totals.items()}


def _noop(x):
    return x


def cluster_rates(spec: SweepSpec, design, batch: int) -> dict[str, float]:
    """Steady-state points per second on one warmed local cluster of two worker processes:
    with every task pinned to one worker, then spread over both (alternating, ``ROUNDS``
    times each); and the cost of one empty task (``N_NOOP`` of them on one worker)."""
    from distributed import Client, LocalCluster, wait

    start = time.perf_counter()
    with (
        LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=":0",  # a free port: 8787 may be taken by another cluster
            silence_logs=logging.CRITICAL,  # no heartbeat tracebacks at shutdown
        ) as cluster,
        Client(cluster) as client,
    ):
        client.run(evaluate_batch, *_args(spec, design, slice(0, 1)))  # imports, kernels
        startup = time.perf_counter() - start
        first = sorted(client.scheduler_info()["workers"])[:1]
        seconds = {"one": 0.0, "two": 0.0}
        cpu = {"one": 0.0, "two": 0.0}
        for _ in range(ROUNDS):
            for label, where in (("one", first), ("two", None)):
                t0 = time.perf_counter()
                futures = [
                    client.submit(
                        _timed_batch,
                        *_args(spec, design, slice(k, k + batch)),
                        pure=False,
                        workers=where,
                    )
                    for k in range(0, len(design), batch)
                ]
                wait(futures)
                seconds[label] += time.perf_counter() - t0
                cpu[label] += sum(c for _, c in client.gather(futures))
                del futures
        t0 = time.perf_counter()
        wait(client.map(_noop, range(N_NOOP), pure=False, workers=first))
        overhead = (time.perf_counter() - t0) / N_NOOP
    n = ROUNDS * len(design)
    rates = {k: n / v for k, v in seconds.items()}
    cpu_costs = {f"cpu_{k}": v / n for k, v in cpu.items()}
    return {**rates, **cpu_costs, "overhead": overhead, "startup": startup}


def _cli_sweep_seconds(sweep_file: Path, out: Path, workers: int) -> tuple[float, float]:
    """Wall and CPU time [s] (the process and its workers) of one ``smolagg sweep`` call."""
    import resource

    cmd = [sys.executable, "-m", "smolagg", "sweep", str(sweep_file), "--out", str(out)]
    cmd += ["--workers", str(workers), "--no-progress"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if not (out / "summary.md").exists():
        raise RuntimeError(f"the sweep {sweep_file.name} wrote no summary.md")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def goal_sweep_seconds(workers: int = 2) -> tuple[float, float]:
    """Wall and CPU time [s] of ``smolagg sweep`` over ``GOAL_POINTS`` points of the paper
    scene (the benchmark's γ, n0 sample) on a new local cluster, as a user runs it."""
    with tempfile.TemporaryDirectory() as tmp:
        sweep_file = Path(tmp) / "goal.toml"
        sweep_file.write_text(
            f"""[base]
preset = "paper"
St_k = 5.8
Ad = 64.0
[base.run]
sizes = 50
[sample]
method = "sobol"
n = {GOAL_POINTS}
seed = 0
[parameters]
"particles.surface_energy" = {{ distribution = "loguniform", range = [1.0e-4, 0.1] }}
"scene.number_density" = {{ distribution = "loguniform", range = [8.0e10, 3.2e11] }}
[outputs]
quantities = ["kappa", "fraction_in_agglomerates", "mean_size", "theta"]
times = [1.0e-3, 2.0e-3]
solver_error = false
"""
        )
        return _cli_sweep_seconds(sweep_file, Path(tmp) / "out", workers)


def engineer_sweep_seconds(workers: int = 2) -> tuple[float, float, int]:
    """Wall time [s] of the engineer's whole sweep and report, as a user runs it (a fresh
    ``smolagg sweep`` process on a new local cluster), the CPU time [s] it and its worker
    processes used, and its number of points."""
    spec = SweepSpec.from_toml(ENGINEER_SWEEP)
    with tempfile.TemporaryDirectory() as tmp:
        wall, cpu = _cli_sweep_seconds(ENGINEER_SWEEP, Path(tmp), workers)
    return wall, cpu, spec.n_points


def main() -> None:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    print(
        f"Design sweep of the paper scene (N = 50, outputs at 1 and 2 ms), {N_POINTS} points "
        f"of a Sobol sample of gamma and n0; load average {load:.1f} on {os.cpu_count()} cores "
        "at the start (other jobs share the machine: compare ratios, not absolute rates)"
    )
    specs = {
        "full design call": paper_spec(N_POINTS, False),
        "lean (sweep) path": paper_spec(N_POINTS, False),
        "lean, solver error": paper_spec(N_POINTS, True),
    }
    costs = serial_costs(specs)
    base_wall = costs["full design call"][0]
    print("  serial, in process          calls/s   ms/point (wall, CPU)   speed-up")
    for label, (wall, cpu) in costs.items():
        print(
            f"  {label:26s} {1 / wall:8.1f}   {wall * 1e3:6.1f}  {cpu * 1e3:6.1f}"
            f"            {base_wall / wall:4.2f}"
        )
    print("  (solver error: one extra solve at 10x tighter tolerance)")
    rate0 = 1.0 / costs["lean (sweep) path"][0]
    cost = 1.0 / rate0
    spec = paper_spec(N_CLUSTER_POINTS, False)
    design = spec.design_matrix()
    batch = choose_batch_size(cost, N_CLUSTER_POINTS, 2)
    r = cluster_rates(spec, design, batch)
    for workers, key in ((1, "one"), (2, "two")):
        print(
            f"  Dask, {workers} local worker{'s' if workers > 1 else ' '}      : "
            f"{r[key]:7.1f} design calls/s   ratio to serial {r[key] / rate0:4.2f}   "
            f"({N_CLUSTER_POINTS} points, {batch} per task; {r['cpu_' + key] * 1e3:.1f} ms CPU "
            "per point in the workers)"
        )
    print(f"  (cluster of 2 worker processes started and warmed in {r['startup']:.1f} s)")
    eff = r["two"] / (2 * r["one"])
    overhead = r["overhead"]
    print(f"  parallel efficiency 1 -> 2 workers: {eff:.0%} (goal >= 80 %)")
    share = {k: r[k] * r[f"cpu_{k}"] for k in ("one", "two")}
    print(
        f"  CPU the workers got: {share['one']:.2f} core with 1 worker, {share['two']:.2f} "
        f"cores with 2 (of {os.cpu_count()}); CPU per point 2 vs 1 worker: "
        f"{r['cpu_two'] / r['cpu_one']:.2f} (1.00: Dask adds no work per point)"
    )
    print(
        f"  {GOAL_POINTS} points on the 2 workers at the steady rate: "
        f"{GOAL_POINTS / r['two']:.0f} s; "
        f"{GOAL_POINTS * cost / 2 / min(eff, 1.0):.0f} s from the serial cost and the "
        "measured efficiency"
    )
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
    wall, cpu = goal_sweep_seconds()
    print(
        f"smolagg sweep of {GOAL_POINTS} points of the paper scene on 2 local workers, end to "
        f"end (cluster start, parquet dataset, quantiles, summary): {wall:.0f} s "
        f"(goal <= {GOAL_SECONDS:.0f} s); {cpu:.0f} s of CPU in its processes"
    )
    wall, cpu, points = engineer_sweep_seconds()
    print(
        f"The engineer's Sobol analysis (examples/sweep_engineer.toml, {points} design calls, "
        f"indices, plots, summary) on 2 local workers, end to end: {wall:.0f} s "
        f"(goal <= {ENGINEER_GOAL_SECONDS:.0f} s); {cpu:.0f} s of CPU in its processes, i.e. "
        f">= {cpu / 2:.0f} s on two free cores (on a loaded machine the wall time is longer)"
    )


if __name__ == "__main__":
    main()
