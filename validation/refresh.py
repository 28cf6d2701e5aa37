"""``python -m validation refresh``: (re)generate the committed DNS-DEM reference data.

    python -m validation refresh --list                 # the matrix and what is committed
    python -m validation refresh SCENE [SCENE ...]      # run (or resume) and commit-ready copy
    python -m validation refresh --all                  # every scene not committed yet
    python -m validation refresh --all --workers 2      # as Dask tasks, one scene per worker
    python -m validation refresh --all --scheduler tcp://HOST:8786   # on a running cluster

Each scene runs ``python -m dnsdem.dem run`` in ``--work DIR/<scene>`` (a killed run resumes
from its checkpoint there). A finished run's tables, ``scene.toml`` and ``metadata.json`` are
copied to ``dnsdem/data/dem_<scene>/`` with ``run.json``: the command, the commit of the first
call and every call's start, commit and threads (``calls.jsonl`` in the work folder), the wall
time (of a resumed run: summed over its calls), the thread count and the date. By default the
scenes run one after another in this process; with ``--workers N`` (a local Dask cluster of N
single-threaded worker processes) or ``--scheduler ADDRESS`` (an existing ``dask.distributed``
cluster) each scene is one task, so each worker runs one scene at a time. Scenes that share a
stationary fluid field (the same grid, time step and spin-up steps: the whole 128³ matrix) would
each spin it up at once; so each field that is not cached yet is spun up first, by one task,
and the scenes that need it wait for it (a 128³ spin-up costs ~20 min of a core, once instead
of once per scene started together). The workers write into the same work, data and spin-up
cache folders (``$DNSDEM_CACHE``), so on a remote cluster these must be on a file system the
workers share.
A failed scene is reported and the others go on (a rerun resumes it from its checkpoint).
Bad input: one line, exit code 2.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

from smolagg.cluster import scheduler_address
from validation.matrix import SCENES, ReferenceScene
from validation.reference import DATA_DIR, code_commit

TABLES = (
    "collisions.parquet",
    "kernel.parquet",
    "size_distribution.parquet",
    "agglomerates.parquet",
    "pair_statistics.parquet",
    "fluid_history.parquet",
    "metadata.json",
)


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        sys.stderr.write(f"validation refresh: error: {message}\n")
        raise SystemExit(2)


def is_complete(folder: Path) -> bool:
    """A run folder whose metadata reached the scene's end time."""
    meta = folder / "metadata.json"
    if not meta.exists():
        return False
    try:
        m = json.loads(meta.read_text(encoding="utf-8"))
        return float(m["time"]) >= float(m["scene"]["scene"]["t_end"]) - 1e-9
    except (ValueError, KeyError, TypeError):
        return False


def import_run(
    scene: ReferenceScene,
    out: Path,
    data_dir: Path,
    record: dict,
    scene_toml: Path | None = None,
) -> Path:
    """Copy a finished run's tables into ``data_dir/dem_<name>`` with ``run.json`` and the
    scene file that ran (``scene_toml``; default: the matrix's scene)."""
    if not is_complete(out):
        raise ValueError(f"{out}: the run is not complete (no final metadata.json)")
    dest = data_dir / scene.folder
    tmp = data_dir / f".{scene.folder}.partial"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for name in TABLES:
        if (out / name).exists():
            shutil.copy2(out / name, tmp / name)
    if scene_toml is not None:
        shutil.copy2(scene_toml, tmp / "scene.toml")
    else:
        (tmp / "scene.toml").write_text(scene.config(record.get("threads", 1)).to_toml())
    (tmp / "run.json").write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    shutil.rmtree(dest, ignore_errors=True)
    tmp.rename(dest)
    return dest


#: One JSON line per call of a scene's run in its work folder (start time, commit, threads):
#: a resumed run's record names the code of every call, the first one as its commit.
CALLS_LOG = "calls.jsonl"


