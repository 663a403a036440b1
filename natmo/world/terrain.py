"""Terrains: flat ground and ladders with uneven rungs, from ``configs/terrain/*.yaml``.

The same :class:`Terrain` value feeds the planner (contact candidates, collision geometry) and
the MuJoCo scene (``natmo.envs``), so both see identical geometry. A ladder's per-rung height
offsets are drawn from a seed (or given explicitly), so ``load_terrain(path, seed=s)`` is
reproducible; :attr:`Terrain.fingerprint` identifies the drawn geometry and is stored in Plans.

Frames: the robot starts at the origin facing +x, the ground is z = 0. A ladder's rails rise from
``x = distance`` away from the robot at ``inclination`` from the ground; rung ``i`` (0-based) is a
cylinder along world y centred at height ``first_height + i * spacing + offset_i``.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from natmo.errors import ConfigError
from natmo.io import read_yaml
from natmo.world.types import GROUND_LEVEL, TerrainKind, surface_level

__all__ = ["Rung", "Ladder", "Terrain", "load_terrain", "builtin_terrain", "terrain_from_dict"]

FORMAT_VERSION = 1


@dataclass(frozen=True)
class Rung:
    """One ladder rung: a horizontal cylinder along world y.

    Attributes:
        index: 0-based rung number from the bottom.
        center: Centre of the rung's axis [m].
        radius: [m].
        length: Length between the rails [m].
        friction: Coulomb friction coefficient.
    """

    index: int
    center: np.ndarray
    radius: float
    length: float
    friction: float

    @property
    def height(self) -> float:
        return float(self.center[2])

    def top_pose(self) -> pin.SE3:
        """Placement of a point on top of the rung (z up, x facing the ladder): where a sole stands."""
        return pin.SE3(np.eye(3), self.center + np.array([0.0, 0.0, self.radius]))


@dataclass(frozen=True)
class Ladder:
    """A straight ladder of rungs between two rails.

    Attributes:
        rungs: The rungs, bottom first.
        inclination: Angle of the rails from the ground [rad].
        width: Distance between the rails [m].
        distance: Horizontal distance from the origin to the rails' foot [m].
        offsets: The per-rung height offsets that were applied [m].
        spacing: Nominal vertical rung spacing [m].
    """

    rungs: tuple[Rung, ...]
    inclination: float
    width: float
    distance: float
    offsets: np.ndarray
    spacing: float

    def rail_x(self, z: float) -> float:
        """x of the rails' centre line at height z [m]."""
        return self.distance + z / math.tan(self.inclination)

    @property
    def top(self) -> float:
        """Height of the rails' top (one spacing above the last rung) [m]."""
        return self.rungs[-1].height + self.spacing


