"""``smolagg sweep FILE.toml`` (or ``python -m smolagg.sweep FILE.toml``): run a design sweep,
then write its report.

The command is a subcommand of the ``smolagg`` parser (:mod:`smolagg.cli`), which gives every
command the same error handling (one line on stderr, exit code 2, never a traceback), help
format, ``-v`` and logging; this module adds the sweep's options and runs it.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The sweep's arguments, on the ``smolagg sweep`` subparser ``p``."""
    from smolagg.cli import count_type, size_type
    from smolagg.cluster import scheduler_address

    p.add_argument("sweep_file", type=Path, help="sweep file (TOML, SI units)")
    p.add_argument("--out", type=Path, help="sweep directory (default output/<name>)")
    p.add_argument(
        "--workers",
        type=count_type,
        help="0: serial in this process; n: local Dask cluster of n worker processes "
        "(default: one per core)",
    )
    p.add_argument(
        "--scheduler", type=scheduler_address, help="use the Dask scheduler at tcp://HOST:PORT"
    )
    p.add_argument(
        "--batch-size", type=size_type, help="design points per task (default: >= 0.1 s of work)"
    )
    p.add_argument("--restart", action="store_true", help="discard earlier results in --out")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-report", action="store_true", help="skip the analysis and plots")
    p.add_argument("--report-only", action="store_true", help="only (re)write the report of --out")
    p.add_argument(  # also after the file, as `smolagg -v` before the command
        "-v",
        "--verbose",
        action="store_true",
        default=argparse.SUPPRESS,
        help="log the sweep's steps",
    )


def run_command(args: argparse.Namespace) -> int:
    """Run ``smolagg sweep`` with the parsed ``args``; return the exit code (130 when
    interrupted: the same command resumes)."""
    try:
        return _run(args)
    except KeyboardInterrupt:
        sys.stderr.write("smolagg sweep: interrupted; run the same command again to resume\n")
        return 130


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m smolagg.sweep ARGS`` = ``smolagg sweep ARGS``; returns the exit code."""
    from smolagg.cli import main as smolagg_main

    return smolagg_main(["sweep", *(sys.argv[1:] if argv is None else argv)])


def _run(args: argparse.Namespace) -> int:
    from smolagg.sweep.engine import run_sweep
    from smolagg.sweep.report import write_report
    from smolagg.sweep.spec import SweepSpec
    from smolagg.sweep.store import SweepStore

    if args.scheduler is not None and args.workers is not None:
        raise ValueError("--scheduler and --workers exclude each other")
    if args.report_only and args.restart:
        raise ValueError("--report-only and --restart exclude each other")
    spec = SweepSpec.from_toml(args.sweep_file)
    out = args.out if args.out is not None else Path("output") / spec.name
    store = SweepStore(out)
    if not args.report_only:
        run = run_sweep(
            spec,
            out,
            workers=args.workers,
            scheduler=args.scheduler,
            batch_size=args.batch_size,
            progress=not args.no_progress,
            restart=args.restart,
            source=args.sweep_file,
        )
        rate = len(run.computed_ids) / run.wall_time if run.wall_time > 0 else float("nan")
        if not run.computed_ids:
            print(f"{spec.name}: all {run.n_points} points already done -> {out}")
        else:
            print(
                f"{spec.name}: {len(run.computed_ids)} points computed, "
                f"{len(run.skipped_ids)} already done, {run.n_failed} failed; {run.n_tasks} "
                f"tasks of {run.batch_size} points on {run.executor}; {rate:.1f} points/s "
                f"-> {out}"
            )
    elif store.manifest().get("fingerprint") != spec.fingerprint():
        raise ValueError(f"{out} holds no results of this sweep file")
    if not args.no_report:
        results = store.results()
        paths = write_report(spec, results, out)
        print(f"report: {paths['summary']}")
    return 0
