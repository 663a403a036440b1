"""Generate the documentation's results from a bench folder: `natmo report`'s output, not typed.

    python docs/scripts/results.py BENCH_DIR --command "natmo bench ladder --seeds 10 --workers 1"

1. Runs ``natmo report --bench BENCH_DIR`` (every section) into ``build/results-report/``.
2. Writes ``docs/results/index.md`` (the whole report under a line that says where it comes from),
   its figures ``docs/results/fig_*.png``, ``docs/results/sections/<section>.md`` (each section's
   text, for the pages that include it) and ``docs/results/summary.md`` (one table: each claim, its
   verdict and the section's own figures, under the same provenance line, and a line per sampler
   of how many runs planned and executed, counted from the bench folder's ``results.csv``).
3. Replaces the README's block between ``<!-- results:begin -->`` and ``<!-- results:end -->``
   with ``summary.md``.

``--command`` is recorded as the command that made the bench folder (the folder does not record
it); the bench run's date is the date of its ``results.csv`` unless ``--date`` says otherwise.
``tests/test_readme.py`` checks that the README's block is ``summary.md``, character for character.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import re
import shutil
import sys
from pathlib import Path

import natmo
from natmo.bench.report import build_report
from natmo.metrics import BENCH_COLUMNS, read_csv

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "docs" / "results"
README = ROOT / "README.md"
BEGIN, END = "<!-- results:begin -->", "<!-- results:end -->"
#: The report's sections, in its order (``natmo.bench.report.build_report``'s makers).
SECTIONS = ("arm", "reaching", "table1", "walking", "climbing", "planner", "naturalness")


def split_sections(report_md: str) -> list[tuple[str, list[str]]]:
    """``report.md`` -> [(title, body lines)] per ``## `` section, in order."""
    out: list[tuple[str, list[str]]] = []
    for line in report_md.splitlines():
        if line.startswith("## "):
            out.append((line[3:].strip(), []))
        elif out:
            out[-1][1].append(line)
    return [(title, _strip(body)) for title, body in out]


def _strip(lines: list[str]) -> list[str]:
    while lines and not lines[0].strip():
        lines = lines[1:]
    while lines and not lines[-1].strip():
        lines = lines[:-1]
    return lines


def _cells(row: str) -> list[str]:
    """The cells of a Markdown table row (``\\|`` is a literal bar inside a cell)."""
    parts = re.split(r"(?<!\\)\|", row.strip())
    return [c.strip() for c in parts[1:-1]]


def key_figures(body: list[str], *, max_rows: int = 3) -> str:
    """A section's own figures in one cell: its bullet lines, else its first table's first rows."""
    bullets = [b[2:].strip() for b in body if b.startswith("- ") and not b.startswith("- frames:")]
    if bullets:
        return "; ".join(bullets)
    table = [line for line in body if line.startswith("|")]
    if len(table) < 3:
        return ""
    header, rows = _cells(table[0]), [_cells(r) for r in table[2:]]
    parts = []
    for row in rows[:max_rows]:
        pairs = ", ".join(f"{h} {v}" for h, v in zip(header[1:], row[1:], strict=False) if h)
        parts.append(f"{row[0] or header[0]}: {pairs}" if row[0] else pairs)
    more = f"; ... ({len(rows) - max_rows} more rows)" if len(rows) > max_rows else ""
    return "; ".join(parts) + more


def verdict_of(body: list[str]) -> str:
    for line in body:
        if line.startswith("**natmo:** "):
            return line[len("**natmo:** ") :].strip()
    return ""


def provenance(command: str, bench_date: str, version: str, bench_name: str) -> str:
    today = dt.datetime.now(dt.UTC).date().isoformat()
    return (
        f"Generated on {today} by `python docs/scripts/results.py`, which runs `natmo report --bench {bench_name}` "
        f"(natmo {version}), from the bench run `{command}` of {bench_date}."
    )


