"""What every reproduction case returns: checks with tolerances, a table, figures, text.

A :class:`Check` compares one measured value with its target. ``required`` checks are the
promises the test suite holds the committed data to; the others are the project's open goals
(reported as ``open`` when not met, with the reason in ``note``), so the report shows every
gap without turning a known model error into a red build.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import pandas as pd
from matplotlib.figure import Figure


@dataclass(frozen=True)
class Check:
    """``measured`` against ``target``: relative (|m/t − 1| ≤ tol), absolute (|m − t| ≤ tol)
    or an upper bound (m ≤ tol, target unused)."""

    name: str
    measured: float
    target: float
    tolerance: float
    kind: str = "relative"
    required: bool = True
    note: str = ""

    def __post_init__(self) -> None:
        if self.kind not in ("relative", "absolute", "at-most"):
            raise ValueError(f"kind must be relative, absolute or at-most, got {self.kind!r}")

    @property
    def deviation(self) -> float:
        m, t = float(self.measured), float(self.target)
        if self.kind == "relative":
            return abs(m / t - 1.0) if t != 0 else math.inf
        if self.kind == "absolute":
            return abs(m - t)
        return m

    @property
    def passed(self) -> bool:
        d = self.deviation
        return bool(math.isfinite(d) and d <= self.tolerance)

    @property
    def status(self) -> str:
        if self.passed:
            return "pass"
        return "FAIL" if self.required else "open"

    def describe_target(self) -> str:
        if self.kind == "relative":
            return f"{self.target:.4g} ± {self.tolerance:.0%}"
        if self.kind == "absolute":
            return f"{self.target:.4g} ± {self.tolerance:.3g}"
        return f"≤ {self.tolerance:.3g}"


@dataclass
class CaseResult:
    """A case's outcome: ``name`` (module name), ``title``, checks, tables, figures, text."""

    name: str
    title: str
    checks: list[Check] = field(default_factory=list)
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    figures: dict[str, Figure] = field(default_factory=dict)
    text: str = ""
    run_time: float = 0.0

    @property
    def failed_required(self) -> list[Check]:
        return [c for c in self.checks if c.required and not c.passed]


def markdown_table(frame: pd.DataFrame, float_format: str = "{:.4g}") -> str:
    """A pandas frame as a Markdown table (no index)."""
    cols = list(frame.columns)
    head = (str(c).replace("|", "\\|") for c in cols)
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(cols)]
    for row in frame.itertuples(index=False):
        cells = []
        for v in row:
            if isinstance(v, float):
                cells.append("–" if math.isnan(v) else float_format.format(v))
            else:
                cells.append(str(v).replace("|", "\\|"))  # ⟨|w_r|⟩ inside a cell
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def new_figure(
    ncols: int = 1, width: float = 5.0, height: float = 3.6, nrows: int = 1
) -> tuple[Figure, list]:
    """A backend-free matplotlib Figure with ``nrows`` × ``ncols`` axes (row by row)."""
    fig = Figure(figsize=(width * ncols, height * nrows), layout="constrained")
    axes = [fig.add_subplot(nrows, ncols, i + 1) for i in range(nrows * ncols)]
    return fig, axes
