"""Benchmark suites: ``configs/bench/*.yaml``, parsed and validated before any run starts.

A suite names a base terrain, a family of variations drawn per seed, the samplers to compare,
the planning budgets and the metrics to report::

    format: 1
    name: ladder
    terrain: ladder              # shipped terrain name, or a path relative to the suite file
    seeds: 20                    # seeds 0..19, or an explicit list
    family:                      # per seed, uniform in [lo, hi] (whole-number keys: among the integers)
      uneven: [0.0, 0.05]
      spacing: [0.25, 0.35]
      inclination_deg: [70.0, 90.0]
    samplers: [primitive, uniform, fixed]
    time_limit: 5.0              # planning time per step [s]
    total_time: 120.0            # planning time per run [s]
    max_samples: 3000            # samples per step: a deterministic budget (results independent of load)
    validate: true               # execute each Plan in MuJoCo
    metrics: [joint_travel_arms, torque_integral]   # optional; default: all
    robot: hrp2                  # optional: shipped robot name or robot YAML path (relative to the suite file)

Every problem is refused at once with a :class:`~natmo.errors.ConfigError` naming it: an unknown
suite, sampler or metric, a malformed file, a budget that is not a finite positive number, and a
family that draws an invalid terrain for any of the seeds (every seed's terrain is built at load
time, so a bad draw is an error before any run, never a "crash" row).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from natmo.bench.metrics import EXECUTED_METRICS, MOTION_METRICS
from natmo.errors import ConfigError
from natmo.io import names_a_path, read_yaml
from natmo.robot.config import builtin_config_dir, resolve_robot_config
from natmo.schema import (
    OPTIONAL,
    AnyOf,
    Anything,
    Bool,
    Const,
    Interval,
    ListOf,
    MapOf,
    Num,
    Section,
    Str,
    fail,
    validate,
)
from natmo.world.terrain import FAMILY_INTEGERS, family_keys, load_terrain, terrain_file
from natmo.world.types import SAMPLERS

__all__ = ["Suite", "BenchTask", "load_suite", "builtin_suites", "RUN_METRICS", "ALL_METRICS"]

#: Figures every run has.
RUN_METRICS = ("success", "time_s", "samples", "validity_checks", "nodes", "steps", "validated")
ALL_METRICS = RUN_METRICS + MOTION_METRICS + EXECUTED_METRICS


@dataclass(frozen=True)
class BenchTask:
    """One seeded run of a benchmark: everything it needs (it is sent to a worker process as it is).

    Attributes:
        suite: The suite's name.
        seed: The run's seed (terrain draw and planner).
        sampler: The planner's sampler (a :class:`~natmo.world.types.Sampler` name).
        terrain: The terrain config mapping of this seed (:meth:`Suite.terrain_config`).
        time_limit, total_time: Planning time per step and per run [s].
        max_samples: Samples per step planning.
        validate: Execute the Plan in MuJoCo.
        robot: Shipped robot name or robot YAML path.
        out: The results folder (set by the runner).
        library: A primitive-library folder for the prior (None: the interpolated stand-in).
        name: The file stem of its Plan, log and video (``""``: ``<suite>_<sampler>_<seed>``).
        step_log: Write the OMPL step log.
        video: Record a video of the validation (where rendering works).
        timing: How the Plan's steps are timed (:data:`natmo.world.pacing.TIMINGS`; the planner
            times them time-optimally at the default comfort, another choice re-times the Plan).
        comfort: The fraction of the time-optimal speed (None: the default).
        join: Which consecutive steps are timed as one (:data:`natmo.world.pacing.JOINS`; None: the default).
    """

    suite: str
    seed: int
    sampler: str
    terrain: Any
    time_limit: float
    total_time: float
    max_samples: int = 3000
    validate: bool = False
    robot: str = "hrp2"
    out: str = ""
    library: str | None = None
    name: str = ""
    step_log: bool = True
    video: bool = False
    timing: str = "toppra"
    comfort: float | None = None
    join: str | None = None


@dataclass(frozen=True)
class Suite:
    """A validated benchmark suite."""

    name: str
    path: Path | None
    terrain: str
    seeds: tuple[int, ...]
    family: dict[str, tuple[float, float]]
    samplers: tuple[str, ...]
    time_limit: float
    total_time: float
    max_samples: int
    validate: bool
    metrics: tuple[str, ...]
    raw: dict = field(default_factory=dict, repr=False)
    robot: str = "hrp2"

    def terrain_config(self, seed: int) -> dict[str, Any]:
        """The terrain mapping of one seed: the base config with the family's values drawn from the seed."""

        cfg = read_yaml(terrain_file(self.terrain), what="terrain config file")
        rng = np.random.default_rng([0x5EED, seed])
        where = family_keys(cfg.get("type", ""))
        for key, (lo, hi) in sorted(self.family.items()):
            if key in FAMILY_INTEGERS:  # a whole number: each of lo..hi equally likely
                value: float | int = int(rng.integers(math.ceil(lo), math.floor(hi) + 1))
            else:
                value = float(rng.uniform(lo, hi))
            (cfg if where[key] is None else cfg.setdefault(where[key], {}))[key] = value
        return cfg

    def tasks(self) -> list[BenchTask]:
        """One task per (seed, sampler), in a fixed order; each carries everything it needs."""
        return [
            BenchTask(
                suite=self.name,
                seed=seed,
                sampler=sampler,
                terrain=self.terrain_config(seed),
                time_limit=self.time_limit,
                total_time=self.total_time,
                max_samples=self.max_samples,
                validate=self.validate,
                robot=self.robot,
            )
            for seed in self.seeds
            for sampler in self.samplers
        ]


