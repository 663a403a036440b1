"""The Markdown tables natmo writes (the demo's and the bench's ``summary.md``, ``report.md``).

A cell's ``|`` is escaped (``\\|``), so a header such as ``peak |L|`` stays one cell and every row
has as many cells as the header; :func:`split_row` and :func:`tables` read them back (the report's
HTML and the tests use them).
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from typing import Any

__all__ = ["cell", "row", "rule", "table", "split_row", "tables"]

_UNESCAPED_PIPE = re.compile(r"(?<!\\)\|")


def cell(value: Any) -> str:
    """One cell's text: ``|`` escaped, line breaks as spaces."""
    return " ".join(str(value).split("\n")).replace("\\|", "|").replace("|", "\\|")


def row(cells: Iterable[Any]) -> str:
    """A table row: ``| a | b |`` with every cell escaped."""
    return "| " + " | ".join(cell(c) for c in cells) + " |"


def rule(n: int) -> str:
    """The delimiter row under a header of ``n`` cells."""
    return "|" + "---|" * n


def table(header: Iterable[Any], rows: Iterable[Iterable[Any]]) -> list[str]:
    """A whole table's lines: header, delimiter, rows."""
    header = list(header)
    return [row(header), rule(len(header)), *(row(r) for r in rows)]


def split_row(line: str) -> list[str]:
    """The cells of a table row, unescaped (``\\|`` -> ``|``)."""
    text = line.strip()
    text = text[1:] if text.startswith("|") else text
    text = text[:-1] if text.endswith("|") and not text.endswith("\\|") else text
    return [c.strip().replace("\\|", "|") for c in _UNESCAPED_PIPE.split(text)]


def tables(text: str) -> list[list[list[str]]]:
    """Every table of a Markdown text (runs of lines starting with ``|``), as rows of cells; the
    delimiter row is kept (its cells are ``---``)."""
    found: list[list[list[str]]] = []
    current: list[list[str]] = []
    for line in [*text.splitlines(), ""]:
        if line.lstrip().startswith("|"):
            current.append(split_row(line))
        elif current:
            found.append(current)
            current = []
    return found
