"""natmo's layers: no module imports a layer above it (statically, and in a fresh interpreter), no
import cycle among natmo's modules (lazy imports included), and no function-local import of natmo's
own modules outside the command-line files (``cli.py``)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# Folder -> the package it installs as (pyproject's package-dir).
FOLDERS = {"natmo": "natmo", "envs": "natmo.envs", "planner": "natmo.planner", "primitives": "natmo.primitives"}
# Rank of each layer: a module may import its own package and lower ranks only.
RANKS = {
    "natmo": 0,  # natmo/__init__, errors, io, checks, metrics, parallel
    "natmo.robot": 1,
    "natmo.world": 2,
    "natmo.primitives": 3,
    "natmo.envs": 3,
    "natmo.planner": 4,  # the planner loads the primitive library
    "natmo.bench": 5,
    "natmo.rl": 5,
    "natmo.cli": 5,
}


def layer(module: str) -> str:
    """The layer a dotted ``natmo...`` module name belongs to."""
    parts = module.split(".")
    name = ".".join(parts[:2])
    return name if name in RANKS else "natmo"


def library_modules():
    for folder, package in FOLDERS.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT / folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            yield path, ".".join([package, *parts])


def natmo_imports(path: Path, module: str) -> set[str]:
    """Every natmo module ``path`` imports, at top level or inside a function."""
    found: set[str] = set()
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == "natmo")
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(
                    package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else [])
                )
            if base.split(".")[0] != "natmo":
                continue
            found.add(base)
            found.update(f"{base}.{a.name}" for a in node.names)  # from natmo import world: natmo.world
    return found


def test_the_layer_map_covers_every_package():
    packages = {layer(m) for _, m in library_modules()}
    assert packages == set(RANKS), packages ^ set(RANKS)


def test_no_module_imports_a_layer_above_it():
    bad = []
    for path, module in library_modules():
        own = layer(module)
        for imported in natmo_imports(path, module):
            other = layer(imported)
            if other != own and RANKS[other] >= RANKS[own]:
                bad.append(f"{path.relative_to(ROOT)} ({own}) imports {imported} ({other})")
    assert not bad, "\n".join(bad)


def test_the_checker_sees_lazy_and_relative_imports(tmp_path):
    path = tmp_path / "mod.py"
    path.write_text(
        "def f():\n    from natmo.planner import plan_sequence\nfrom . import terrain\nfrom natmo import envs\n"
    )
    assert natmo_imports(path, "natmo.world.mod") == {
        "natmo.planner",
        "natmo.planner.plan_sequence",
        "natmo.world",
        "natmo.world.terrain",
        "natmo",
        "natmo.envs",
    }


def _resolve(node: ast.ImportFrom, module: str, path: Path) -> str:
    """The absolute name of the module an ``ImportFrom`` reads from (relative imports resolved)."""
    if not node.level:
        return node.module or ""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    parts = package.split(".")
    return ".".join(parts[: len(parts) - node.level + 1] + ([node.module] if node.module else []))


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    """The ids of the nodes under ``if TYPE_CHECKING:`` (annotations only: never executed)."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            out.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    return out


