"""natmo's code structure: no module uses another module's private (underscore) names, and no class
or file of the library grows past a size limit.

Both checks parse the library's source with ``ast`` (nothing is imported). The library is every
module of natmo/, envs/, planner/ and primitives/ (pyproject's ``package-dir`` maps the folders to
``natmo``, ``natmo.envs``, ``natmo.planner``, ``natmo.primitives``).
"""

from __future__ import annotations

import ast
import textwrap
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {"natmo": "natmo", "envs": "natmo.envs", "planner": "natmo.planner", "primitives": "natmo.primitives"}

MAX_CLASS_LINES = 300
MAX_FILE_LINES = 600

# Private names allowed across a module boundary: none. Make the helper public in the module that
# owns it instead (the test also fails on entries that have gone stale).
PRIVATE_NAME_ALLOWLIST: set[tuple[str, str]] = set()

# Files and classes over the size limits that others own right now (being edited elsewhere): not
# split here. Everything else of the library must stay within the limits.
SIZE_ALLOWLIST_FILES: set[str] = set()  # e.g. {"envs/x.py"} while a file is being split
SIZE_ALLOWLIST_FOLDERS: tuple[str, ...] = ()  # e.g. ("primitives/",) while a folder is being reworked

# Underscore attributes that are public API of the standard library (namedtuple's methods, the
# process-exit call of a forked worker) and may be used anywhere.
PUBLIC_UNDERSCORE_ATTRIBUTES = {"_replace", "_asdict", "_fields", "_make", "_field_defaults", "_exit"}


def library_modules() -> Iterator[tuple[Path, str]]:
    """(path, dotted module name) of every module of the library."""
    for folder, package in FOLDERS.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT / folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            yield path, ".".join([package, *parts])


