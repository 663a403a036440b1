"""natmo's layers: no module imports a layer above it (statically, and in a fresh interpreter)."""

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
