"""The README's Python examples run as written: every ```python block, a section's blocks in order in
one fresh namespace (a later block may use an earlier one's names), in a temporary working folder.

The examples bind their own budgets (a planning example states its sample budget), so this stays
short; an example that renders is skipped only where no headless OpenGL backend exists.
"""

from __future__ import annotations

from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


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


SECTIONS = python_blocks(README.read_text(encoding="utf-8"))


def test_the_extraction_finds_every_example():
    text = README.read_text(encoding="utf-8")
    assert sum(len(b) for b in SECTIONS.values()) == text.count("\n```python\n") >= 3
    assert python_blocks("## A\n```python\nx = 1\n```\n## B\n```python\ny = 2\n```\n```python\nz = y\n```\n") == {
        "A": ["x = 1\n"],
        "B": ["y = 2\n", "z = y\n"],
    }


@pytest.mark.parametrize("title", list(SECTIONS))
def test_readme_example_runs_as_written(title, tmp_path, monkeypatch):
    from natmo.errors import NatmoError

    monkeypatch.chdir(tmp_path)  # the files an example writes land here
    namespace: dict = {"__name__": "readme_example"}
    for k, code in enumerate(SECTIONS[title]):
        try:
            exec(compile(code, f"README.md, {title}, python block {k + 1}", "exec"), namespace)  # noqa: S102
        except NatmoError as exc:
            if type(exc).__name__ == "RenderError" and "no headless OpenGL backend" in str(exc):
                pytest.skip(f"{title}: {exc}")
            raise