def builtin_suites() -> dict[str, Path]:
    """Shipped suites by name (``configs/bench/*.yaml``)."""

    folder = builtin_config_dir().parent / "bench"
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))}


def load_suite(name_or_path: str | Path) -> Suite:
    """Load and validate a suite by shipped name or path.

    Raises:
        ConfigError: Unknown suite; malformed file; unknown sampler, metric or family key.
    """

    p = Path(name_or_path)
    if not names_a_path(name_or_path):  # a bare name is a shipped suite, whatever the folder holds
        shipped = builtin_suites()
        if str(name_or_path) not in shipped:
            raise ConfigError(f"unknown suite {str(name_or_path)!r}: not one of the shipped suites {sorted(shipped)}")
        p = shipped[str(name_or_path)]
    return suite_from_dict(read_yaml(p, what="suite file"), path=p)


def _suite_schema() -> Section:
    """The suite file's schema (built on use)."""

    return Section(
        {
            "format": Const(1),
            "name": Str(default=OPTIONAL, nullable=True),  # default: the file's stem
            "description": Anything(default=OPTIONAL),
            "terrain": Str(what="the name of a shipped terrain or a file"),
            "seeds": AnyOf(Num(integer=True, ge=1), ListOf(Num(integer=True, ge=0), min_len=1), default=1),
            "family": MapOf(Interval(), default={}, nullable=True),
            "samplers": ListOf(Str(choices=SAMPLERS), min_len=1, default=list(SAMPLERS)),
            "time_limit": Num(gt=0, default=5.0),
            "total_time": Num(gt=0, default=OPTIONAL),  # default: 50 time limits
            "max_samples": Num(integer=True, ge=1, default=3000),
            "validate": Bool(default=False),
            "metrics": ListOf(Str(choices=ALL_METRICS), min_len=1, default=list(ALL_METRICS)),
            "robot": Str(default="hrp2", what="a shipped robot name or a robot YAML file"),
        }
    )


def suite_from_dict(raw: Any, *, path: Path | None = None) -> Suite:
    """Validate a parsed suite mapping (``path`` names it in errors)."""

    where = str(path) if path else "suite"
    doc = validate(_suite_schema(), raw, where)
    name = doc.get("name") or (path.stem if path else "")
    if not name:
        fail(where, "name", "required for a suite given as a mapping", raw.get("name"))
    terrain = doc["terrain"]
    if path is not None and (path.parent / terrain).is_file():
        terrain = str((path.parent / terrain).resolve())
    base = load_terrain(terrain)  # fails now, with its own message, if the terrain is bad
    seeds = doc["seeds"] if isinstance(doc["seeds"], list) else list(range(doc["seeds"]))
    allowed = family_keys(base.kind)
    for key, (lo, hi) in doc["family"].items():
        if key not in allowed:
            fail(
                where,
                f"family.{key}",
                f"not a {base.kind} parameter; choose from {sorted(allowed)}",
                raw["family"][key],
            )
        if key in FAMILY_INTEGERS and math.floor(hi) < math.ceil(lo):
            fail(where, f"family.{key}", "a whole-number parameter: the range holds no integer", raw["family"][key])
    time_limit = doc["time_limit"]
    suite = Suite(
        name,
        path,
        terrain,
        tuple(seeds),
        doc["family"],
        tuple(doc["samplers"]),
        time_limit,
        doc.get("total_time", 50 * time_limit),
        doc["max_samples"],
        doc["validate"],
        tuple(doc["metrics"]),
        raw,
        _robot(doc["robot"], path, where),
    )
    for seed in suite.seeds:  # the family must produce a valid terrain for every seed
        try:
            load_terrain(suite.terrain_config(seed), seed=seed)
        except ConfigError as exc:
            drawn, keys = suite.terrain_config(seed), family_keys(base.kind)
            values = ", ".join(
                f"{k}={(drawn if keys[k] is None else drawn.get(keys[k], {})).get(k)!r}" for k in sorted(suite.family)
            )
            raise ConfigError(f"{where}: seed {seed}: the family draws an invalid terrain ({values}): {exc}") from None
    return suite


def _robot(value: Any, path: Path | None, where: str) -> str:
    """The suite's ``robot``: a shipped robot name, or a YAML path (relative to the suite file)."""

    if path is not None and (path.parent / value).is_file():
        value = str((path.parent / value).resolve())
    try:
        resolve_robot_config(value)
    except ConfigError as exc:
        fail(where, "robot", str(exc), value)
    return value
