"""Sweeps on the real Dask engine, on localhost only: a local cluster of two worker processes
gives the serial rows exactly; a sweep through a running scheduler survives the loss of one
of its two workers with every point once; a killed sweep, rerun, recomputes no finished point.

Every process a test starts is killed (with its process group) before the test ends. The two
cluster tests start three to four Python processes each (40–90 s each under a load of 7 on 2
cores, about 3 min under a load of 10), so they are marked ``slow``; run them with
``pytest -m slow tests/test_smolagg/test_sweep_dask.py``.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from smolagg.sweep import SweepSpec, read_results, run_sweep
from smolagg.sweep.cli import main
from smolagg.sweep.engine import sweep_frame_equal
from smolagg.sweep.evaluate import evaluate_batch
from smolagg.sweep.store import SweepStore

SWEEP = """
[base]
preset = "paper"
Ad = 13.0
[base.run]
sizes = 12
[sample]
method = "{method}"
n = {n}
seed = 7
[parameters]
"particles.surface_energy" = {{ distribution = "loguniform", range = [0.01, 0.4] }}
"scene.number_density" = {{ range = [1.0e11, 2.0e11] }}
[outputs]
quantities = ["kappa", "mean_size", "theta"]
times = [1.0e-3, 2.0e-3]
solver_error = false
"""
#: Bound on how long any started process or sweep may take [s].
TIMEOUT = 120.0


def sweep_file(tmp_path: Path, method: str, n: int) -> Path:
    f = tmp_path / f"{method}-{n}.toml"
    f.write_text(SWEEP.format(method=method, n=n))
    return f


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def processes():
    """Start processes in their own process groups; kill every group on exit."""
    started: list[subprocess.Popen] = []

    def start(*args: str, **kw) -> subprocess.Popen:
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
        p = subprocess.Popen(
            [sys.executable, *args],
            env=env,
            start_new_session=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            **kw,
        )
        started.append(p)
        return p

    try:
        yield start
    finally:
        for p in started:
            kill_group(p)


def kill_group(p: subprocess.Popen) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.killpg(p.pid, signal.SIGKILL)
    p.wait(timeout=30)


def wait_for(condition, what: str, timeout: float = TIMEOUT, every: float = 0.01) -> None:
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(every)


def assert_every_point_once(root: Path, n_points: int) -> pd.DataFrame:
    parts = SweepStore(root).part_files()
    frame = pd.concat([pd.read_parquet(p) for p in parts], ignore_index=True)
    assert sorted(frame["point_id"]) == list(range(n_points))  # each exactly once
    assert (frame["status"] == "ok").all()
    return frame


@pytest.mark.slow
def test_local_cluster_of_two_processes_matches_serial(tmp_path):
    spec = SweepSpec.from_toml(sweep_file(tmp_path, "saltelli", 4))  # 16 points
    serial = run_sweep(spec, tmp_path / "serial", workers=0, batch_size=2, progress=False)
    assert serial.executor == "serial"
    dask = run_sweep(spec, tmp_path / "dask", workers=2, batch_size=2, progress=False)
    assert dask.executor == "local:2 workers" and dask.n_tasks == 8
    a, b = read_results(tmp_path / "serial"), read_results(tmp_path / "dask")
    assert sweep_frame_equal(a, b)
    workers = set(b["worker"])
    assert f"{socket.gethostname()}:{os.getpid()}" not in workers  # ran in other processes
    assert len(workers) == 2


@pytest.mark.slow
def test_scheduler_survives_a_killed_worker(tmp_path):
    spec_file = sweep_file(tmp_path, "sobol", 80)
    out = tmp_path / "out"
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    with processes() as start:
        start(*f"-m dask scheduler --host 127.0.0.1 --port {port} --no-dashboard".split())
        worker_args = f"-m dask worker {address} --host 127.0.0.1 --nthreads 1 --no-dashboard"
        workers = [start(*worker_args.split(), "--name", f"w{k}") for k in range(2)]
        from distributed import Client

        with Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=TIMEOUT)
            # warm both workers (imports, compiled kernels) so the sweep runs at full speed
            spec = SweepSpec.from_toml(spec_file)
            design = spec.design_matrix()[:1]
            client.run(
                evaluate_batch,
                spec.design_base(),
                spec.outputs,
                spec.names,
                design["point_id"].to_numpy(),
                design[spec.names].to_numpy(),
            )

        codes: list[int] = []
        argv = [str(spec_file), "--out", str(out), "--scheduler", address, "--batch-size", "2"]
        argv += ["--no-progress", "--no-report"]
        sweep = threading.Thread(target=lambda: codes.append(main(argv)), daemon=True)
        sweep.start()
        store = SweepStore(out)

        def workers_with_results() -> set[str]:
            return {w for p in store.part_files() for w in pd.read_parquet(p)["worker"]}

        # kill a worker once both have delivered results, so it dies with work in flight
        wait_for(lambda: len(workers_with_results()) == 2, "results of both workers", every=0.05)
        kill_group(workers[0])
        done_at_kill = len(store.done_ids())
        sweep.join(TIMEOUT)
        assert not sweep.is_alive(), "the sweep did not finish after a worker was lost"
    assert codes == [0]
    assert done_at_kill < 80  # the worker was lost mid-sweep
    assert_every_point_once(out, 80)


def test_killed_sweep_resumes_without_recomputing(tmp_path):
    spec_file = sweep_file(tmp_path, "lhs", 60)
    out = tmp_path / "out"
    store = SweepStore(out)
    with processes() as start:
        options = "--workers 0 --batch-size 1 --no-progress --no-report".split()
        first = start("-m", "smolagg.sweep", str(spec_file), "--out", str(out), *options)
        wait_for(lambda: len(store.part_files()) >= 3, "the first points")
        kill_group(first)
    finished = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in store.part_files()}
    done = store.done_ids()
    assert 3 <= len(done) < 60  # killed mid-sweep
    spec = SweepSpec.from_toml(spec_file)
    rerun = run_sweep(spec, out, workers=0, progress=False)
    assert rerun.skipped_ids == done
    assert set(rerun.computed_ids).isdisjoint(done)
    assert sorted(set(rerun.computed_ids) | done) == list(range(60))
    for name, digest in finished.items():  # finished parts are left as they were
        assert hashlib.sha256((store.points_dir / name).read_bytes()).hexdigest() == digest
    frame = assert_every_point_once(out, 60).set_index("point_id", drop=False).sort_index()
    # rows from before and after the kill are those of an uninterrupted evaluation
    ids = sorted(done)[:3] + sorted(rerun.computed_ids)[-3:]
    design = spec.design_matrix().set_index("point_id", drop=False).loc[ids]
    direct = evaluate_batch(
        spec.design_base(), spec.outputs, spec.names, ids, design[spec.names].to_numpy()
    )
    assert sweep_frame_equal(frame.loc[ids].reset_index(drop=True), direct)


@pytest.fixture(autouse=True)
def _no_leftover_processes():
    """Fail a test that leaves a process it started running (multiprocessing's shared
    resource tracker aside)."""
    import psutil

    def children() -> dict[int, str]:
        found = {}
        for c in psutil.Process().children(recursive=True):
            with contextlib.suppress(psutil.Error):
                cmd = " ".join(c.cmdline())
                if "resource_tracker" not in cmd:
                    found[c.pid] = cmd
        return found

    before = set(children())
    yield
    end = time.monotonic() + 30
    while (left := {p: c for p, c in children().items() if p not in before}) and (
        time.monotonic() < end
    ):
        time.sleep(0.2)
    assert not left, f"processes left running: {left}"