def record_call(log: Path, threads: int) -> list[dict]:
    """Append this call (UTC start, the checkout's commit, threads) to ``log``; all calls."""
    entry = {
        "start": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
        "commit": code_commit(short=False),
        "threads": threads,
    }
    with log.open("a", encoding="utf-8") as f:
        f.write(json.dumps(entry) + "\n")
    calls = []
    for line in log.read_text(encoding="utf-8").splitlines():
        try:
            calls.append(json.loads(line))
        except ValueError:  # a line cut by a kill: skip it
            continue
    return calls


def wall_time_record(this_call: float, metadata: Path, resumed: bool) -> dict:
    """``wall_time_s`` [s] of a run: this call's, or for a resumed run the time loop's wall time
    summed over its calls up to their last checkpoints (dnsdem's ``wall_steps`` counter),
    with this call's beside it."""
    if not resumed:
        return {"wall_time_s": round(this_call, 1)}
    try:
        steps = float(json.loads(metadata.read_text())["counters"]["wall_steps"])
    except (OSError, ValueError, KeyError, TypeError):
        steps = 0.0
    if steps <= this_call:  # a checkpoint of an older dnsdem: no earlier calls counted
        return {
            "wall_time_s": round(this_call, 1),
            "wall_time_note": "resumed; the earlier calls' wall time is not in this figure",
        }
    return {
        "wall_time_s": round(steps, 1),
        "wall_time_this_call_s": round(this_call, 1),
        "wall_time_note": "resumed: the time loop summed over the calls up to their last "
        "checkpoints (set-up and recomputed minutes not counted)",
    }


def run_scene(
    scene: ReferenceScene, work: Path, data_dir: Path, threads: int, progress: bool
) -> Path:
    folder = work / scene.name
    folder.mkdir(parents=True, exist_ok=True)
    toml = folder / "scene.toml"
    toml.write_text(scene.config(threads).to_toml())
    from dnsdem.dem.simulation import CHECKPOINT

    out = folder / "out"
    resumed = (out / CHECKPOINT).exists()
    cmd = [sys.executable, "-m", "dnsdem.dem", "run", str(toml), "--output", str(out)]
    if not progress:
        cmd.append("--no-progress")
    calls = record_call(folder / CALLS_LOG, threads)
    start = time.time()
    rc = subprocess.run(cmd, check=False).returncode
    wall = time.time() - start
    if rc != 0:
        raise RuntimeError(f"{scene.name}: dnsdem exited with code {rc} (rerun resumes)")
    record = {
        "scene": scene.name,
        "preset": scene.preset,
        "purpose": scene.purpose,
        "command": " ".join(["python", "-m", "dnsdem.dem", "run", "scene.toml"]),
        "commit": calls[0]["commit"],
        "calls": calls,
        **wall_time_record(wall, out / "metadata.json", resumed),
        "threads": threads,
        "cores": os.cpu_count(),
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }
    return import_run(scene, out, data_dir, record, toml)


def missing_spinups(scenes: list[ReferenceScene], threads: int = 1) -> dict[str, Path]:
    """For each scene that will spin up its fluid (``compute_spinup``) and finds no cached
    field, the cache file it will need: scene name → path (scenes of one field share a path)."""
    from dnsdem.dem.simulation import spinup_of
    from dnsdem.spinup import cache_path

    need = {}
    for s in scenes:
        cfg = s.config(threads)
        if cfg.fluid.compute_spinup:
            path = cache_path(*spinup_of(cfg))
            if not path.exists():
                need[s.name] = path
    return need


def spin_up(scene: ReferenceScene, threads: int) -> str:
    """Spin up (or resume) and cache the stationary field of ``scene``; its path."""
    from dnsdem.dem.simulation import spinup_of
    from dnsdem.spinup import stationary_field

    config, settings = spinup_of(scene.config(threads))
    field = stationary_field(config, settings, compute=True, threads=threads, progress=False)
    return str(field.path)


def _run_after(_spun_up: str | None, *args) -> Path:
    """run_scene, as a task that Dask starts once its spin-up task (the unused first
    argument) has finished."""
    return run_scene(*args)


