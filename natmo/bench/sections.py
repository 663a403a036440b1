"""What the report's sections are made of: :class:`Section` (a claim and natmo's finding), the
figures as PNG bytes (:func:`figure_png`, :func:`pyplot`) and the runs of a bench or demo folder
(:func:`read_rows`). :mod:`natmo.bench.report` and :mod:`natmo.bench.naturalness` build on it
(the report re-exports these names).
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from pathlib import Path

from natmo.errors import LibraryError
from natmo.metrics import BENCH_COLUMNS, ResultRow, read_csv

__all__ = ["Section", "figure_png", "pyplot", "read_rows"]


@dataclass
class Section:
    """One claim of the paper and natmo's finding."""

    title: str
    claim: str
    verdict: str  # "reproduced", "not reproduced", "not run"
    body: list[str] = field(default_factory=list)  # Markdown lines (tables, bullet points)
    figures: list[tuple[str, bytes]] = field(default_factory=list)  # (caption, PNG bytes)


def figure_png(fig) -> bytes:
    """A Matplotlib figure as PNG bytes (100 dpi), the figure closed afterwards."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return buf.getvalue()


def pyplot():
    """``matplotlib.pyplot`` on the headless Agg backend (imported on first use: Matplotlib is slow to load)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def read_rows(folder: Path) -> list[ResultRow]:
    """The runs of a bench folder (``results.csv``) or a demo folder (``summary.json``'s ``runs``).

    Raises:
        LibraryError: A file with a missing or unknown column, or a value that does not parse (the
            message names the file, the row and the column); a demo summary that is not JSON or has
            no ``runs`` list.
    """
    if (folder / "results.csv").is_file():
        return read_csv(folder / "results.csv", columns=BENCH_COLUMNS)
    path = folder / "summary.json"
    try:
        runs = json.loads(path.read_bytes()).get("runs")
    except (OSError, ValueError, AttributeError) as exc:
        raise LibraryError(f"{path}: not a natmo demo summary ({exc})") from None
    if not isinstance(runs, list):
        raise LibraryError(f"{path}: no 'runs' list")
    return [ResultRow.from_dict(r, columns=BENCH_COLUMNS, where=f"{path}: runs[{i}]") for i, r in enumerate(runs)]