def _is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _resolve(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    """The absolute name of the module an ``ImportFrom`` reads from."""
    if not node.level:
        return node.module or ""
    package = module if is_package else module.rpartition(".")[0]
    parts = package.split(".")
    parts = parts[: len(parts) - node.level + 1]
    return ".".join(parts + ([node.module] if node.module else []))


def defined_names(tree: ast.AST) -> set[str]:
    """Every name a module defines: functions, classes, assigned names and attributes, parameters,
    ``__slots__`` entries (the names its own ``obj._name`` accesses may use)."""
    names: set[str] = set()

    def target(t: ast.AST) -> None:
        if isinstance(t, ast.Name):
            names.add(t.id)
        elif isinstance(t, ast.Attribute):
            names.add(t.attr)
        elif isinstance(t, ast.Tuple | ast.List):
            for e in t.elts:
                target(e)
        elif isinstance(t, ast.Starred):
            target(t.value)

    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            for t in node.targets:
                target(t)
            if any(isinstance(t, ast.Name) and t.id == "__slots__" for t in node.targets):
                for e in ast.walk(node.value):
                    if isinstance(e, ast.Constant) and isinstance(e.value, str):
                        names.add(e.value)
        elif isinstance(node, ast.AnnAssign | ast.AugAssign | ast.NamedExpr):
            target(node.target)
        elif isinstance(node, ast.For | ast.AsyncFor | ast.comprehension):
            target(node.target)
        elif isinstance(node, ast.withitem) and node.optional_vars is not None:
            target(node.optional_vars)
        elif isinstance(node, ast.arg):
            names.add(node.arg)
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "setattr":
            if len(node.args) >= 2 and isinstance(node.args[1], ast.Constant) and isinstance(node.args[1].value, str):
                names.add(node.args[1].value)
    return names


def private_name_uses(source: str, module: str, is_package: bool = False) -> list[str]:
    """What a module's source uses of other modules' private names, one line each:

    * ``import _y from M`` for ``from M import _y`` (``as`` aliases included: the imported name counts);
    * ``import M`` for ``import a._b`` (a private module of another package);
    * ``attribute ._y (line N)`` for an ``obj._y`` (or ``getattr(obj, "_y")``) whose name the module
      does not define itself: a private attribute of an object of another module.
    """
    tree = ast.parse(source)
    own = defined_names(tree)
    out: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            source_module = _resolve(node, module, is_package)
            if source_module == "__future__":
                continue
            if any(_is_private(p) for p in source_module.split(".")):
                out.append(f"import {source_module}")
            for alias in node.names:
                if _is_private(alias.name):
                    out.append(f"import {alias.name} from {source_module}")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if any(_is_private(p) for p in alias.name.split(".")):
                    out.append(f"import {alias.name}")
        elif isinstance(node, ast.Attribute):
            name = node.attr
            if _is_private(name) and name not in own and name not in PUBLIC_UNDERSCORE_ATTRIBUTES:
                out.append(f"attribute .{name} (line {node.lineno})")
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            if node.func.id in ("getattr", "hasattr", "setattr", "delattr") and len(node.args) >= 2:
                arg = node.args[1]
                if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                    name = arg.value
                    if _is_private(name) and name not in own:
                        out.append(f"attribute .{name} (line {node.lineno})")
    return out


def test_the_checker_sees_every_kind_of_private_use():
    src = textwrap.dedent(
        """
        from natmo.envs.report import _plt, public
        from .wbc import _shrunk as shrunk
        from . import _hidden
        import natmo.robot._impl as impl
        from natmo.robot import model

        class Mine:
            def __init__(self, robot):
                self._own = 1
                self._other = robot._mj_vadr
                getattr(robot, "_secret")

            def _helper(self):
                return self._own + self._helper() + model._internal
        """
    )
    uses = private_name_uses(src, "natmo.envs.base")
    assert uses[:4] == [
        "import _plt from natmo.envs.report",
        "import _shrunk from natmo.envs.wbc",
        "import _hidden from natmo.envs",
        "import natmo.robot._impl",
    ]
    assert sorted(uses[4:]) == sorted(
        ["attribute ._mj_vadr (line 11)", "attribute ._secret (line 12)", "attribute ._internal (line 15)"]
    )
    # relative imports resolve against the package of an __init__ module
    assert private_name_uses("from .x import _y\n", "natmo.envs", is_package=True) == ["import _y from natmo.envs.x"]
    assert private_name_uses("from __future__ import annotations\nx = (1,)._replace\n", "natmo.x") == []


def test_no_module_uses_another_modules_private_names():
    found = set()
    for path, module in library_modules():
        rel = path.relative_to(ROOT).as_posix()
        for use in private_name_uses(path.read_text(encoding="utf-8"), module, path.name == "__init__.py"):
            found.add((rel, use))
    bad = sorted(found - PRIVATE_NAME_ALLOWLIST)
    assert not bad, "private names used across modules:\n" + "\n".join(f"{p}: {u}" for p, u in bad)
    stale = sorted(PRIVATE_NAME_ALLOWLIST - found)
    assert not stale, f"allowlisted uses that are gone (remove them from the allowlist): {stale}"


def _size_allowed(rel: str) -> bool:
    return rel in SIZE_ALLOWLIST_FILES or rel.startswith(SIZE_ALLOWLIST_FOLDERS)


def oversized(source: str, *, max_class: int = MAX_CLASS_LINES, max_file: int = MAX_FILE_LINES) -> list[str]:
    """The file (if over ``max_file`` physical lines) and its classes (if over ``max_class``, decorators
    included), one line each."""
    out = []
    n = len(source.splitlines())
    if n > max_file:
        out.append(f"file: {n} lines > {max_file}")
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ClassDef):
            first = min([node.lineno] + [d.lineno for d in node.decorator_list])
            size = node.end_lineno - first + 1
            if size > max_class:
                out.append(f"class {node.name}: {size} lines > {max_class}")
    return out


