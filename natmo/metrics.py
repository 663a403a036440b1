"""Result rows: one run of one method on one problem, typed, and the files that hold them.

A :class:`ResultRow` is a run of the planner benchmark (``natmo bench``, ``natmo demo``) or an RL
evaluation episode (``natmo rl eval``): the two share the run's figures (``success``, ``time_s``,
``samples``) and the measures of :data:`MEASURES`. Its fields are typed: ``bool`` success, ``int``
counts (``None`` where the run has none: a failed plan), ``float`` figures (NaN where unknown), and
``str | None`` texts (``None``: none). A row is written as the columns of :data:`BENCH_COLUMNS`
(``results.csv``, a demo's ``summary.json``) or of :data:`RL_EPISODE_COLUMNS` (``eval.json``) and
read back exactly (:func:`write_csv` / :func:`read_csv`, :meth:`ResultRow.to_dict` /
:meth:`ResultRow.from_dict`); a file with a missing or unknown column, or a value that does not
parse, is refused with a :class:`~natmo.errors.LibraryError` naming the file, the row and the column.

The measures are defined once, on timed motions, in :mod:`natmo.world.measures` (it needs the
robot: layer 2); this module only names them and has no robotics.
"""

from __future__ import annotations

import csv
import io
import math
import numbers
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, ClassVar, Self

import numpy as np

from natmo.errors import ConfigError, LibraryError
from natmo.io import atomic_write_bytes

__all__ = [
    "MEASURES",
    "executed",
    "RESULT_COLUMNS",
    "BENCH_COLUMNS",
    "RL_EPISODE_COLUMNS",
    "ResultRow",
    "write_csv",
    "read_csv",
    "result_row",
]

#: The measures of a motion's economy, in table order (a bench row's planned columns, ``<name>_executed``
#: beside each); defined in :mod:`natmo.world.measures`.
MEASURES: tuple[str, ...] = (
    "joint_travel_arms",
    "joint_travel_legs",
    "joint_travel_torso",
    "torque_integral",
    "ang_mom_peak",
    "ang_mom_mean",
    "still_limb_travel",
    "base_tilt_max",
    "grasp_load_peak",
    "torque_per_metre",
    "cost_of_transport",
    "pace",
)


def executed(name: str) -> str:
    """The column of a measure's executed value: ``torque_integral`` -> ``torque_integral_executed``."""
    return f"{name}_executed"


#: The columns every method's rows share, in table order (``natmo rl eval`` lists them in ``eval.json``).
#: ``method``: e.g. ``"rl-ppo"``; ``success``: bool for one run, a rate in [0, 1] for an aggregate;
#: ``time_s``: time to solution [s] (RL: training wall time); ``samples``: samples drawn (RL: training
#: environment steps); ``joint_travel_*`` [rad], ``torque_integral`` (trapezoid ∫ tau^T tau dt)
#: [N^2 m^2 s], ``ang_mom_peak``/``ang_mom_mean`` (|L_G|) [kg m^2/s]: the measures of
#: :mod:`natmo.world.measures` (an RL row's are those of its executed rollout); ``budget``: the
#: budget the run had, as text (e.g. ``"ppo 100000 steps, 410 s"``).
RESULT_COLUMNS: tuple[str, ...] = ("method", "success", "time_s", "samples", *MEASURES[:6], "budget")

#: A benchmark run's columns (``results.csv``), in file order: :class:`ResultRow`'s fields up to
#: ``video_message``. The runner composes the same tuple from its parts (:data:`natmo.bench.runner.COLUMNS`).
BENCH_COLUMNS: tuple[str, ...] = (
    ("suite", "seed", "sampler")
    + ("success", "time_s", "samples", "validity_checks", "nodes", "steps", "validated", "steps_without_primitive")
    + MEASURES
    + ("nominal_distance", "duration_s", "rungs_per_minute")
    + tuple(executed(m) for m in MEASURES)
    + ("rungs_per_minute_executed",)
    + ("base_rise", "foot_slip", "max_tracking_error", "validation_s", "error", "plan", "video", "video_message")
)

