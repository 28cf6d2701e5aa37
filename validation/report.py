"""The validation report: ``report.md`` with its PNG figures and a self-contained ``report.html``.

Both open with the pass/fail table of every check (case, check, measured, target with its
tolerance, status, note), then one section per case with its text, tables and figures.
``pass``: within tolerance; ``FAIL``: a required check missed (the test suite fails too);
``open``: one of the project's goals not met yet.
"""

from __future__ import annotations

import base64
import html
import io
import math
import re
import time
from pathlib import Path

import pandas as pd

from validation.case import CaseResult, markdown_table
from validation.reference import code_commit


def checks_frame(results: list[CaseResult]) -> pd.DataFrame:
    """One row per check of every case."""
    rows = []
    for r in results:
        for c in r.checks:
            rows.append(
                {
                    "case": r.name,
                    "check": c.name,
                    "measured": c.measured,
                    "target": c.describe_target(),
                    "status": c.status,
                    "note": c.note,
                }
            )
    return pd.DataFrame(rows, columns=["case", "check", "measured", "target", "status", "note"])


def _header(results: list[CaseResult]) -> str:
    checks = checks_frame(results)
    counts = checks["status"].value_counts()
    total = sum(r.run_time for r in results)
    return (
        "# smolagg validation report\n\n"
        f"Generated {time.strftime('%Y-%m-%d %H:%M')} at commit {code_commit()} from the committed "
        f"DNS-DEM data in {total:.1f} s. Checks: {counts.get('pass', 0)} pass, "
        f"{counts.get('open', 0)} open (goals not met yet), {counts.get('FAIL', 0)} FAIL "
        "(required checks).\n\n"
    )


def write_markdown(results: list[CaseResult], out: Path) -> Path:
    """``out/report.md`` with figures as ``out/<case>_<figure>.png`` and tables as CSV."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    parts = [_header(results), "## Pass/fail\n\n", markdown_table(checks_frame(results))]
    for r in results:
        parts.append(f"\n## {r.title}\n\n_case `{r.name}`, {r.run_time:.2f} s_\n\n{r.text}\n")
        for key, fig in r.figures.items():
            name = f"{r.name}_{key}.png"
            fig.savefig(out / name, dpi=110)
            parts.append(f"![{r.name} {key}]({name})\n")
        for key, table in r.tables.items():
            table.to_csv(out / f"{r.name}_{key}.csv", index=False)
    path = out / "report.md"
    path.write_text("".join(parts), encoding="utf-8")
    return path


def write_html(results: list[CaseResult], out: Path) -> Path:
    """``out/report.html``: the same content with every figure embedded (no external files)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    body = [markdown_to_html(_header(results)), "<h2>Pass/fail</h2>", _checks_html(results)]
    for r in results:
        body.append(f"<h2>{html.escape(r.title)}</h2>")
        body.append(f"<p><em>case <code>{r.name}</code>, {r.run_time:.2f} s</em></p>")
        body.append(markdown_to_html(r.text))
        for key, fig in r.figures.items():
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=110)
            data = base64.b64encode(buf.getvalue()).decode("ascii")
            body.append(f'<img alt="{r.name} {key}" src="data:image/png;base64,{data}">')
    page = (
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>smolagg validation</title>"
        "<style>body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}"
        "table{border-collapse:collapse;font-size:12px;margin:0.5em 0}"
        "td,th{border:1px solid #ccc;padding:2px 6px}img{max-width:100%}"
        ".pass{background:#dfd}.open{background:#ffd}.FAIL{background:#fcc}</style></head>"
        "<body>" + "\n".join(body) + "</body></html>"
    )
    path = out / "report.html"
    path.write_text(page, encoding="utf-8")
    return path


def _fmt(v) -> str:
    if isinstance(v, float):
        return "–" if math.isnan(v) else f"{v:.4g}"
    return html.escape(str(v))


def _checks_html(results: list[CaseResult]) -> str:
    f = checks_frame(results)
    head = "".join(f"<th>{c}</th>" for c in f.columns)
    rows = [
        f"<tr class='{row.status}'>" + "".join(f"<td>{_fmt(v)}</td>" for v in row) + "</tr>"
        for row in f.itertuples(index=False)
    ]
    return f"<table><tr>{head}</tr>" + "".join(rows) + "</table>"


def markdown_to_html(text: str) -> str:
    """The small Markdown subset the cases write: headings, pipe tables, paragraphs, `code`."""
    out, para, table = [], [], []

    def inline(s: str) -> str:
        s = html.escape(s)
        s = re.sub(r"`([^`]+)`", r"<code>\1</code>", s)
        return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", s)

    def flush() -> None:
        if para:
            out.append("<p>" + inline(" ".join(para)) + "</p>")
            para.clear()
        if table:
            rows = [r for r in table if not re.fullmatch(r"\|(\s*-+\s*\|)+", r.replace(":", ""))]
            cells = [
                [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", r.strip()[1:-1])]
                for r in rows
            ]
            h = "".join(f"<th>{inline(c)}</th>" for c in cells[0])
            b = "".join(
                "<tr>" + "".join(f"<td>{inline(c)}</td>" for c in r) + "</tr>" for r in cells[1:]
            )
            out.append(f"<table><tr>{h}</tr>{b}</table>")
            table.clear()

    for line in text.splitlines():
        s = line.strip()
        if s.startswith("|"):
            if para:
                flush()
            table.append(s)
            continue
        if table:
            flush()
        m = re.match(r"(#{1,4})\s+(.*)", s)
        if m:
            flush()
            n = len(m.group(1))
            out.append(f"<h{n}>{inline(m.group(2))}</h{n}>")
        elif not s:
            flush()
        else:
            para.append(s)
    flush()
    return "\n".join(out)
