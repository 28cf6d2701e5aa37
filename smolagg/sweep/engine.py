"""Run a sweep: split the unfinished design points into tasks and execute them serially or on
Dask (a local cluster of worker processes, or an existing scheduler), streaming each finished
task into the parquet dataset.

Every task evaluates a batch of points in one call, so that its run time (≥ 0.1 s by default,
``MIN_TASK_SECONDS``) dwarfs Dask's per-task overhead (up to about 1 ms). The points and their
evaluation do not depend on the executor, so serial and parallel sweeps give identical rows.
"""

from __future__ import annotations

import contextlib
import logging
import math
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from smolagg.cluster import local_worker_count
from smolagg.sweep.evaluate import evaluate_batch
from smolagg.sweep.spec import SweepSpec
from smolagg.sweep.store import SweepStore

log = logging.getLogger(__name__)

#: A task must take at least this long [s] (Dask adds up to ~1 ms per task).
MIN_TASK_SECONDS = 0.1
#: The run time [s] batches aim at when the batch size is chosen automatically.
TARGET_TASK_SECONDS = 0.25
#: Batches per worker at least, so that the load stays balanced near the end.
TASKS_PER_WORKER = 4


@dataclass(frozen=True)
class SweepRun:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    root : the sweep directory
    n_points : design points in the sweep
    skipped_ids : points already finished before this run (not recomputed)
    computed_ids : points this run evaluated, in the order their tasks finished
    n_failed : points of this run whose design call failed (kept with status ``failed``)
    batch_size, n_tasks : points per task and tasks of this run
    executor : ``"serial"``, ``"local:<n> workers"`` or the scheduler address
    point_seconds : measured cost of one design point [s] (NaN if not measured)
    wall_time : wall time of the run [s], without the cluster's start-up
    startup_time : time to start or connect to the cluster [s]
    """

    root: Path
    n_points: int
    skipped_ids: frozenset[int]
    computed_ids: tuple[int, ...]
    n_failed: int
    batch_size: int
    n_tasks: int
    executor: str
    point_seconds: float
    wall_time: float
    startup_time: float

    def results(self) -> pd.DataFrame:
        """All rows of the sweep, by point_id."""
        return SweepStore(self.root).results()


def choose_batch_size(point_seconds: float, n_pending: int, n_workers: int) -> int:
    """Points per task: about ``TARGET_TASK_SECONDS`` of work, fewer if that leaves fewer than
    ``TASKS_PER_WORKER`` tasks per worker, but never below ``MIN_TASK_SECONDS`` of work."""
    t = max(point_seconds, 1e-6)
    target = math.ceil(TARGET_TASK_SECONDS / t)
    floor = math.ceil(MIN_TASK_SECONDS / t)
    balanced = math.ceil(n_pending / max(1, TASKS_PER_WORKER * max(1, n_workers)))
    return max(1, floor, min(target, balanced))


def measure_point_seconds(spec: SweepSpec, design: pd.DataFrame) -> float:
    """Cost of one design point [s]: the second of two evaluations of the first point (the
    first compiles and caches the kernels)."""
    names = spec.names
    ids = design["point_id"].to_numpy()[:1]
    values = design[names].to_numpy()[:1]
    base, outputs = spec.design_base(), spec.outputs
    evaluate_batch(base, outputs, names, ids, values)
    start = time.perf_counter()
    evaluate_batch(base, outputs, names, ids, values)
    return time.perf_counter() - start


def _batches(design: pd.DataFrame, names: list[str], size: int) -> Iterator[tuple]:
    ids = design["point_id"].to_numpy()
    values = design[names].to_numpy()
    for k in range(0, len(ids), size):
        yield ids[k : k + size], values[k : k + size]


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    batch_size: int | None = None,
    progress: bool = True,
    restart: bool = False,
    source: str | Path | None = None,
) -> SweepRun:
    """Evaluate every unfinished design point of ``spec`` into the dataset under ``out``.

    Parameters
    ----------
    spec : the sweep
    out : sweep directory (created; a rerun resumes and skips the finished points)
    workers : 0 runs serially in this process; n > 0 starts a local Dask cluster of n worker
        processes (one thread each); ``None`` (default) sizes it to the machine's cores
    scheduler : address ``tcp://HOST:PORT`` of a running Dask scheduler (instead of a local
        cluster)
    batch_size : points per task; ``None`` chooses it from a measured design call
    progress : show a progress bar (points done, rate, ETA) on stderr
    restart : discard the results in ``out`` and start again
    source : the sweep file, copied into ``out``
    """
    if workers is not None and (int(workers) != workers or workers < 0):
        raise ValueError(f"workers must be an integer >= 0; got {workers!r}")
    if batch_size is not None and (int(batch_size) != batch_size or batch_size < 1):
        raise ValueError(f"batch_size must be an integer >= 1; got {batch_size!r}")
    if scheduler is not None and workers == 0:
        raise ValueError("workers = 0 (serial) cannot be combined with a scheduler")
    store = SweepStore(out)
    store.prepare(spec, restart=restart, source=None if source is None else Path(source))
    design = store.design()
    done = store.done_ids()
    pending = design[~design["point_id"].isin(done)]
    n_workers = local_worker_count(workers)
    point_seconds = float("nan")
    if batch_size is None and len(pending):
        point_seconds = measure_point_seconds(spec, pending)
        batch_size = choose_batch_size(point_seconds, len(pending), n_workers)
    batch_size = int(batch_size or 1)
    batches = list(_batches(pending, spec.names, batch_size))
    log.info(
        "sweep %s: %d points, %d done, %d tasks of %d points",
        spec.name,
        len(design),
        len(done),
        len(batches),
        batch_size,
    )
    computed: list[int] = []
    n_failed = 0
    start = time.perf_counter()
    with _executor(spec, workers, scheduler) as (submit_all, executor):
        bar = tqdm(
            total=len(design),
            initial=len(done),
            unit="pt",
            desc=f"sweep {spec.name}",
            disable=not progress,
            file=sys.stderr,
            smoothing=0.05,
            dynamic_ncols=True,
        )
        startup = time.perf_counter() - start
        start = time.perf_counter()
        with bar:
            for frame in submit_all(batches):
                store.write_part(frame)
                computed.extend(frame["point_id"].tolist())
                n_failed += int((frame["status"] != "ok").sum())
                bar.update(len(frame))
                if n_failed:
                    bar.set_postfix(failed=n_failed)
        wall = time.perf_counter() - start
    return SweepRun(
        root=store.root,
        n_points=len(design),
        skipped_ids=frozenset(done),
        computed_ids=tuple(computed),
        n_failed=n_failed,
        batch_size=batch_size,
        n_tasks=len(batches),
        executor=executor,
        point_seconds=point_seconds,
        wall_time=wall,
        startup_time=startup,
    )


@contextlib.contextmanager
def _executor(spec: SweepSpec, workers: int | None, scheduler: str | None):
    """Yield (submit_all, description): ``submit_all(batches)`` yields the result frames of
    the batches as they finish."""
    base, outputs, names = spec.design_base(), spec.outputs, spec.names
    if workers == 0:

        def serial(batches):
            for ids, values in batches:
                yield evaluate_batch(base, outputs, names, ids, values)

        yield serial, "serial"
        return
    from distributed import as_completed

    from smolagg.cluster import dask_client

    with dask_client(workers, scheduler) as client:
        if scheduler is not None:
            description = scheduler
        else:
            description = f"local:{local_worker_count(workers)} workers"
        key = f"smolagg-sweep-{spec.fingerprint()}"

        def distributed(batches):
            futures = [
                client.submit(
                    evaluate_batch,
                    base,
                    outputs,
                    names,
                    ids,
                    values,
                    key=f"{key}-{int(ids[0])}",
                    retries=1,
                )
                for ids, values in batches
            ]
            for future, frame in as_completed(futures, with_results=True):
                future.release()
                yield frame

        yield distributed, description


def sweep_frame_equal(a: pd.DataFrame, b: pd.DataFrame) -> bool:
    """Whether two sweeps' rows agree exactly, apart from run time and worker."""
    drop = ["run_time", "worker"]
    x, y = a.drop(columns=drop), b.drop(columns=drop)
    if list(x.columns) != list(y.columns) or len(x) != len(y):
        return False
    for col in x.columns:
        u, v = x[col].to_numpy(), y[col].to_numpy()
        if u.dtype.kind == "f":
            if not np.array_equal(u, v, equal_nan=True):
                return False
        elif not (u == v).all():
            return False
    return True
