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
from natmo.io import names_a_path, read_yaml
from natmo.robot.config import builtin_config_dir
from natmo.robot.contacts import FootContact, Stance
from natmo.schema import OPTIONAL, REQUIRED, Const, Num, Section, Tagged, fail, validate
from natmo.world.types import GROUND, GROUND_LEVEL, Failure, TerrainKind, surface_level

__all__ = [
    "Rung",
    "Ladder",
    "Terrain",
    "load_terrain",
    "builtin_terrain",
    "terrain_from_dict",
    "with_friction",
    "stance_on",
]

FORMAT_VERSION = 1

#: The most rungs a ladder may have (a 30 m ladder at 0.3 m spacing): more would only make the
#: collision checker and the scene slow before any planning budget applies.
MAX_RUNGS = 100
_GROUND = Section({"friction": Num(gt=0, default=0.8)})
_GOAL = {"tolerance": Num(gt=0, default=0.1), "climb_rungs": Num(integer=True, ge=1, default=OPTIONAL)}
#: A terrain YAML file (``configs/terrain/*.yaml``): flat ground, or ground and a ladder.
TERRAIN_SCHEMA = Tagged(
    "type",
    {
        "flat": Section(
            {
                "format": Const(FORMAT_VERSION),
                "ground": _GROUND,
                "goal": Section({"distance": Num(gt=0), **_GOAL}),
            }
        ),
        "ladder": Section(
            {
                "format": Const(FORMAT_VERSION),
                "ground": _GROUND,
                "goal": Section({"distance": Num(gt=0, default=OPTIONAL), **_GOAL}),
                "ladder": Section(
                    {
                        "rungs": Num(integer=True, ge=1, le=MAX_RUNGS),
                        "spacing": Num(gt=0),
                        "first_height": Num(gt=0),
                        "inclination_deg": Num(ge=30, le=90),
                        "rung_radius": Num(gt=0),
                        "width": Num(gt=0),
                        "distance": Num(gt=0),
                        "uneven": Num(ge=0, default=0.0),
                        "friction": Num(gt=0, default=OPTIONAL),  # default: the ground's
                    },
                    default=REQUIRED,
                ),
            }
        ),
    },
)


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

    def surface_at(self, point) -> str:
        """The surface a contact at ``point`` [m] is on: the ground for a point within 5 cm of it,
        else the rung whose axis is nearest (in the x-z plane)."""
        p = np.asarray(point, dtype=float)
        if self.ladder is None or p[2] < 0.05:
            return GROUND
        rung = min(self.ladder.rungs, key=lambda r: float(np.linalg.norm((p - r.center)[[0, 2]])))
        return f"rung {rung.index}"

    def friction_at(self, point) -> float:
        """Friction of the surface a contact at ``point`` [m] is on (:meth:`surface_at`)."""
        return self.surface_friction(self.surface_at(point))

    @property
    def fingerprint(self) -> str:
        """Hex digest of the drawn geometry: equal for the same config and seed."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:16]


def with_friction(contact, terrain: Terrain, surface: str | None = None):
    """The contact as it is on the terrain: a foot gets the friction of its surface, and a sole on a
    rung is supported along the rung's top line only.

    A sole on a round rung touches it along a line across the sole, not over its rectangle: its
    corners become the two ends of that line (at the rung's axis, the sole's width apart), so its
    centre of pressure stays on the rung and it cannot hold a pitch moment. (Measured: a 3-contact
    climbing stance balanced with the rectangle at margin 0.033 needed more than 80 % of the
    remaining hand's grasp bound with the line, and fell in MuJoCo.) A sole not resting on its
    rung's top (its axis more than 1 cm off the sole's plane or outside its length) keeps its
    rectangle.

    The one place a contact gets its friction from the terrain (the planner, ``verify_plan``, the
    validator's and the timing check's controller stances, the plan metrics and the climbing
    primitives all come here). A grasp is returned as it is (its bounds are the hand's).

    Args:
        contact: A :class:`~natmo.robot.contacts.Contact`.
        terrain: The terrain.
        surface: The surface it is on (``"ground"``, ``"rung 2"``); None: the one at its position
            (:meth:`Terrain.surface_at`).

    Raises:
        ConfigError: A surface the terrain does not have.
    """
    from dataclasses import replace

    if not isinstance(contact, FootContact):
        return contact
    surface = terrain.surface_at(contact.pose.translation) if surface is None else surface
    out = replace(contact, friction=terrain.surface_friction(surface))
    level = surface_level(surface)
    if level == GROUND_LEVEL or terrain.ladder is None or len(contact.corners) == 0:
        return out
    rung = terrain.ladder.rungs[level]
    local = contact.pose.actInv(np.asarray(rung.center, float))  # the rung's axis point in the sole frame
    xs = contact.corners[:, 0]
    if abs(local[2] + rung.radius) < 0.01 and xs.min() <= local[0] <= xs.max():
        half = float(np.max(np.abs(contact.corners[:, 1])))
        out = replace(out, corners=np.array([[local[0], half], [local[0], -half]]))
    return out


def stance_on(stance, terrain: Terrain, surfaces: dict | None = None):
    """The stance with every contact as it is on the terrain (:func:`with_friction`); ``surfaces``
    names a contact's surface (else its position tells)."""

    surfaces = surfaces or {}
    named = {n: s for n, s in surfaces.items() if isinstance(s, str)}
    return Stance([with_friction(c, terrain, named.get(c.name)) for c in stance.contacts])


def builtin_terrain(name: str) -> Path:
    """Path of a shipped terrain config (``"ladder"``, ``"flat"``)."""

    path = builtin_config_dir().parent / "terrain" / f"{name}.yaml"
    if not path.is_file():
        names = sorted(p.stem for p in path.parent.glob("*.yaml"))
        here = f"; for the file {name!r} here, write ./{name}" if Path(name).is_file() else ""
        raise ConfigError(f"unknown terrain {name!r}; shipped terrains are {names}{here}")
    return path


def terrain_file(config: str | Path) -> Path:
    """A terrain argument -> its YAML file: a path (a ``Path``, or text with a suffix or a separator,
    :func:`natmo.io.names_a_path`) as it is, any other text the shipped terrain of that name."""
    return Path(config) if names_a_path(config) else builtin_terrain(str(config))


def load_terrain(config: str | Path | dict, *, seed: int | None = None, offsets=None) -> Terrain:
    """Build a terrain from a YAML file, a shipped terrain name or a mapping.

    Args:
        config: Path to a YAML file, the name of a shipped terrain, or an already parsed mapping
            (text without a suffix or a path separator is a shipped name: :func:`terrain_file`).
        seed: Seed for the ladder's uneven rung offsets (ignored for flat ground).
        offsets: Explicit per-rung offsets [m] instead of drawing them (a ladder's ``rungs`` values).

    Raises:
        ConfigError: Missing file or malformed config; the message names the file, key and value.
    """
    if isinstance(config, dict):
        raw, where = config, "terrain"
    else:
        p = terrain_file(config)
        raw = read_yaml(p, what="terrain config file")
        where = str(p)
    doc = validate(TERRAIN_SCHEMA, raw, where)
    friction, goal = doc["ground"]["friction"], doc["goal"]
    if doc["type"] == "flat":
        return Terrain("flat", friction, goal_distance=goal["distance"], goal_tolerance=goal["tolerance"], source=raw)
    lad = doc["ladder"]
    n, spacing = lad["rungs"], lad["spacing"]
    if lad["uneven"] >= spacing / 2:
        fail(where, "ladder.uneven", f"must be in [0, spacing/2 = {spacing / 2:g})", lad["uneven"])
    climb = goal.get("climb_rungs", n)
    if climb > n:
        fail(where, "goal.climb_rungs", f"must be an integer in [1, ladder.rungs = {n}]", climb)
    if offsets is not None:
        offs = np.asarray(offsets, dtype=float)
        if offs.shape != (n,) or not np.all(np.isfinite(offs)) or np.any(np.abs(offs) > spacing / 2):
            raise ConfigError(f"offsets: expected {n} finite values within +-{spacing / 2:g} m, got {offsets!r}")
    elif lad["uneven"] > 0:
        offs = np.random.default_rng(seed).uniform(-lad["uneven"], lad["uneven"], n)
    else:
        offs = np.zeros(n)
    theta = math.radians(lad["inclination_deg"])
    distance, rung_friction = lad["distance"], lad.get("friction", friction)
    rungs = []
    for i in range(n):
        z = lad["first_height"] + i * spacing + offs[i]
        center = np.array([distance + z / math.tan(theta), 0.0, z])
        rungs.append(Rung(i, center, lad["rung_radius"], lad["width"], rung_friction))
    ladder = Ladder(tuple(rungs), theta, lad["width"], distance, offs, spacing)
    _refuse_overlaps(ladder, where)
    return Terrain(
        "ladder", friction, ladder=ladder, climb_rungs=climb, seed=seed if offsets is None else None, source=raw
    )


def _refuse_overlaps(ladder: Ladder, where: str) -> None:
    """ConfigError (with a ``rung overlap`` :class:`~natmo.world.types.Failure` in ``err.causes``)
    when two neighbouring rungs' cylinders intersect."""
    for a, b in zip(ladder.rungs, ladder.rungs[1:], strict=False):
        gap = float(np.linalg.norm(b.center - a.center))
        if gap < a.radius + b.radius:
            err = ConfigError(
                f"{where}: ladder: rungs {a.index} and {b.index} overlap: their axes are {gap:.3f} m apart, "
                f"less than their radii's sum ({a.radius + b.radius:g} m)"
            )
            err.causes = (Failure("rung overlap", f"rung {a.index}, rung {b.index}", gap),)
            raise err


def terrain_from_dict(d: dict) -> Terrain:
    """Rebuild a terrain from :meth:`Terrain.to_dict` (identical geometry, same fingerprint)."""
    offsets = d.get("offsets")
    t = load_terrain(d["source"], seed=d.get("seed"), offsets=offsets)
    return Terrain(
        t.kind, t.ground_friction, t.ladder, t.goal_distance, t.goal_tolerance, t.climb_rungs, d.get("seed"), t.source
    )