def import_edges(path: Path, module: str, modules: set[str]) -> set[str]:
    """The natmo modules (of ``modules``) that ``path`` imports when it runs, at top level or inside a
    function: each import names the deepest module of ``modules`` it reaches (``from natmo.world
    import plan`` reaches ``natmo.world.plan``, ``from natmo.world import Plan`` the package
    ``natmo.world``); imports under ``if TYPE_CHECKING:`` are left out."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = _type_checking_nodes(tree)
    names: list[str] = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            names.extend(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(node, module, path)
            names.extend(f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names)
    out = set()
    for name in names:
        while name and name not in modules:
            name = name.rpartition(".")[0]
        if name and name != module:
            out.add(name)
    return out


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import cycles of ``graph`` (module -> the modules it imports): its strongly connected
    components of more than one module, and the modules that import themselves (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1 or v in graph.get(v, ()):
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def import_graph() -> dict[str, set[str]]:
    """Module -> the natmo modules it imports, over the whole library."""
    mods = dict((m, p) for p, m in library_modules())
    return {m: import_edges(p, m, set(mods)) for m, p in mods.items()}


def test_no_import_cycle_among_modules():
    found = cycles(import_graph())
    assert not found, "import cycles (lazy imports included):\n" + "\n".join(" <-> ".join(c) for c in found)


def test_the_cycle_finder_finds_a_cycle_through_a_lazy_import(tmp_path):
    (tmp_path / "a.py").write_text("from natmo.x.b import f\n")
    (tmp_path / "b.py").write_text("def f():\n    from natmo.x import a\n")
    (tmp_path / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from natmo.x import a\n")
    modules = {"natmo.x", "natmo.x.a", "natmo.x.b", "natmo.x.c"}
    graph = {f"natmo.x.{n}": import_edges(tmp_path / f"{n}.py", f"natmo.x.{n}", modules) for n in "abc"}
    assert graph == {"natmo.x.a": {"natmo.x.b"}, "natmo.x.b": {"natmo.x.a"}, "natmo.x.c": set()}
    assert cycles(graph) == [["natmo.x.a", "natmo.x.b"]]
    assert cycles({"p": {"q"}, "q": {"r"}, "r": set()}) == []


def function_local_imports(path: Path, module: str) -> list[str]:
    """``line: statement`` of every import of a natmo module inside a function of ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = []
    for fn in ast.walk(tree):
        if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        for node in ast.walk(fn):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [_resolve(node, module, path)]
            else:
                continue
            if any(n.split(".")[0] == "natmo" for n in names):
                out.append(f"{node.lineno}: {ast.unparse(node)}")
    return sorted(set(out), key=lambda s: int(s.split(":")[0]))


def test_no_function_local_import_of_natmo_outside_the_cli_files():
    bad = []
    for path, module in library_modules():
        if path.name == "cli.py":  # a command imports what it runs when it runs (a fast --help)
            continue
        bad.extend(f"{path.relative_to(ROOT)}:{line}" for line in function_local_imports(path, module))
    assert not bad, "import these at the module's top (move shared code down to break a cycle):\n" + "\n".join(bad)


def test_the_local_import_finder_sees_nested_and_relative_imports(tmp_path):
    path = tmp_path / "mod.py"
    path.write_text(
        "import numpy\nfrom natmo import io\n"
        "def f():\n    import json\n    if True:\n        from . import plan\n"
        "class C:\n    def g(self):\n        import natmo.robot\n"
    )
    assert function_local_imports(path, "natmo.world.mod") == ["6: from . import plan", "9: import natmo.robot"]


def loaded(code: str) -> set[str]:
    """Top-level packages loaded after running ``code`` in a fresh interpreter."""
    out = subprocess.run(
        [
            sys.executable,
            "-c",
            f"{code}\nimport sys\nprint(' '.join(sorted({{m.split('.')[0] for m in sys.modules}})))",
        ],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROOT,
    )
    return set(out.stdout.split())


@pytest.mark.parametrize(
    ("code", "banned"),
    [
        ("import natmo", {"gymnasium", "ompl", "mujoco", "pinocchio"}),
        ("import natmo.robot", {"gymnasium", "ompl"}),
        ("import natmo.world", {"gymnasium", "ompl"}),
        ("import natmo.primitives", {"gymnasium", "ompl"}),
        ("import natmo.envs", {"ompl"}),
    ],
)
def test_importing_a_layer_loads_nothing_above_it(code, banned):
    assert not loaded(code) & banned


def test_an_env_and_a_plan_file_run_without_ompl(tmp_path):
    code = (
        "import gymnasium, natmo.envs\n"
        "from natmo.world import load_terrain\n"
        "from natmo.world.validity import StepValidity\n"
        "env = gymnasium.make('natmo/FlatWalk-v0'); env.reset(seed=0); env.step(env.action_space.sample())\n"
        "assert len(load_terrain('ladder', seed=3).fingerprint) == 16\n"
    )
    mods = loaded(code)
    assert "mujoco" in mods and "gymnasium" in mods  # it did run
    assert "ompl" not in mods


def test_no_library_function_is_over_80_lines():
    long = []
    for path, module in library_modules():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.end_lineno - node.lineno >= 80:
                long.append(f"{module}.{node.name} ({node.end_lineno - node.lineno + 1} lines)")
    assert not long, long
