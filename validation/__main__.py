"""``python -m validation [--out DIR]``: run every reproduction case and write a report."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
import time
from pathlib import Path

import validation.cases as cases


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m validation", description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("output/validation"))
    parser.add_argument("cases", nargs="*", help="case names (default: all)")
    args = parser.parse_args(argv)
    names = [m.name for m in pkgutil.iter_modules(cases.__path__)]
    if args.cases:
        unknown = sorted(set(args.cases) - set(names))
        if unknown:
            sys.stderr.write(f"validation: error: unknown case(s): {', '.join(unknown)}\n")
            return 2
        names = args.cases
    parts = ["# smolagg validation report", ""]
    for name in names:
        mod = importlib.import_module(f"validation.cases.{name}")
        start = time.perf_counter()
        frame = mod.run()
        elapsed = time.perf_counter() - start
        parts.append(mod.report(frame))
        parts.append(f"_{name}: {elapsed:.2f} s_\n")
        args.out.mkdir(parents=True, exist_ok=True)
        frame.to_csv(args.out / f"{name}.csv", index=False)
    report = "\n".join(parts)
    (args.out / "report.md").write_text(report, encoding="utf-8")
    print(report)
    print(f"written to {args.out / 'report.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
