"""``python -m smolagg.sweep FILE.toml``: run a design sweep, then write its report.

Bad input gives one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from pathlib import Path

log = logging.getLogger("smolagg.sweep")


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr, exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def _count(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {n}")
    return n


def _address(text: str) -> str:
    if not text.startswith(("tcp://", "tls://", "inproc://", "ucx://")) or ":" not in text[6:]:
        raise argparse.ArgumentTypeError(f"expected tcp://HOST:PORT, got {text!r}")
    return text


def build_parser(prog: str = "python -m smolagg.sweep") -> argparse.ArgumentParser:
    p = _Parser(
        prog=prog,
        description="Run a design sweep (grid, Sobol, Latin-hypercube or Saltelli sample) "
        "serially or on Dask; results go to a parquet dataset that a rerun resumes.",
    )
    p.add_argument("sweep_file", type=Path, help="sweep file (TOML, SI units)")
    p.add_argument("--out", type=Path, help="sweep directory (default output/<name>)")
    p.add_argument(
        "--workers",
        type=_count,
        help="0: serial in this process; n: local Dask cluster of n worker processes "
        "(default: one per core)",
    )
    p.add_argument("--scheduler", type=_address, help="use the Dask scheduler at tcp://HOST:PORT")
    p.add_argument(
        "--batch-size", type=_count, help="design points per task (default: >= 0.1 s of work)"
    )
    p.add_argument("--restart", action="store_true", help="discard earlier results in --out")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-report", action="store_true", help="skip the analysis and plots")
    p.add_argument("--report-only", action="store_true", help="only (re)write the report of --out")
    p.add_argument("-v", "--verbose", action="store_true", help="log the sweep's steps")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code (2 for bad input)."""
    args = build_parser().parse_args(argv)
    _configure_logging(args.verbose)
    try:
        return _run(args)
    except KeyboardInterrupt:
        sys.stderr.write("smolagg sweep: interrupted; run the same command again to resume\n")
        return 130
    except (ValueError, OSError, TimeoutError) as exc:
        msg = " ".join(str(exc).split()) or type(exc).__name__
        sys.stderr.write(f"smolagg sweep: error: {msg}\n")
        return 2


class _QuietDask(logging.Filter):
    """Keep Dask's cluster chatter (workers starting, closing, retiring) off the terminal."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not record.name.startswith("distributed") or record.levelno >= logging.ERROR


def _configure_logging(verbose: bool) -> None:
    level = logging.INFO if verbose else logging.WARNING
    handler = logging.StreamHandler(sys.stderr)
    handler.setLevel(level)
    handler.setFormatter(logging.Formatter("%(message)s"))
    if not verbose:
        handler.addFilter(_QuietDask())
    root = logging.getLogger()
    if not root.handlers:  # leave a host application's logging alone
        root.addHandler(handler)
        root.setLevel(level)


def _run(args: argparse.Namespace) -> int:
    from smolagg.sweep.engine import run_sweep
    from smolagg.sweep.report import write_report
    from smolagg.sweep.spec import SweepSpec
    from smolagg.sweep.store import SweepStore

    if args.batch_size == 0:
        raise ValueError("--batch-size must be >= 1")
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
