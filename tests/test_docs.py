"""Every code block of the documentation (``docs/**/*.md``) runs as written, or says why not.

A page's blocks run in order, in one temporary working folder and (for ``python`` blocks) one
namespace, so that a later block may use an earlier one's files and names:

* ```` ```python ```` blocks are executed;
* ```` ```bash ```` blocks run in ``bash -euo pipefail``, with this interpreter's ``bin/`` first on
  ``PATH`` (the ``natmo`` command of this environment);
* any other block, and a block that must not run, carries a marker on the last non-blank line
  before it: ``<!-- docs-test: output ... -->`` (shell output, a diagram: shown, not run),
  ``<!-- docs-test: skip REASON -->`` (long-running, installs packages, needs a cluster: the reason
  is required), ``<!-- docs-test: file NAME -->`` (the block is written to ``NAME`` in the page's
  folder, for the blocks after it: a suite or terrain file that a command then uses), or
  ``<!-- docs-test: needs MODULE -->`` (runs where MODULE imports, else is skipped, saying so).

A page whose example renders is skipped only where no headless OpenGL backend exists. The
examples bind their own budgets (sample budgets, one seed), so this stays within a few minutes.
The README's blocks follow the same rules (``tests/test_readme.py``).
"""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
FENCE = re.compile(r"^(`{3,})([\w+-]*)\s*$")
MARKER = re.compile(r"^<!-- docs-test: ([a-z]+)\s*(.*?)\s*-->$")
RUNNABLE = {"python", "bash"}
MARKERS = {"output", "skip", "file", "needs"}


@dataclass(frozen=True)
class Block:
    """A fenced code block: where it is, its language, its text and its marker (kind, argument)."""

    where: str
    line: int
    lang: str
    code: str
    marker: tuple[str, str] | None


def code_blocks(text: str, where: str) -> list[Block]:
    """The fenced blocks of a Markdown text, in order (a fence must start at column 0)."""
    blocks: list[Block] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if m is None:
            if lines[i].lstrip().startswith("```"):
                raise AssertionError(f"{where}:{i + 1}: an indented code fence (start fences at column 0)")
            i += 1
            continue
        fence, lang, start = m.group(1), m.group(2), i
        prev = next((lines[k].strip() for k in range(start - 1, -1, -1) if lines[k].strip()), "")
        mk = MARKER.match(prev)
        i += 1
        body = []
        while i < len(lines) and lines[i].rstrip() != fence:
            body.append(lines[i])
            i += 1
        if i == len(lines):
            raise AssertionError(f"{where}:{start + 1}: a code block is not closed")
        blocks.append(Block(where, start + 1, lang, "\n".join(body) + "\n", (mk.group(1), mk.group(2)) if mk else None))
        i += 1
    return blocks


def problems(block: Block) -> list[str]:
    """Why a block breaks the rules (empty: it runs, or is marked with a reason)."""
    at = f"{block.where}:{block.line}"
    if block.marker is None:
        return [] if block.lang in RUNNABLE else [f"{at}: a ```{block.lang or '(no language)'} block without a marker"]
    kind, arg = block.marker
    if kind not in MARKERS:
        return [f"{at}: unknown marker {kind!r} (one of {sorted(MARKERS)})"]
    if kind in ("skip", "file", "needs") and not arg:
        return [f"{at}: '{kind}' needs an argument (a reason, a file name, a module)"]
    if kind == "needs" and block.lang not in RUNNABLE:
        return [f"{at}: 'needs' marks a runnable block, not a ```{block.lang} one"]
    return []


def run_blocks(blocks: list[Block], folder: Path, namespace: dict) -> list[str]:
    """Run the blocks in order in ``folder``; returns why blocks were skipped (a missing module)."""
    from natmo.errors import NatmoError

    skipped = []
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    for b in blocks:
        kind, arg = b.marker or ("", "")
        if kind in ("output", "skip"):
            continue
        if kind == "file":
            (folder / arg).write_text(b.code, encoding="utf-8")
            continue
        if kind == "needs" and importlib.util.find_spec(arg) is None:
            skipped.append(f"{b.where}:{b.line} needs {arg}, which is not installed")
            continue
        if b.lang == "python":
            try:
                exec(compile(b.code, f"{b.where}, python block at line {b.line}", "exec"), namespace)  # noqa: S102
            except NatmoError as exc:
                if type(exc).__name__ == "RenderError" and "no headless OpenGL backend" in str(exc):
                    pytest.skip(f"{b.where}: {exc}")
                raise
        else:
            out = subprocess.run(
                ["bash", "-euo", "pipefail", "-c", b.code],
                cwd=folder,
                env=env,
                capture_output=True,
                text=True,
                timeout=600,
            )
            assert out.returncode == 0, (
                f"{b.where}:{b.line}: exit {out.returncode}\n{b.code}\nstdout:\n{out.stdout[-3000:]}\n"
                f"stderr:\n{out.stderr[-3000:]}"
            )
    return skipped


