"""The README: its Python examples run as written, its first block is the two commands CI runs, its
results table is the generated one, and it is short and says nothing a reader cannot follow.

Every ```python block runs, a section's blocks in order in one fresh namespace (a later block may
use an earlier one's names), in a temporary working folder. The examples bind their own budgets
(a planning example states its sample budget), so this stays short; an example that renders is
skipped only where no headless OpenGL backend exists; a block marked ``<!-- docs-test: file NAME -->``
is written to ``NAME`` in that folder first. Every other block but the first (the setup
commands, which ``.ci/run`` runs) carries a ``<!-- docs-test: ... -->`` marker, as the
documentation's blocks do (``tests/test_docs.py``).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from tests.test_docs import code_blocks, private_references, problems

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
SUMMARY = ROOT / "docs" / "results" / "summary.md"
COMMAND_1 = "python3 -m venv .venv && .venv/bin/pip install -q -e . && .venv/bin/natmo demo"
COMMAND_2 = "python3 -m venv .venv && .venv/bin/pip install -q -e '.[test]' && .venv/bin/python -m pytest -q"
MAX_LINES = 300


def python_blocks(text: str) -> dict[str, list[str]]:
    """Section title (``## ...``) -> the ```python blocks in it, in order."""
    found: dict[str, list[str]] = {}
    title, block = "", None
    for line in text.splitlines():
        if block is not None:
            if line.startswith("```"):
                found.setdefault(title, []).append("\n".join(block) + "\n")
                block = None
            else:
                block.append(line)
        elif line.startswith("```python"):
            block = []
        elif line.startswith("## "):
            title = line[3:].strip()
    assert block is None, f"README.md: a ```python block in {title!r} is not closed"
    return found


TEXT = README.read_text(encoding="utf-8")
SECTIONS = python_blocks(TEXT)


def test_the_extraction_finds_every_example():
    assert sum(len(b) for b in SECTIONS.values()) == TEXT.count("\n```python\n") >= 3
    assert python_blocks("## A\n```python\nx = 1\n```\n## B\n```python\ny = 2\n```\n```python\nz = y\n```\n") == {
        "A": ["x = 1\n"],
        "B": ["y = 2\n", "z = y\n"],
    }


def test_the_readme_starts_with_the_two_commands_ci_runs():
    first = code_blocks(TEXT, "README.md")[0]
    lines = first.code.splitlines()
    assert first.lang == "bash" and len(lines) == 4
    assert lines[0].startswith("# 1. set up and run the main job") and lines[1] == COMMAND_1
    assert lines[2] == "# 2. set up and run the tests" and lines[3] == COMMAND_2
    assert TEXT.index("```bash") < TEXT.index("\n## ")  # before any section: the first thing a reader runs
    # what .ci/run extracts, as it extracts it
    grep = "grep -A1 '^# 2\\. set up and run the tests' README.md | tail -n 1"
    out = subprocess.run(["bash", "-c", grep], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == COMMAND_2
    assert grep in (ROOT / ".ci" / "run").read_text(encoding="utf-8")


def test_every_other_block_runs_or_is_marked():
    blocks = code_blocks(TEXT, "README.md")[1:]
    assert [msg for b in blocks for msg in problems(b)] == []
    assert all(b.lang == "python" or b.marker for b in blocks)  # the README runs no shell command itself


def test_the_readme_is_short_and_says_nothing_a_reader_cannot_follow():
    assert len(TEXT.splitlines()) <= MAX_LINES
    assert private_references(TEXT) == []
    written = TEXT.split("<!-- results:begin -->")[0] + TEXT.split("<!-- results:end -->")[1]  # not the generated block
    assert max(len(line) for line in written.splitlines()) <= 200


def test_the_results_table_is_the_generated_one():
    begin, end = "<!-- results:begin -->\n", "<!-- results:end -->"
    assert TEXT.count(begin) == 1 and TEXT.count(end) == 1
    block = TEXT.split(begin, 1)[1].split(end, 1)[0]
    assert block == SUMMARY.read_text(encoding="utf-8"), "run docs/scripts/results.py (do not edit the table)"
    assert block.startswith("Generated on ") and "natmo report --bench" in block and "| claim (paper) |" in block


def test_the_readme_links_resolve():
    import re

    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", TEXT):
        if not target.startswith(("http://", "https://")):
            assert (ROOT / target).exists(), target


@pytest.mark.parametrize("title", list(SECTIONS))
def test_readme_example_runs_as_written(title, tmp_path, monkeypatch):
    from natmo.errors import NatmoError

    monkeypatch.chdir(tmp_path)  # the files an example writes land here
    for block in code_blocks(TEXT, "README.md"):  # the files the examples read (a terrain written out)
        if block.marker and block.marker[0] == "file":
            (tmp_path / block.marker[1]).write_text(block.code, encoding="utf-8")
    namespace: dict = {"__name__": "readme_example"}
    for k, code in enumerate(SECTIONS[title]):
        try:
            exec(compile(code, f"README.md, {title}, python block {k + 1}", "exec"), namespace)  # noqa: S102
        except NatmoError as exc:
            if type(exc).__name__ == "RenderError" and "no headless OpenGL backend" in str(exc):
                pytest.skip(f"{title}: {exc}")
            raise