#: An RL evaluation episode's columns (``eval.json``), in file order.
RL_EPISODE_COLUMNS: tuple[str, ...] = (
    RESULT_COLUMNS
    + MEASURES[6:]
    + tuple(executed(m) for m in MEASURES)
    + ("seed", "env", "return", "episode_length", "fall_reason", "rollout_s")
)

_NAN = math.nan
#: Columns whose name is not a field name (``return`` is a keyword).
_FIELD = {"return": "episode_return"}


@dataclass(frozen=True, kw_only=True)
class ResultRow:
    """One run: a benchmark run (:data:`BENCH_COLUMNS`) or an RL evaluation episode (:data:`RL_EPISODE_COLUMNS`).

    Fields a row's method does not have keep their defaults (an RL episode has no ``sampler``, a
    bench run no ``budget``). Counts are ``None`` and figures NaN where the run has none (a failed
    plan has no ``samples``; a run that is not validated no ``*_executed`` measure); ``validated``
    is ``None`` for a run that was not executed in MuJoCo.

    Attributes:
        suite, seed, sampler: Which benchmark run (the suite's name, the seed, the planner's sampler).
        success: The run planned (bench) or reached the goal (RL).
        time_s: Time to solution [s] (RL: the training wall time).
        samples, validity_checks, nodes, steps: The planner's figures (RL: ``samples`` is the
            training environment steps).
        validated: The Plan was executed to the end in MuJoCo.
        steps_without_primitive: Steps planned without a primitive's nominal path.
        joint_travel_arms ... pace: The measures of :data:`MEASURES`, as planned (RL: as executed):
            ``torque_per_metre`` [N² m s] is ``torque_integral`` per metre the base moves,
            ``cost_of_transport`` [-] the positive joint work over ``m g d``, ``pace`` [m/s] the
            base's displacement over the duration.
        nominal_distance: Mean RMS distance of the path from its nominal path (the planner's statistic).
        duration_s: The Plan's duration [s] (its steps' timing, holds included).
        rungs_per_minute: Ladder: the rungs the feet climb per minute of the Plan [1/min] (NaN on
            flat ground); ``rungs_per_minute_executed``: per minute of its execution in MuJoCo
            (NaN unless executed to the end).
        joint_travel_arms_executed ... grasp_load_peak_executed: The measures as executed in MuJoCo.
        base_rise, foot_slip, max_tracking_error, validation_s: The MuJoCo validation's figures.
        error: Why the run failed (or what went wrong beside it); plan, video: its files, relative to
            the results folder; video_message: why there is no video.
        method, budget, env, episode_return, episode_length, fall_reason, rollout_s: An RL episode's
            method (``"rl-ppo"``), training budget, environment id, return (column ``return``),
            length [steps], why it fell, and its wall time [s].
    """

    suite: str = ""
    seed: int
    sampler: str = ""
    success: bool = False
    time_s: float = _NAN
    samples: int | None = None
    validity_checks: int | None = None
    nodes: int | None = None
    steps: int | None = None
    validated: bool | None = None
    steps_without_primitive: int | None = None
    joint_travel_arms: float = _NAN
    joint_travel_legs: float = _NAN
    joint_travel_torso: float = _NAN
    torque_integral: float = _NAN
    ang_mom_peak: float = _NAN
    ang_mom_mean: float = _NAN
    still_limb_travel: float = _NAN
    base_tilt_max: float = _NAN
    grasp_load_peak: float = _NAN
    torque_per_metre: float = _NAN
    cost_of_transport: float = _NAN
    pace: float = _NAN
    nominal_distance: float = _NAN
    duration_s: float = _NAN
    rungs_per_minute: float = _NAN
    joint_travel_arms_executed: float = _NAN
    joint_travel_legs_executed: float = _NAN
    joint_travel_torso_executed: float = _NAN
    torque_integral_executed: float = _NAN
    ang_mom_peak_executed: float = _NAN
    ang_mom_mean_executed: float = _NAN
    still_limb_travel_executed: float = _NAN
    base_tilt_max_executed: float = _NAN
    grasp_load_peak_executed: float = _NAN
    torque_per_metre_executed: float = _NAN
    cost_of_transport_executed: float = _NAN
    pace_executed: float = _NAN
    rungs_per_minute_executed: float = _NAN
    base_rise: float = _NAN
    foot_slip: float = _NAN
    max_tracking_error: float = _NAN
    validation_s: float = _NAN
    error: str | None = None
    plan: str | None = None
    video: str | None = None
    video_message: str | None = None
    method: str | None = None
    budget: str | None = None
    env: str | None = None
    episode_return: float = _NAN
    episode_length: int | None = None
    fall_reason: str | None = None
    rollout_s: float = _NAN

    #: Field name -> its kind (the annotation): what a value must be, and how it is written and read.
    KINDS: ClassVar[dict[str, str]]

    def __post_init__(self) -> None:
        """Values checked against their kind; numpy numbers and ints of float fields made Python's
        own (so that a row writes the same text whatever computed it); ``""`` texts made ``None``;
        every NaN the same object, so that ``==`` holds between rows with the same unknowns.

        Raises:
            ConfigError: A value of the wrong kind (the message names the field).
        """
        for name, kind in self.KINDS.items():
            value = getattr(self, name)
            try:
                fixed = _coerce(kind, value)
            except (TypeError, ValueError):
                raise ConfigError(f"result row: {name} must be {kind}, got {value!r}") from None
            if fixed is not value:
                object.__setattr__(self, name, fixed)

    def value(self, column: str) -> Any:
        """The value of a column by name (``"return"`` reads :attr:`episode_return`)."""
        return getattr(self, _FIELD.get(column, column))

    def to_dict(self, columns: tuple[str, ...] = BENCH_COLUMNS) -> dict[str, Any]:
        """The row as ``{column: value}`` in ``columns`` order, as the files hold it: a count that is
        ``None`` is NaN, a text that is ``None`` is ``""`` (``validated`` stays ``None``)."""
        out = {}
        for c in columns:
            v, kind = self.value(c), self.KINDS[_FIELD.get(c, c)]
            out[c] = _NAN if v is None and kind == "int | None" else "" if v is None and kind == "str | None" else v
        return out

    @classmethod
    def from_dict(cls, d: Any, *, columns: tuple[str, ...] = BENCH_COLUMNS, where: str = "row") -> Self:
        """A row from a JSON mapping written by :meth:`to_dict` (``null``: NaN, or ``None``; strict
        JSON has no infinity either, :func:`natmo.io.json_bytes` writes it as ``null`` too).

        Raises:
            LibraryError: Not a mapping, a missing or unknown column, a value of the wrong kind
                (the message starts with ``where`` and names the column).
        """
        if not isinstance(d, Mapping):
            raise LibraryError(f"{where}: not a mapping ({type(d).__name__})")
        _check_columns(d.keys(), columns, where)
        values = {}
        for c in columns:
            name, v = _FIELD.get(c, c), d[c]
            kind = cls.KINDS[name]
            if v is None and kind == "float":
                v = _NAN
            elif isinstance(v, float) and math.isnan(v) and kind == "int | None":
                v = None
            try:
                values[name] = _coerce(kind, v)
            except TypeError:
                raise LibraryError(f"{where}: column {c!r}: {v!r} is not {kind}") from None
        return cls(**values)

    def to_csv_dict(self, columns: tuple[str, ...] = BENCH_COLUMNS) -> dict[str, str]:
        """The row's CSV cells: :meth:`to_dict`'s values as the ``csv`` module writes them."""
        return {c: "" if v is None else str(v) for c, v in self.to_dict(columns).items()}

    @classmethod
    def from_csv_dict(
        cls, d: Mapping[str, str], *, columns: tuple[str, ...] = BENCH_COLUMNS, where: str = "row"
    ) -> Self:
        """A row from its CSV cells (:meth:`to_csv_dict`).

        Raises:
            LibraryError: A missing or unknown column, a cell that does not parse as its column's
                kind (the message starts with ``where`` and names the column and the cell).
        """
        _check_columns(d.keys(), columns, where)
        values = {}
        for c in columns:
            name, text = _FIELD.get(c, c), d[c]
            try:
                values[name] = _parse(cls.KINDS[name], text)
            except (TypeError, ValueError):
                raise LibraryError(f"{where}: column {c!r}: {text!r} is not {cls.KINDS[name]}") from None
        return cls(**values)