NOTEBOOK_WORDS = ("this session", "earlier", "pilot", "tried and not kept")
PRIVATE = re.compile(r"\.\./shared|(?-i:DESIGN\.md)|\bissues?\s+#?\d+|\bPR\s*#\d+", re.IGNORECASE)
HEX = re.compile(r"\b[0-9a-f]{7,40}\b")


def _commits() -> list[str] | None:
    """Every commit of the repository (None outside a git checkout)."""
    try:
        out = subprocess.run(["git", "rev-list", "--all"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.split() if out.returncode == 0 else None


COMMITS = _commits()


def private_references(text: str) -> list[str]:
    """What a reader of the repository cannot follow: commit hashes (any token that abbreviates one
    of this repository's commits; outside a checkout, 7-12 or 40 hex digits with a letter and a
    digit), notebook words, and references to the project's private notes and issues."""
    found = []
    for token in set(HEX.findall(text)):
        if COMMITS is not None:
            hit = any(c.startswith(token) for c in COMMITS)
        else:
            hit = (len(token) <= 12 or len(token) == 40) and re.search(r"[a-f]", token) and re.search(r"\d", token)
        if hit:
            found.append(f"commit {token}")
    lower = text.lower()
    found += [f"notebook word {w!r}" for w in NOTEBOOK_WORDS if re.search(rf"\b{w}\b", lower)]
    found += [f"reference {m.group(0)!r}" for m in PRIVATE.finditer(text)]
    return sorted(found)


def runs(block: Block) -> bool:
    """Whether the block is run (where its module, if it names one, is installed)."""
    kind = block.marker[0] if block.marker else None
    return block.lang in RUNNABLE and kind in (None, "needs")


PAGES = sorted(DOCS.rglob("*.md"))
BLOCKS = {
    p.relative_to(ROOT).as_posix(): code_blocks(p.read_text(encoding="utf-8"), p.relative_to(ROOT).as_posix())
    for p in PAGES
}


def test_the_rules_hold_for_every_block():
    assert sum(len(b) for b in BLOCKS.values()) >= 20
    found = [msg for blocks in BLOCKS.values() for b in blocks for msg in problems(b)]
    assert found == []
    # and the rules themselves: a marker binds the block after it, an unmarked text block is refused
    demo = "x\n\n<!-- docs-test: skip slow -->\n\n```bash\nsleep 1000\n```\n\n```text\nout\n```\n"
    demo += "```python\nx = 1\n```\n"
    a, b, c = code_blocks(demo, "demo")
    assert a.marker == ("skip", "slow") and problems(a) == []
    assert b.marker is None and problems(b) == ["demo:9: a ```text block without a marker"]
    assert c.lang == "python" and c.marker is None and problems(c) == []


def test_no_page_carries_a_commit_hash_or_a_private_reference():
    commit = COMMITS[-1][:7] if COMMITS else "0500db4"  # the root commit, or a 7-digit abbreviation
    assert private_references(f"at {commit} we measured, model hash 6d291a00b9707095") == [f"commit {commit}"]
    assert private_references("Earlier, see ../shared/DESIGN.md and issue 18") == [
        "notebook word 'earlier'",
        "reference '../shared'",
        "reference 'DESIGN.md'",
        "reference 'issue 18'",
    ]
    found = {page: private_references(p.read_text(encoding="utf-8")) for page, p in zip(BLOCKS, PAGES, strict=True)}
    for page in found:  # the results pages are natmo report's words, unedited: no commit there either
        if page.startswith("docs/results/"):
            found[page] = [r for r in found[page] if r.startswith("commit")]
    assert {page: refs for page, refs in found.items() if refs} == {}


RUNNABLE_PAGES = [page for page, blocks in BLOCKS.items() if any(runs(b) for b in blocks)]


@pytest.mark.parametrize("page", RUNNABLE_PAGES)
def test_page_examples_run_as_written(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the files an example writes land here
    skipped = run_blocks(BLOCKS[page], tmp_path, {"__name__": "docs_example"})
    if skipped:
        pytest.skip("; ".join(skipped))


def test_the_api_reference_covers_every_module():
    """Each module of the package (its command-line modules aside) has its ``:::`` entry in docs/api/."""
    folders = {"natmo": ROOT / "natmo", "natmo.envs": ROOT / "envs", "natmo.planner": ROOT / "planner"}
    folders["natmo.primitives"] = ROOT / "primitives"
    modules = set()
    for package, folder in folders.items():
        for path in folder.rglob("*.py"):
            rel = path.relative_to(folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            if rel.name != "cli" and not (package == "natmo" and parts[:1] in (["envs"], ["planner"], ["primitives"])):
                modules.add(".".join([package, *parts]))
    documented = set(re.findall(r"(?m)^::: ([\w.]+)$", "".join(p.read_text() for p in (DOCS / "api").glob("*.md"))))
    assert sorted(modules - documented) == [] and sorted(documented - modules) == []