def execution_line(bench: Path) -> str:
    """Per sampler, how many runs planned and how many of their Plans MuJoCo executed successfully
    (the ``success`` and ``validated`` columns of the bench folder's ``results.csv``)."""
    rows = read_csv(bench / "results.csv", columns=BENCH_COLUMNS)
    parts = []
    for sampler in dict.fromkeys(r.sampler for r in rows):
        mine = [r for r in rows if r.sampler == sampler]
        planned = [r for r in mine if r.success]
        executed = sum(bool(r.validated) for r in planned)
        validated = any(r.validated is not None for r in planned)
        tail = f", {executed} of them executed successfully in MuJoCo" if validated else ""
        parts.append(f"`{sampler}` planned {len(planned)} of {len(mine)}{tail}")
    return "In the bench run (its `results.csv`): " + "; ".join(parts) + "."


def summary_md(sections: list[tuple[str, list[str]]], line: str, execution: str) -> str:
    rows = ["| claim (paper) | natmo | figures (from the report) |", "| --- | --- | --- |"]
    for title, body in sections:
        figures = key_figures(body).replace("\\|", "|").replace("|", "\\|")  # every bar escaped once
        rows.append(f"| {title} | {verdict_of(body)} | {figures} |")
    return "\n".join([line, "", *rows, "", execution]) + "\n"


def section_md(body: list[str], prefix: str) -> str:
    """A section's text for a page at the docs' root (its figures under ``results/``)."""
    text = "\n".join(body) + "\n"
    return re.sub(r"\]\((fig_\d+_\d+\.png)\)", rf"]({prefix}\1)", text)


def write_readme(summary: str, readme: Path = README) -> None:
    text = readme.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{readme}: no {BEGIN} ... {END} block")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    readme.write_text(f"{head}{BEGIN}\n{summary}{END}{tail}", encoding="utf-8")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bench", type=Path, help="a natmo bench folder (results.csv, plans/)")
    parser.add_argument("--command", required=True, help="the command that made the bench folder")
    parser.add_argument("--date", help="the bench run's date (default: results.csv's, UTC)")
    parser.add_argument("--quick", action="store_true", help="natmo report --quick (smoke runs only)")
    args = parser.parse_args(argv)

    bench = args.bench.resolve()
    csv = bench / "results.csv"
    if not csv.is_file():
        raise SystemExit(f"{bench}: no results.csv")
    bench_date = args.date or dt.datetime.fromtimestamp(csv.stat().st_mtime, dt.UTC).date().isoformat()
    out = ROOT / "build" / "results-report"
    if out.exists():
        shutil.rmtree(out)
    cwd = os.getcwd()
    os.chdir(bench.parent)  # the report names the folder as given: its own name, not this machine's path
    try:
        build_report(out, bench=bench.name, quick=args.quick)
    finally:
        os.chdir(cwd)
    report = (out / "report.md").read_text(encoding="utf-8")
    sections = split_sections(report)
    if [t for t, _ in sections] and len(sections) != len(SECTIONS):
        raise SystemExit(f"expected {len(SECTIONS)} sections in the report, got {[t for t, _ in sections]}")
    line = provenance(args.command, bench_date, natmo.__version__, bench.name)

    if RESULTS.exists():
        shutil.rmtree(RESULTS)
    (RESULTS / "sections").mkdir(parents=True)
    for png in sorted(out.glob("fig_*.png")):
        shutil.copy2(png, RESULTS / png.name)
    body = report.split("\n", 1)[1]  # the report's own title replaced by the page's
    (RESULTS / "index.md").write_text(f"# Results\n\n{line}\n{body}", encoding="utf-8")
    for name, (_, lines) in zip(SECTIONS, sections, strict=True):
        (RESULTS / "sections" / f"{name}.md").write_text(section_md(lines, "results/"), encoding="utf-8")
    summary = summary_md(sections, line, execution_line(bench))
    (RESULTS / "summary.md").write_text(summary, encoding="utf-8")
    write_readme(summary)
    print(f"wrote {RESULTS.relative_to(ROOT)}/ and the README's results block", file=sys.stderr)


if __name__ == "__main__":
    main()