def test_the_size_check_counts_physical_lines():
    body = "\n".join(f"    x{i} = {i}" for i in range(5))
    src = f"import os\n\n@dataclass\nclass A:\n{body}\n\n\nclass B:\n    pass\n"
    assert oversized(src, max_class=7, max_file=100) == []  # class A: its decorator to its last line
    assert oversized(src, max_class=6, max_file=8) == ["file: 13 lines > 8", "class A: 7 lines > 6"]


def test_no_class_or_file_of_the_library_is_over_the_size_limits():
    bad = []
    for path, _ in library_modules():
        rel = path.relative_to(ROOT).as_posix()
        if _size_allowed(rel):
            continue
        bad.extend(f"{rel}: {o}" for o in oversized(path.read_text(encoding="utf-8")))
    assert not bad, "split these (or their classes):\n" + "\n".join(bad)


def test_the_size_allowlist_names_existing_files():
    gone = [rel for rel in sorted(SIZE_ALLOWLIST_FILES) if not (ROOT / rel).is_file()]
    assert not gone, f"{gone} are gone: remove them from SIZE_ALLOWLIST_FILES"


# ------------------------------------------------------------------ the robot's scratch Pinocchio data
def robot_data_reads(source: str) -> list[str]:
    """``line: expression`` of every read of a robot's ``.data`` (``robot.data``, ``self.robot.data``,
    ``problem.robot.data``: an object named ``robot`` or ending in ``.robot``)."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Attribute) and node.attr == "data":
            owner = ast.unparse(node.value)
            if owner == "robot" or owner.endswith(".robot"):
                out.append((node.lineno, f"{node.lineno}: {ast.unparse(node)}"))
    return [text for _, text in sorted(out)]


def test_the_robot_data_check_sees_a_robots_data_only():
    src = "a = robot.data.com\nb = self.robot.data\nc = self.data\nd = env.unwrapped.data\ne = wbc.data\n"
    assert robot_data_reads(src) == ["1: robot.data", "2: self.robot.data"]


def test_the_robots_scratch_data_is_read_only_in_natmo_robot():
    """``Robot.data`` is natmo.robot's scratch: a computation elsewhere owns its Pinocchio data
    (``robot.model.createData()``, held by the object that computes) or calls natmo.robot."""
    paths = [p for p, _ in library_modules() if not p.is_relative_to(ROOT / "natmo" / "robot")]
    paths += sorted((ROOT / "tests").glob("*.py")) + sorted((ROOT / "benchmarks").glob("*.py"))
    paths += sorted((ROOT / "docs" / "scripts").glob("*.py"))
    bad = [
        f"{p.relative_to(ROOT)}:{r}"
        for p in paths
        if p.name != "test_structure.py"
        for r in robot_data_reads(p.read_text(encoding="utf-8"))
    ]
    assert not bad, "\n".join(bad)


# ------------------------------------------------------------- the robot's shared work configuration
# Files outside natmo/robot that still move the robot's shared work configuration (Robot.
# work_configuration: one Configuration reused across calls); the test fails on an entry that no
# longer does. tests/test_configuration.py guards the aliasing itself.
WORK_CONFIGURATION_ALLOWLIST = {
    "planner/verify.py",
    "primitives/trajopt.py",  # _with_dynamics: as after a sample's projection
    "tests/test_configuration.py",
}


def test_the_shared_work_configuration_is_moved_only_where_listed():
    paths = [p for p, _ in library_modules() if not p.is_relative_to(ROOT / "natmo" / "robot")]
    paths += sorted((ROOT / "tests").glob("*.py")) + sorted((ROOT / "benchmarks").glob("*.py"))
    users = set()
    for path in paths:
        if path.name == "test_structure.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Attribute) and node.attr == "work_configuration":
                users.add(path.relative_to(ROOT).as_posix())
    new = users - WORK_CONFIGURATION_ALLOWLIST
    assert not new, f"call natmo.robot's functions (contact_error...) or own a Configuration: {new}"
    assert WORK_CONFIGURATION_ALLOWLIST <= users, f"stale entries: {WORK_CONFIGURATION_ALLOWLIST - users}"
