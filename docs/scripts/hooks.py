"""MkDocs hook: give mkdocstrings the package as Python imports it.

``natmo`` is one importable package whose subpackages ``natmo.envs``, ``natmo.planner``,
``natmo.primitives`` and ``natmo.configs`` live in top-level folders (setuptools' ``package-dir``).
griffe, which reads the sources for mkdocstrings, looks for a subpackage inside its parent's
folder (and follows symbolic links to their targets), so before a build this hook copies the
Python sources into ``build/docs-src/natmo/`` as the package is laid out when imported: ``natmo/``
with ``envs/``, ``planner/``, ``primitives/`` and ``configs/`` under their package names. The API
reference is read from these copies of the sources; nothing is imported.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
STAGE = ROOT / "build" / "docs-src"
SUBPACKAGES = {"envs": "envs", "planner": "planner", "primitives": "primitives", "configs": "configs"}


def stage_package() -> Path:
    """(Re)create ``build/docs-src/natmo`` from the repository's ``.py`` files; returns ``build/docs-src``."""
    pkg = STAGE / "natmo"
    if STAGE.exists():
        shutil.rmtree(STAGE)
    only_python = shutil.ignore_patterns("__pycache__", "*.yaml", "*.xml", "*.pyc")
    shutil.copytree(ROOT / "natmo", pkg, ignore=only_python)
    for name, folder in SUBPACKAGES.items():
        shutil.copytree(ROOT / folder, pkg / name, ignore=only_python)
    return STAGE


def on_startup(**kwargs):
    # before the configuration is read: mkdocstrings keeps only the ``paths`` that exist when its
    # handler is configured, so on a fresh clone (no build/) staging in ``on_config`` came too late
    stage_package()


def on_config(config, **kwargs):
    stage_package()
    # griffe searches mkdocstrings' ``paths`` and then ``sys.path``; under ``python -m mkdocs`` the
    # working folder (the repository's root, whose ``natmo/`` holds no ``envs/``) is on it too, and
    # griffe took that ``natmo`` in some runs ("natmo.envs could not be found"): only the staged copy
    # may be found.
    root = str(ROOT)
    sys.path[:] = [p for p in sys.path if p not in ("", ".", root) and Path(p or ".").resolve() != ROOT]
    return config
