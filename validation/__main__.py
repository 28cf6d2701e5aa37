"""``python -m validation``: rebuild the validation report from the committed DNS-DEM data.

    python -m validation [report] [--out DIR] [--fast] [CASE ...]   # report.md + report.html
    python -m validation cases                                        # list the cases
    python -m validation refresh [SCENE ...] [--list]                 # (re)run reference scenes
    python -m validation calibrate                                    # refit the kernel calibration
    python -m validation ship                                         # region + errors for smolagg

Exit code 0 when every required check passes, 1 when one fails, 2 on bad input.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from validation.cases import case_names, load_case


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit code 2
        sys.stderr.write(f"validation: error: {message}\n")
        raise SystemExit(2)


def _report(argv: list[str]) -> int:
    p = _Parser(prog="python -m validation report", description="write the validation report")
    p.add_argument("--out", type=Path, default=Path("output/validation"), help="output folder")
    p.add_argument("--fast", action="store_true", help="the cases' fast settings (as the tests)")
    p.add_argument(
        "cases", nargs="*", help=f"case names (default: all of {', '.join(case_names())})"
    )
    a = p.parse_args(argv)
    names = a.cases or case_names()
    unknown = sorted(set(names) - set(case_names()))
    if unknown:
        p.error(f"unknown case(s): {', '.join(unknown)} (choose from {', '.join(case_names())})")
    from validation.report import checks_frame, write_html, write_markdown

    results = []
    for name in names:
        mod = load_case(name)
        start = time.perf_counter()
        result = mod.run(mod.Settings(fast=a.fast))
        result.run_time = time.perf_counter() - start
        results.append(result)
        bad = len(result.failed_required)
        print(f"{name}: {len(result.checks)} checks, {bad} failed, {result.run_time:.1f} s")
    md = write_markdown(results, a.out)
    page = write_html(results, a.out)
    checks = checks_frame(results)
    print(checks.to_string(index=False, max_colwidth=70))
    print(f"written {md} and {page}")
    return 1 if (checks["status"] == "FAIL").any() else 0


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] == "cases":
        print("\n".join(case_names()))
        return 0
    if args and args[0] == "refresh":
        from validation.refresh import main as refresh_main

        return refresh_main(args[1:])
    if args and args[0] == "calibrate":
        from validation.calibration import main as calibrate_main

        return calibrate_main(args[1:])
    if args and args[0] == "ship":
        from validation.ship import main as ship_main

        return ship_main(args[1:])
    if args and args[0] == "report":
        args = args[1:]
    return _report(args)


if __name__ == "__main__":
    raise SystemExit(main())