@dataclass(frozen=True)
class Terrain:
    """Flat ground, optionally with a ladder, and the goal of the task.

    Attributes:
        kind: ``"flat"`` or ``"ladder"``.
        ground_friction: Friction of the ground.
        ladder: The ladder (``kind == "ladder"``) or None.
        goal_distance: Flat ground: distance to walk along +x [m].
        goal_tolerance: Flat ground: radius of the goal region [m].
        climb_rungs: Ladder: the goal puts both feet on this rung number (1 = the first rung).
        seed: The seed the geometry was drawn with (None if nothing was random).
        source: The configuration mapping it was built from.
    """

    kind: TerrainKind
    ground_friction: float
    ladder: Ladder | None = None
    goal_distance: float = 0.0
    goal_tolerance: float = 0.1
    climb_rungs: int = 0
    seed: int | None = None
    source: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if self.kind not in tuple(TerrainKind):
            raise ConfigError(f"terrain: kind must be one of {[k.value for k in TerrainKind]}, got {self.kind!r}")
        object.__setattr__(self, "kind", TerrainKind(self.kind))

    def to_dict(self) -> dict[str, Any]:
        """A plain description of the drawn geometry (stored in Plans; rebuilt by :func:`terrain_from_dict`)."""
        d: dict[str, Any] = {"source": self.source, "seed": self.seed}
        if self.ladder is not None:
            d["offsets"] = [round(float(o), 12) for o in self.ladder.offsets]
        return d

    def surface_friction(self, surface: str) -> float:
        """Friction coefficient of a surface by name (``"ground"``, ``"rung 3"``).

        Raises:
            ConfigError: A rung that the terrain does not have.
        """
        level = surface_level(surface)
        if level == GROUND_LEVEL:
            return float(self.ground_friction)
        if self.ladder is not None and 0 <= level < len(self.ladder.rungs):
            return float(self.ladder.rungs[level].friction)
        raise ConfigError(f"terrain: no surface {surface!r} on this {self.kind} terrain")

    def friction_at(self, point) -> float:
        """Friction of the surface a contact at ``point`` [m] is on: the nearest rung, or the ground
        for a point within 5 cm of it."""
        p = np.asarray(point, dtype=float)
        if self.ladder is None or p[2] < 0.05:
            return float(self.ground_friction)
        rung = min(self.ladder.rungs, key=lambda r: float(np.linalg.norm((p - r.center)[[0, 2]])))
        return float(rung.friction)

    @property
    def fingerprint(self) -> str:
        """Hex digest of the drawn geometry: equal for the same config and seed."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:16]


def builtin_terrain(name: str) -> Path:
    """Path of a shipped terrain config (``"ladder"``, ``"flat"``)."""
    from natmo.robot.config import builtin_config_dir

    path = builtin_config_dir().parent / "terrain" / f"{name}.yaml"
    if not path.is_file():
        names = sorted(p.stem for p in path.parent.glob("*.yaml"))
        raise ConfigError(f"unknown terrain {name!r}; shipped terrains are {names}")
    return path


def load_terrain(config: str | Path | dict, *, seed: int | None = None, offsets=None) -> Terrain:
    """Build a terrain from a YAML file, a shipped terrain name or a mapping.

    Args:
        config: Path to a YAML file, the name of a shipped terrain, or an already parsed mapping.
        seed: Seed for the ladder's uneven rung offsets (ignored for flat ground).
        offsets: Explicit per-rung offsets [m] instead of drawing them (a ladder's ``rungs`` values).

    Raises:
        ConfigError: Missing file or malformed config; the message names the key.
    """
    if isinstance(config, dict):
        raw, where = config, "terrain"
    else:
        p = Path(config)
        if not p.suffix and not p.exists():
            p = builtin_terrain(str(config))
        raw = read_yaml(p, what="terrain config file")
        where = str(p)
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: expected a mapping at the top level")
    if raw.get("format") != FORMAT_VERSION:
        raise ConfigError(f"{where}: format must be {FORMAT_VERSION}, got {raw.get('format')!r}")
    kind = raw.get("type")
    allowed = {"format", "type", "ground", "goal", "ladder"}
    unknown = sorted(set(raw) - allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; expected some of {sorted(allowed)}")
    ground = _section(raw, "ground", where, {"friction"})
    friction = _num(ground, "friction", f"{where}: ground", default=0.8, positive=True)
    goal = _section(raw, "goal", where, {"distance", "tolerance", "climb_rungs"})
    if kind == "flat":
        if "ladder" in raw:
            raise ConfigError(f"{where}: a flat terrain has no 'ladder' section")
        return Terrain(
            "flat",
            friction,
            goal_distance=_num(goal, "distance", f"{where}: goal", positive=True),
            goal_tolerance=_num(goal, "tolerance", f"{where}: goal", default=0.1, positive=True),
            source=raw,
        )
    if kind != "ladder":
        raise ConfigError(f"{where}: type must be 'flat' or 'ladder', got {kind!r}")
    lad = _section(
        raw,
        "ladder",
        where,
        {
            "rungs",
            "spacing",
            "first_height",
            "inclination_deg",
            "rung_radius",
            "width",
            "distance",
            "uneven",
            "friction",
        },
    )
    key = f"{where}: ladder"
    n = lad.get("rungs")
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise ConfigError(f"{key}.rungs must be an integer >= 1, got {n!r}")
    spacing = _num(lad, "spacing", key, positive=True)
    first = _num(lad, "first_height", key, positive=True)
    incl = _num(lad, "inclination_deg", key)
    if not 30.0 <= incl <= 90.0:
        raise ConfigError(f"{key}.inclination_deg must be in [30, 90], got {incl}")
    radius = _num(lad, "rung_radius", key, positive=True)
    width = _num(lad, "width", key, positive=True)
    distance = _num(lad, "distance", key, positive=True)
    uneven = _num(lad, "uneven", key, default=0.0)
    if uneven < 0 or uneven >= spacing / 2:
        raise ConfigError(f"{key}.uneven must be in [0, spacing/2 = {spacing / 2:g}), got {uneven}")
    rung_friction = _num(lad, "friction", key, default=friction, positive=True)
    climb = goal.get("climb_rungs", n)
    if not isinstance(climb, int) or isinstance(climb, bool) or not 1 <= climb <= n:
        raise ConfigError(f"{where}: goal.climb_rungs must be an integer in [1, {n}], got {climb!r}")
    if offsets is not None:
        offs = np.asarray(offsets, dtype=float)
        if offs.shape != (n,) or not np.all(np.isfinite(offs)) or np.any(np.abs(offs) > spacing / 2):
            raise ConfigError(f"offsets: expected {n} finite values within +-{spacing / 2:g} m, got {offsets!r}")
    elif uneven > 0:
        offs = np.random.default_rng(seed).uniform(-uneven, uneven, n)
    else:
        offs = np.zeros(n)
    theta = math.radians(incl)
    rungs = []
    for i in range(n):
        z = first + i * spacing + offs[i]
        rungs.append(Rung(i, np.array([distance + z / math.tan(theta), 0.0, z]), radius, width, rung_friction))
    ladder = Ladder(tuple(rungs), theta, width, distance, offs, spacing)
    return Terrain(
        "ladder", friction, ladder=ladder, climb_rungs=climb, seed=seed if offsets is None else None, source=raw
    )


def terrain_from_dict(d: dict) -> Terrain:
    """Rebuild a terrain from :meth:`Terrain.to_dict` (identical geometry, same fingerprint)."""
    offsets = d.get("offsets")
    t = load_terrain(d["source"], seed=d.get("seed"), offsets=offsets)
    return Terrain(
        t.kind, t.ground_friction, t.ladder, t.goal_distance, t.goal_tolerance, t.climb_rungs, d.get("seed"), t.source
    )


def _section(raw: dict, name: str, where: str, allowed: set[str]) -> dict:
    sec = raw.get(name, {})
    if not isinstance(sec, dict):
        raise ConfigError(f"{where}: {name} must be a mapping")
    unknown = sorted(set(sec) - allowed)
    if unknown:
        raise ConfigError(f"{where}: {name}: unknown key(s) {unknown}; expected some of {sorted(allowed)}")
    return sec


def _num(d: dict, key: str, where: str, *, default: float | None = None, positive: bool = False) -> float:
    value = d.get(key, default)
    if value is None:
        raise ConfigError(f"{where}.{key} is required")
    if not isinstance(value, int | float) or isinstance(value, bool) or not math.isfinite(value):
        raise ConfigError(f"{where}.{key} must be a number, got {value!r}")
    if positive and value <= 0:
        raise ConfigError(f"{where}.{key} must be > 0, got {value}")
    return float(value)