ResultRow.KINDS = {f.name: str(f.type) for f in fields(ResultRow)}


def _coerce(kind: str, v: Any) -> Any:
    """``v`` as a value of ``kind`` (numpy numbers to Python's; ``""`` to ``None``); TypeError if it is not one."""
    if v is None and kind.endswith("| None"):
        return None
    base = kind.removesuffix(" | None")
    if base == "str" and isinstance(v, str):
        return None if v == "" and kind == "str | None" else v
    if base == "bool" and isinstance(v, bool | np.bool_):
        return bool(v)
    if base == "int" and isinstance(v, numbers.Integral) and not isinstance(v, bool):
        return int(v)
    if base == "float" and isinstance(v, numbers.Real) and not isinstance(v, bool | np.bool_):
        v = float(v)
        return _NAN if math.isnan(v) else v  # one NaN object: rows with the same unknowns compare equal
    raise TypeError


def _parse(kind: str, text: str | None) -> Any:
    """A CSV cell as a value of ``kind``, the inverse of :meth:`ResultRow.to_csv_dict`; ValueError if it is not one."""
    if text is None:  # csv.DictReader: a line with fewer cells than the header
        raise ValueError
    if kind in ("str", "str | None"):
        return text
    if kind in ("bool", "bool | None"):
        if kind == "bool | None" and text == "":
            return None
        if text not in ("True", "False"):
            raise ValueError
        return text == "True"
    if kind == "int | None" and text == "nan":
        return None
    return int(text) if kind.startswith("int") else float(text)