def run_scenes(
    scenes: list[ReferenceScene],
    work: Path,
    data_dir: Path,
    threads: int = 1,
    progress: bool = True,
    *,
    workers: int = 0,
    scheduler: str | None = None,
) -> Iterator[tuple[str, Path | Exception]]:
    """Run the scenes and yield (name, committed folder or the exception) as each ends:
    serially in this process (``workers = 0``, no scheduler), else as Dask tasks on a local
    cluster of ``workers`` processes or on the cluster at ``scheduler`` (module docstring)."""
    work, data_dir = Path(work).resolve(), Path(data_dir).resolve()
    if workers == 0 and scheduler is None:
        for s in scenes:
            try:
                yield s.name, run_scene(s, work, data_dir, threads, progress)
            except (RuntimeError, ValueError) as exc:
                yield s.name, exc
        return
    from distributed import as_completed

    from smolagg.cluster import dask_client

    need = missing_spinups(scenes, threads)
    with dask_client(workers or None, scheduler) as client:
        spun_up = {}  # cache path → the one task that spins that field up
        for s in scenes:
            if s.name in need and need[s.name] not in spun_up:
                key = f"dnsdem-spinup-{need[s.name].stem}"
                spun_up[need[s.name]] = client.submit(spin_up, s, threads, key=key)
        futures = {
            client.submit(
                _run_after,
                spun_up.get(need.get(s.name)),
                s,
                work,
                data_dir,
                threads,
                False,
                key=f"dnsdem-refresh-{s.name}",
            ): s.name
            for s in scenes
        }
        for future in as_completed(futures):
            name = futures[future]
            try:
                yield name, future.result()
            except (RuntimeError, ValueError) as exc:
                yield name, exc


def main(argv: list[str] | None = None) -> int:
    p = _Parser(prog="python -m validation refresh", description=__doc__.splitlines()[0])
    p.add_argument("scenes", nargs="*", help="scene names (see --list)")
    p.add_argument("--list", action="store_true", help="list the matrix and its status")
    p.add_argument("--all", action="store_true", help="every scene not committed yet")
    p.add_argument("--threads", type=int, default=1, help="FFTW/numba threads (default 1)")
    p.add_argument("--work", type=Path, default=Path("output/refresh"), help="run folders")
    p.add_argument("--data", type=Path, default=DATA_DIR, help="committed data folder")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument(
        "--workers",
        type=int,
        default=0,
        help="run the scenes as Dask tasks on a local cluster of this many processes "
        "(default 0: one after another in this process)",
    )
    p.add_argument(
        "--scheduler",
        type=scheduler_address,
        default=None,
        help="run the scenes on the Dask scheduler at tcp://HOST:PORT",
    )
    a = p.parse_args(argv)
    if a.threads < 1:
        p.error(f"--threads must be >= 1, got {a.threads}")
    if a.workers < 0:
        p.error(f"--workers must be >= 0, got {a.workers}")
    if a.list:
        width = max(len(n) for n in SCENES)
        for s in SCENES.values():
            state = "committed" if is_complete(a.data / s.folder) else "missing"
            print(f"{s.name:{width}s} {state:10s} {s.purpose}")
        return 0
    unknown = [n for n in a.scenes if n not in SCENES]
    if unknown:
        p.error(f"unknown scene(s): {', '.join(unknown)} (see --list)")
    names = a.scenes or (
        [n for n, s in SCENES.items() if not is_complete(a.data / s.folder)] if a.all else []
    )
    if not names:
        p.error("name at least one scene, or --all, or --list")
    failed = 0
    for n, out in run_scenes(
        [SCENES[n] for n in names],
        a.work,
        a.data,
        a.threads,
        not a.no_progress,
        workers=a.workers,
        scheduler=a.scheduler,
    ):
        if isinstance(out, Exception):  # dnsdem has printed its own line
            print(f"python -m validation refresh: {out}", file=sys.stderr)
            failed += 1
        else:
            print(f"{n}: committed to {out}")
    return 1 if failed else 0
