"""Benchmark suites: ``configs/bench/*.yaml``, parsed and validated before any run starts.

A suite names a base terrain, a family of variations drawn per seed, the samplers to compare,
the planning budgets and the metrics to report::

    format: 1
    name: ladder
    terrain: ladder              # shipped terrain name, or a path relative to the suite file
    seeds: 20                    # seeds 0..19, or an explicit list
    family:                      # per seed, uniform in [lo, hi]; keys of the terrain's section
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

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from natmo.bench.metrics import MOTION_METRICS
from natmo.errors import ConfigError
from natmo.io import read_yaml

__all__ = ["Suite", "load_suite", "builtin_suites", "RUN_METRICS", "ALL_METRICS"]

#: Figures every run has.
RUN_METRICS = ("success", "time_s", "samples", "validity_checks", "nodes", "steps", "validated")
ALL_METRICS = RUN_METRICS + MOTION_METRICS

_FAMILY_KEYS = {
    "ladder": {"uneven", "spacing", "inclination_deg", "first_height", "distance", "rung_radius", "width"},
    "flat": {"distance", "tolerance"},
}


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
        from natmo.world.terrain import builtin_terrain

        base = Path(self.terrain)
        if not base.is_file():
            base = builtin_terrain(self.terrain)
        cfg = read_yaml(base, what="terrain config file")
        rng = np.random.default_rng([0x5EED, seed])
        section = "ladder" if cfg.get("type") == "ladder" else "goal"
        for key, (lo, hi) in sorted(self.family.items()):
            cfg.setdefault(section, {})[key] = float(rng.uniform(lo, hi))
        return cfg

    def tasks(self) -> list[dict[str, Any]]:
        """One task per (seed, sampler), in a fixed order; each carries everything it needs."""
        return [
            {
                "suite": self.name,
                "seed": seed,
                "sampler": sampler,
                "terrain": self.terrain_config(seed),
                "time_limit": self.time_limit,
                "total_time": self.total_time,
                "max_samples": self.max_samples,
                "validate": self.validate,
                "robot": self.robot,
            }
            for seed in self.seeds
            for sampler in self.samplers
        ]


def builtin_suites() -> dict[str, Path]:
    """Shipped suites by name (``configs/bench/*.yaml``)."""
    from natmo.robot.config import builtin_config_dir

    folder = builtin_config_dir().parent / "bench"
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))}


def load_suite(name_or_path: str | Path) -> Suite:
    """Load and validate a suite by shipped name or path.

    Raises:
        ConfigError: Unknown suite; malformed file; unknown sampler, metric or family key.
    """
    p = Path(name_or_path)
    if not p.is_file():
        shipped = builtin_suites()
        if str(name_or_path) not in shipped:
            raise ConfigError(f"unknown suite {str(name_or_path)!r}: not a file, and not one of {sorted(shipped)}")
        p = shipped[str(name_or_path)]
    return suite_from_dict(read_yaml(p, what="suite file"), path=p)


def suite_from_dict(raw: Any, *, path: Path | None = None) -> Suite:
    """Validate a parsed suite mapping (``path`` names it in errors)."""
    from natmo.planner import SAMPLERS
    from natmo.world.terrain import load_terrain

    where = str(path) if path else "suite"
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: expected a mapping at the top level")
    allowed = {
        "format",
        "name",
        "description",
        "terrain",
        "seeds",
        "family",
        "samplers",
        "time_limit",
        "total_time",
        "max_samples",
        "validate",
        "metrics",
        "robot",
    }
    unknown = sorted(set(raw) - allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; expected some of {sorted(allowed)}")
    if raw.get("format") != 1:
        raise ConfigError(f"{where}: format must be 1, got {raw.get('format')!r}")
    name = raw.get("name") or (path.stem if path else "")
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{where}: name must be a non-empty string")
    terrain = raw.get("terrain")
    if not isinstance(terrain, str):
        raise ConfigError(f"{where}: terrain must name a shipped terrain or a file, got {terrain!r}")
    if path is not None and (path.parent / terrain).is_file():
        terrain = str((path.parent / terrain).resolve())
    base = load_terrain(terrain)  # fails now, with its own message, if the terrain is bad
    seeds = raw.get("seeds", 1)
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        if seeds < 1:
            raise ConfigError(f"{where}: seeds must be >= 1, got {seeds}")
        seeds = list(range(seeds))
    if not isinstance(seeds, list) or not seeds or not all(isinstance(s, int) and s >= 0 for s in seeds):
        raise ConfigError(
            f"{where}: seeds must be a count or a list of non-negative integers, got {raw.get('seeds')!r}"
        )
    family = {}
    for key, rng in (raw.get("family") or {}).items():
        if key not in _FAMILY_KEYS[base.kind]:
            raise ConfigError(
                f"{where}: family.{key}: not a {base.kind} parameter; choose from {sorted(_FAMILY_KEYS[base.kind])}"
            )
        if not (
            isinstance(rng, list)
            and len(rng) == 2
            and all(isinstance(v, int | float) for v in rng)
            and rng[0] <= rng[1]
        ):
            raise ConfigError(f"{where}: family.{key} must be [low, high] with low <= high, got {rng!r}")
        family[key] = (float(rng[0]), float(rng[1]))
    samplers = raw.get("samplers", list(SAMPLERS))
    if not isinstance(samplers, list) or not samplers:
        raise ConfigError(f"{where}: samplers must be a non-empty list")
    bad = [s for s in samplers if s not in SAMPLERS]
    if bad:
        raise ConfigError(f"{where}: unknown sampler(s) {bad}; choose from {list(SAMPLERS)}")
    metrics = raw.get("metrics", list(ALL_METRICS))
    bad = [m for m in metrics if m not in ALL_METRICS] if isinstance(metrics, list) and metrics else [metrics]
    if bad:
        raise ConfigError(f"{where}: unknown metric(s) {bad}; choose from {list(ALL_METRICS)}")
    time_limit = _positive(raw.get("time_limit", 5.0), f"{where}: time_limit")
    total_time = _positive(raw.get("total_time", 50 * time_limit), f"{where}: total_time")
    max_samples = raw.get("max_samples", 3000)
    if not isinstance(max_samples, int) or isinstance(max_samples, bool) or max_samples < 1:
        raise ConfigError(f"{where}: max_samples: must be an integer >= 1, got {max_samples!r}")
    validate = raw.get("validate", False)
    if not isinstance(validate, bool):
        raise ConfigError(f"{where}: validate must be true or false, got {validate!r}")
    suite = Suite(
        name,
        path,
        terrain,
        tuple(seeds),
        family,
        tuple(samplers),
        time_limit,
        total_time,
        max_samples,
        validate,
        tuple(metrics),
        raw,
        _robot(raw.get("robot", "hrp2"), path, where),
    )
    for seed in suite.seeds:  # the family must produce a valid terrain for every seed
        try:
            load_terrain(suite.terrain_config(seed), seed=seed)
        except ConfigError as exc:
            drawn = suite.terrain_config(seed)
            section = drawn.get("ladder" if drawn.get("type") == "ladder" else "goal", {})
            values = ", ".join(f"{k}={section.get(k)!r}" for k in sorted(family))
            raise ConfigError(f"{where}: seed {seed}: the family draws an invalid terrain ({values}): {exc}") from None
    return suite


def _robot(value: Any, path: Path | None, where: str) -> str:
    """The suite's ``robot``: a shipped robot name, or a YAML path (relative to the suite file)."""
    from natmo.robot.config import resolve_robot_config

    if not isinstance(value, str) or not value:
        raise ConfigError(f"{where}: robot must name a shipped robot or a robot YAML file, got {value!r}")
    if path is not None and (path.parent / value).is_file():
        value = str((path.parent / value).resolve())
    try:
        resolve_robot_config(value)
    except ConfigError as exc:
        raise ConfigError(f"{where}: robot: {exc}") from None
    return value


def _positive(value: Any, where: str) -> float:
    import math

    if not isinstance(value, int | float) or isinstance(value, bool) or not math.isfinite(value) or not value > 0:
        raise ConfigError(f"{where} must be a number > 0 (finite), got {value!r}")
    return float(value)