def _check_columns(keys: Iterable[Any], columns: tuple[str, ...], where: str) -> None:
    keys = list(keys)
    missing = [c for c in columns if c not in keys]
    unknown = [k for k in keys if k not in columns]
    if None in unknown:  # csv.DictReader: a line with more cells than the header
        raise LibraryError(f"{where}: more cells than the header has columns")
    if missing or unknown:
        parts = [f"missing column(s) {missing}"] if missing else []
        parts += [f"unknown column(s) {unknown}"] if unknown else []
        raise LibraryError(f"{where}: {'; '.join(parts)}")


def write_csv(path: str | Path, rows: Iterable[ResultRow], *, columns: tuple[str, ...] = BENCH_COLUMNS) -> Path:
    """Write rows as a CSV file (a header of ``columns``, a line per row), atomically."""
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=columns)
    writer.writeheader()
    writer.writerows(r.to_csv_dict(columns) for r in rows)
    return atomic_write_bytes(path, text.getvalue().encode())


def read_csv(path: str | Path, *, columns: tuple[str, ...] = BENCH_COLUMNS) -> list[ResultRow]:
    """The rows of a CSV file written by :func:`write_csv`.

    Raises:
        LibraryError: The file is missing or empty, its header lacks a column or has one that is not
            in ``columns``, or a cell does not parse; the message names the file, the row (1 is the
            first line under the header) and the column.
    """
    path = Path(path)
    if not path.is_file():
        raise LibraryError(f"{path}: file not found")
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames is None:
            raise LibraryError(f"{path}: empty; no header line")
        _check_columns(reader.fieldnames, columns, str(path))
        return [
            ResultRow.from_csv_dict(rec, columns=columns, where=f"{path}: row {i}") for i, rec in enumerate(reader, 1)
        ]


def result_row(*, method: str, success: Any, time_s: float, samples: Any, budget: str, **metrics: Any) -> dict:
    """An aggregate row (an RL evaluation's summary: ``success`` a rate) as a dict: every
    :data:`RESULT_COLUMNS` key first (metrics not given are NaN), extras after.

    Raises:
        ConfigError: ``method`` empty or not a string.
    """
    if not isinstance(method, str) or not method:
        raise ConfigError(f"result row: method must be a non-empty string, got {method!r}")
    row: dict[str, Any] = {"method": method, "success": success, "time_s": time_s, "samples": samples}
    for key in RESULT_COLUMNS[4:-1]:
        row[key] = metrics.pop(key, _NAN)
    row["budget"] = budget
    row.update(metrics)
    return row
