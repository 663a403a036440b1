"""Argument checks shared by every entry point (the CLI commands and the public API).

Each check takes the argument's name as the user wrote it (``"--total-time"`` on the command
line, ``"total_time"`` in the API, ``"suite.yaml: time_limit"`` in a config file) and the value,
and returns the value converted (``float``, ``int``, ``Path``) or raises a
:class:`~natmo.errors.ConfigError` naming both::

    total = positive_float("--total-time", args.total_time)   # refuses 0, -1, nan, inf, "x"

Outputs are checked before any work starts (:func:`writable_file`, :func:`writable_dir`), without
creating anything, so that a refused command leaves nothing behind; :func:`output_dir` creates a
results folder and removes it again if the work fails before writing anything into it.
"""

from __future__ import annotations

import math
import os
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from numbers import Integral, Real
from pathlib import Path
from typing import Any

from natmo.errors import ConfigError

__all__ = [
    "finite_float",
    "positive_float",
    "nonneg_float",
    "fraction",
    "positive_int",
    "nonneg_int",
    "int_in",
    "choice",
    "existing_file",
    "existing_dir",
    "writable_file",
    "writable_dir",
    "output_dir",
]


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ConfigError(f"{name}: must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f"{name}: must be a finite number, got {value!r}")
    return v


def finite_float(name: str, value: Any, *, low: float | None = None, high: float | None = None) -> float:
    """A finite number, within ``[low, high]`` where given."""
    v = _number(name, value)
    if low is not None and v < low:
        raise ConfigError(f"{name}: must be >= {low:g}, got {value!r}")
    if high is not None and v > high:
        raise ConfigError(f"{name}: must be <= {high:g}, got {value!r}")
    return v


def positive_float(name: str, value: Any) -> float:
    """A finite number > 0 (a time limit, a scale...)."""
    v = _number(name, value)
    if not v > 0:
        raise ConfigError(f"{name}: must be a number > 0, got {value!r}")
    return v


def nonneg_float(name: str, value: Any) -> float:
    """A finite number >= 0."""
    return finite_float(name, value, low=0.0)


def fraction(name: str, value: Any) -> float:
    """A finite number in [0, 1)."""
    v = finite_float(name, value, low=0.0)
    if v >= 1.0:
        raise ConfigError(f"{name}: must be in [0, 1), got {value!r}")
    return v


def _integer(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise ConfigError(f"{name}: must be an integer, got {value!r}")
    return int(value)


def int_in(name: str, value: Any, low: int | None = None, high: int | None = None) -> int:
    """An integer within ``[low, high]`` where given."""
    v = _integer(name, value)
    if (low is not None and v < low) or (high is not None and v > high):
        rng = f"[{'-inf' if low is None else low}, {'inf' if high is None else high}]"
        raise ConfigError(f"{name}: must be an integer in {rng}, got {value!r}")
    return v


def positive_int(name: str, value: Any) -> int:
    """An integer >= 1 (a count: seeds, samples, workers, episodes)."""
    v = _integer(name, value)
    if v < 1:
        raise ConfigError(f"{name}: must be an integer >= 1, got {value!r}")
    return v


def nonneg_int(name: str, value: Any) -> int:
    """An integer >= 0 (a seed)."""
    v = _integer(name, value)
    if v < 0:
        raise ConfigError(f"{name}: must be an integer >= 0, got {value!r}")
    return v


def choice(name: str, value: Any, choices) -> Any:
    """One of ``choices``."""
    if value not in tuple(choices):
        raise ConfigError(f"{name}: must be one of {list(choices)}, got {value!r}")
    return value


def existing_file(name: str, value: str | os.PathLike) -> Path:
    """A file that exists and can be read."""
    p = Path(value)
    if not p.is_file():
        raise ConfigError(f"{name}: {str(p)!r}: {'is a folder, not a file' if p.is_dir() else 'no such file'}")
    if not os.access(p, os.R_OK):
        raise ConfigError(f"{name}: {str(p)!r}: not readable")
    return p


def existing_dir(name: str, value: str | os.PathLike) -> Path:
    """A folder that exists and can be read."""
    p = Path(value)
    if not p.is_dir():
        raise ConfigError(f"{name}: {str(p)!r}: {'is a file, not a folder' if p.exists() else 'no such folder'}")
    if not os.access(p, os.R_OK | os.X_OK):
        raise ConfigError(f"{name}: {str(p)!r}: not readable")
    return p


def _creatable(name: str, p: Path) -> None:
    """``p`` does not exist: its nearest existing ancestor must be a writable folder."""
    parent = p.parent
    while not parent.exists():
        if parent == parent.parent:
            break
        parent = parent.parent
    if not parent.is_dir():
        raise ConfigError(f"{name}: {str(p)!r}: cannot be created, {str(parent)!r} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(f"{name}: {str(p)!r}: cannot be created, {str(parent)!r} is not writable")


def writable_file(name: str, value: str | os.PathLike) -> Path:
    """A file that can be written (replaced, or created with its missing folders); creates nothing."""
    p = Path(value)
    if str(value) == "" or p.name in ("", ".", ".."):
        raise ConfigError(f"{name}: not a file name: {str(value)!r}")
    if p.is_dir():
        raise ConfigError(f"{name}: {str(p)!r} is a folder, not a file")
    if p.exists():
        # replaced atomically: the folder must be writable (a temporary file is renamed over it)
        if not os.access(p.parent, os.W_OK | os.X_OK):
            raise ConfigError(f"{name}: {str(p)!r}: its folder is not writable")
    else:
        _creatable(name, p)
    return p


def writable_dir(name: str, value: str | os.PathLike) -> Path:
    """A folder that exists and is writable, or can be created; creates nothing."""
    p = Path(value)
    if str(value) == "":
        raise ConfigError(f"{name}: not a folder name: {str(value)!r}")
    if p.exists():
        if not p.is_dir():
            raise ConfigError(f"{name}: {str(p)!r} exists and is not a folder")
        if not os.access(p, os.W_OK | os.X_OK):
            raise ConfigError(f"{name}: {str(p)!r}: folder not writable")
    else:
        _creatable(name, p)
    return p


@contextmanager
def output_dir(path: str | os.PathLike) -> Iterator[Path]:
    """Create a results folder for the ``with`` block; if the block fails (any exception, an
    interrupt included) and the folder is new and holds no file, remove it again. An interrupt
    (KeyboardInterrupt) also removes every file the block created in it (a half-done suite's plans
    and logs), so an interrupted run leaves the folder as it found it (a new one: not at all)."""
    p = Path(path)
    created = []
    probe = p
    while not probe.exists():
        created.append(probe)
        if probe == probe.parent:
            break
        probe = probe.parent
    p.mkdir(parents=True, exist_ok=True)
    before = set(p.rglob("*"))
    try:
        yield p
    except BaseException as exc:
        if isinstance(exc, KeyboardInterrupt):
            _remove_new(p, before)
        for d in created:  # deepest first
            if d.is_dir() and not any(f.is_file() for f in d.rglob("*")):
                shutil.rmtree(d, ignore_errors=True)
        raise


def _remove_new(folder: Path, before: set[Path]) -> None:
    """Remove what appeared in ``folder`` since ``before`` (its files, then its emptied folders)."""
    new = sorted((f for f in folder.rglob("*") if f not in before), key=lambda f: len(f.parts), reverse=True)
    for f in new:
        if f.is_dir() and not f.is_symlink():
            if not any(f.iterdir()):
                f.rmdir()
        else:
            f.unlink(missing_ok=True)
