"""Terrains from ``configs/terrain/*.yaml``: contact surfaces, obstacles and a goal region.

A :class:`Terrain` is what its generator (:mod:`natmo.world.generators`) made of a YAML file:
patches (ground, stair treads, stepping stones, landings), bars (rungs, rails, handrails),
obstacles (boxes) and a :class:`~natmo.world.surfaces.Goal`. The same value feeds the planner
(contact candidates, collision geometry) and the MuJoCo scene (``natmo.envs``), so both see
identical geometry. Random parts (a ladder's uneven rungs, stepping stones, obstacles) are drawn
from a seed, so ``load_terrain(path, seed=s)`` is reproducible; :attr:`Terrain.fingerprint`
identifies the drawn geometry and is stored in Plans.

Kinds (the YAML ``type``): ``flat``, ``stairs``, ``stones``, ``ladder``, ``surfaces``. Frames: the
robot starts at the origin facing +x, the ground is z = 0.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from natmo.errors import ConfigError
from natmo.io import names_a_path, read_yaml
from natmo.robot.config import builtin_config_dir
from natmo.robot.contacts import FootContact, Stance
from natmo.schema import OPTIONAL, REQUIRED, Bool, Const, ListOf, Num, Section, Str, Tagged, fail, validate
from natmo.world.generators import GENERATORS, Ladder, Rung
from natmo.world.surfaces import Bar, Goal, Patch, check_surfaces, polygon_area, polygon_clip
from natmo.world.types import Failure, TerrainKind

__all__ = [
    "Rung",
    "Ladder",
    "Terrain",
    "load_terrain",
    "builtin_terrain",
    "terrain_from_dict",
    "with_friction",
    "stance_on",
    "TERRAIN_SCHEMA",
    "FAMILY_SECTIONS",
    "FAMILY_TOP_KEYS",
    "FAMILY_INTEGERS",
    "family_keys",
]

FORMAT_VERSION = 1

#: The most rungs a ladder may have (a 30 m ladder at 0.3 m spacing): more would only make the
#: collision checker and the scene slow before any planning budget applies.
MAX_RUNGS = 100
#: The most treads, stones per row, obstacles or hand-written surfaces of a terrain.
MAX_PARTS = 100
_GROUND = Section({"friction": Num(gt=0, default=0.8)})
_POINT2 = ListOf(Num(), length=2)
_POINT3 = ListOf(Num(), length=3)
_OBSTACLE = Section(
    {
        "name": Str(default=OPTIONAL),
        "center": ListOf(Num(), min_len=2),
        "size": ListOf(Num(gt=0), length=3),
        "yaw": Num(default=0.0),
    }
)
_OBSTACLES = ListOf(_OBSTACLE, default=[])
_TOL = {"tolerance": Num(gt=0, default=0.1), "yaw_tolerance": Num(gt=0, default=0.2)}
_HALF_RANGE = ListOf(Num(), length=2)
_NAME, _FRICTION = Str(default=OPTIONAL), Num(gt=0, default=0.8)
_PATCH = Section(
    {"name": _NAME, "corners": ListOf(_POINT3, min_len=3), "friction": _FRICTION, "thickness": Num(ge=0, default=0.0)}
)
_BOX = Section(
    {
        "name": _NAME,
        "center": _POINT3,
        "size": ListOf(Num(gt=0), length=2),
        "yaw": Num(default=0.0),
        "friction": _FRICTION,
        "thickness": Num(gt=0, default=OPTIONAL),
    }
)
_BAR = Section(
    {
        "name": _NAME,
        "from": _POINT3,
        "to": _POINT3,
        "radius": Num(gt=0, le=0.1),
        "friction": _FRICTION,
        "graspable": Bool(default=True),
        "standable": Bool(default=False),
    }
)

#: A terrain YAML file (``configs/terrain/*.yaml``), by its ``type``.
TERRAIN_SCHEMA = Tagged(
    "type",
    {
        "flat": Section(
            {
                "format": Const(FORMAT_VERSION),
                "ground": _GROUND,
                "goal": Section(
                    {
                        "distance": Num(gt=0, default=OPTIONAL),
                        "bearing": Num(ge=-3.5, le=3.5, default=OPTIONAL),
                        "x": Num(default=OPTIONAL),
                        "y": Num(default=OPTIONAL),
                        "yaw": Num(ge=-3.5, le=3.5, default=OPTIONAL),
                        **_TOL,
                    },
                    default=REQUIRED,
                ),
                "obstacles": _OBSTACLES,
                "random_obstacles": Num(integer=True, ge=0, le=10, default=0),
            }
        ),
        "stairs": Section(
            {
                "format": Const(FORMAT_VERSION),
                "ground": _GROUND,
                "goal": Section({"tolerance": Num(gt=0, default=0.2)}),
                "stairs": Section(
                    {
                        "count": Num(integer=True, ge=1, le=MAX_PARTS),
                        "rise": Num(gt=0, le=0.3),
                        "run": Num(ge=0.15, le=1.0),
                        "width": Num(ge=0.4, le=5.0, default=1.0),
                        "distance": Num(gt=0.15, le=5.0, default=0.45),
                        "landing": Num(ge=0.5, le=5.0, default=1.2),
                        "handrails": Num(integer=True, ge=0, le=2, default=0),
                        "handrail_height": Num(ge=0.5, le=1.3, default=0.9),
                        "handrail_radius": Num(gt=0, le=0.05, default=0.02),
                        "friction": Num(gt=0, default=OPTIONAL),
                    },
                    default=REQUIRED,
                ),
            }
        ),
        "stones": Section(
            {
                "format": Const(FORMAT_VERSION),
                "ground": _GROUND,
                "goal": Section({"tolerance": Num(gt=0, default=0.2)}),
                "stones": Section(
                    {
                        "count": Num(integer=True, ge=1, le=MAX_PARTS),
                        "size": _HALF_RANGE,
                        "gap": _HALF_RANGE,
                        "height": _HALF_RANGE,
                        "lateral": Num(ge=0, le=0.2, default=0.03),
                        "row_gap": Num(ge=0.0, le=0.4, default=0.04),
                        "depth": Num(gt=0, le=2.0, default=0.3),
                        "platform": Num(ge=0.4, le=3.0, default=0.6),
                        "friction": Num(gt=0, default=0.8),
                    },
                    default=REQUIRED,
                ),
            }
        ),
        "ladder": Section(
            {
                "format": Const(FORMAT_VERSION),
                "ground": _GROUND,
                "goal": Section(
                    {
                        "distance": Num(gt=0, default=OPTIONAL),
                        "tolerance": Num(gt=0, default=0.1),
                        "climb_rungs": Num(integer=True, ge=1, default=OPTIONAL),
                    }
                ),  # fmt: skip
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
                        "landing": Section(
                            {
                                "depth": Num(ge=0.4, le=5.0, default=1.0),
                                "width": Num(ge=0.4, le=5.0, default=1.2),
                                "rail_extension": Num(ge=0.0, le=2.0, default=1.1),
                            },
                            default=OPTIONAL,
                        ),
                    },
                    default=REQUIRED,
                ),
            }
        ),
        "surfaces": Section(
            {
                "format": Const(FORMAT_VERSION),
                "ground": Section({"friction": Num(gt=0, default=0.8), "standable": Bool(default=True)}),
                "floor": Num(le=0.0, default=0.0),
                "surfaces": ListOf(Tagged("type", {"patch": _PATCH, "box": _BOX, "bar": _BAR}), min_len=1),
                "obstacles": _OBSTACLES,
                "goal": Section(
                    {
                        "x": Num(),
                        "y": Num(),
                        "z": Num(default=0.0),
                        "surface": Str(default=OPTIONAL),
                        "yaw": Num(ge=-3.5, le=3.5, default=OPTIONAL),
                        **_TOL,
                    },  # fmt: skip
                    default=REQUIRED,
                ),
            }
        ),
    },
)

#: Per kind, the YAML section a bench family's keys are drawn into (``natmo.bench.suite``), and the keys.
FAMILY_SECTIONS: dict[str, tuple[str | None, frozenset[str]]] = {
    "ladder": (
        "ladder",
        frozenset(
            {"uneven", "spacing", "inclination_deg", "first_height", "distance", "rung_radius", "width", "rungs"}
        ),
    ),  # fmt: skip
    "flat": ("goal", frozenset({"distance", "tolerance", "bearing", "yaw", "x", "y"})),
    "stairs": ("stairs", frozenset({"count", "rise", "run", "width", "handrails", "handrail_height", "distance"})),
    "stones": ("stones", frozenset({"count", "lateral", "row_gap"})),
    "surfaces": (None, frozenset()),
}
#: Family keys outside their kind's section: at the document's top level.
FAMILY_TOP_KEYS = {"flat": frozenset({"random_obstacles"})}
#: Family keys whose values are whole numbers: drawn uniformly among the integers of [lo, hi].
FAMILY_INTEGERS = frozenset({"rungs", "count", "handrails", "random_obstacles"})


def family_keys(kind: str) -> dict[str, str | None]:
    """A kind's family keys -> the section that holds each (None: the document's top level)."""
    section, keys = FAMILY_SECTIONS[kind]
    return {**{k: section for k in keys}, **{k: None for k in FAMILY_TOP_KEYS.get(kind, ())}}


@dataclass(frozen=True)
class Terrain:
    """Contact surfaces, obstacles and the goal of a task.

    Attributes:
        kind: The generator's kind (``"flat"``, ``"stairs"``, ``"stones"``, ``"ladder"``, ``"surfaces"``).
        ground_friction: Friction of the floor plane.
        surfaces: The :class:`~natmo.world.surfaces.Patch` and :class:`~natmo.world.surfaces.Bar` values.
        obstacles: The :class:`~natmo.world.surfaces.Obstacle` boxes.
        goal: Where the plan ends (:class:`~natmo.world.surfaces.Goal`).
        floor: Height of the floor plane [m] (below zero over a pit of stepping stones).
        ladder: A ladder terrain's parameters as drawn (rungs, inclination; None for other kinds).
        climb_rungs: A ladder without a landing: the goal puts both feet on this rung (1 = the first).
        seed: The seed the geometry was drawn with (None if nothing was random).
        source: The configuration mapping it was built from.
    """

    kind: TerrainKind
    ground_friction: float
    surfaces: tuple = ()
    obstacles: tuple = ()
    goal: Goal | None = None
    floor: float = 0.0
    ladder: Ladder | None = None
    climb_rungs: int = 0
    seed: int | None = None
    source: dict = field(default_factory=dict, repr=False)
    by_name: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.kind not in tuple(TerrainKind):
            raise ConfigError(f"terrain: kind must be one of {[k.value for k in TerrainKind]}, got {self.kind!r}")
        object.__setattr__(self, "kind", TerrainKind(self.kind))
        object.__setattr__(self, "by_name", {s.name: s for s in self.surfaces})

    @property
    def patches(self) -> tuple[Patch, ...]:
        return tuple(s for s in self.surfaces if isinstance(s, Patch))

    @property
    def bars(self) -> tuple[Bar, ...]:
        return tuple(s for s in self.surfaces if isinstance(s, Bar))

    @property
    def goal_tolerance(self) -> float:
        """Radius of the goal region [m]."""
        return float(self.goal.tolerance)

    @property
    def goal_distance(self) -> float:
        """Horizontal distance from the start (the origin) to the goal's centre [m]."""
        return float(np.hypot(*self.goal.position[:2]))

    def surface(self, name: str) -> Patch | Bar:
        """The surface of that name.

        Raises:
            ConfigError: The terrain has no such surface.
        """
        found = self.by_name.get(name)
        if found is None:
            raise ConfigError(f"terrain: no surface {name!r} on this {self.kind} terrain")
        return found

    def has_surface(self, name: str) -> bool:
        return name in self.by_name

    def to_dict(self) -> dict[str, Any]:
        """A plain description of the drawn geometry (stored in Plans; rebuilt by :func:`terrain_from_dict`)."""
        d: dict[str, Any] = {"source": self.source, "seed": self.seed}
        if self.ladder is not None:
            d["offsets"] = [round(float(o), 12) for o in self.ladder.offsets]
        return d

    def surface_friction(self, surface: str) -> float:
        """Friction coefficient of a surface by name (``"ground"``, ``"rung 3"``).

        Raises:
            ConfigError: A surface that the terrain does not have.
        """
        return float(self.surface(surface).friction)

    def surface_at(self, point) -> str:
        """The surface a contact at ``point`` [m] is on: a patch under it within 5 cm of its plane,
        else the bar whose axis is nearest, else the nearest patch."""
        p = np.asarray(point, dtype=float)
        best, dist = None, np.inf
        for s in self.surfaces:
            if isinstance(s, Patch):
                d = abs(s.height_at(p) - p[2]) if s.contains(p) else np.inf
                d = d if d < 0.05 else np.inf
            else:
                d = s.distance(p) - s.radius
            if d < dist:
                best, dist = s, d
        if best is None:
            best = min(self.patches, key=lambda s: abs(s.height_at(p) - p[2]), default=None)
        if best is None:
            raise ConfigError(f"terrain: no surface near {p.round(3).tolist()}")
        return best.name

    def friction_at(self, point) -> float:
        """Friction of the surface a contact at ``point`` [m] is on (:meth:`surface_at`)."""
        return self.surface_friction(self.surface_at(point))

    @property
    def fingerprint(self) -> str:
        """Hex digest of the drawn geometry: equal for the same config and seed."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:16]


def with_friction(contact, terrain: Terrain, surface: str | None = None):
    """The contact as it is on the terrain: a foot gets its surface's friction and the support it has.

    * A sole on a bar (a rung) touches it along a line across the sole, not over its rectangle:
      its corners become the two ends of that line (the bar's top line, within the sole), so its
      centre of pressure stays on the bar and it cannot hold a moment about the bar. (Measured: a
      3-contact climbing stance balanced with the rectangle at margin 0.033 needed more than 80 %
      of the remaining hand's grasp bound with the line, and fell in MuJoCo.) A sole not resting
      on the bar's top (its axis more than 1 cm off the sole's plane, or outside the sole) keeps
      its rectangle.
    * A sole over a patch's edge (a stepping stone smaller than the foot) is supported where it
      overlaps the patch: its corners become that overlap's polygon.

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
    if not isinstance(contact, FootContact):
        return contact
    surface = terrain.surface_at(contact.pose.translation) if surface is None else surface
    surf = terrain.surface(surface)
    out = replace(contact, friction=float(surf.friction))
    if len(contact.corners) == 0:
        return out
    corners = _bar_line(contact, surf) if isinstance(surf, Bar) else _patch_overlap(contact, surf)
    return out if corners is None else replace(out, corners=corners)


def _bar_line(contact, bar: Bar) -> np.ndarray | None:
    """The two ends of a bar's top line across a sole, in the sole frame (None: not resting on it)."""
    la, lb = (contact.pose.actInv(np.asarray(p, float)) for p in (bar.a, bar.b))
    if abs(la[2] + bar.radius) > 0.01 or abs(lb[2] + bar.radius) > 0.01:
        return None
    xs, ys = contact.corners[:, 0], contact.corners[:, 1]
    lo, hi = np.array([xs.min(), ys.min()]), np.array([xs.max(), ys.max()])
    d = lb[:2] - la[:2]
    t0, t1 = 0.0, 1.0  # Liang-Barsky: the part of the line segment inside the sole's rectangle
    for k in range(2):
        if abs(d[k]) < 1e-12:
            if not lo[k] <= la[k] <= hi[k]:
                return None
            continue
        ta, tb = (lo[k] - la[k]) / d[k], (hi[k] - la[k]) / d[k]
        t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
    if t1 - t0 < 1e-9:
        return None
    return np.array([la[:2] + t0 * d, la[:2] + t1 * d])


def _patch_overlap(contact, patch: Patch) -> np.ndarray | None:
    """The sole's support polygon on a patch it overhangs, in the sole frame (None: all on it)."""
    if patch.infinite:
        return None
    pose = contact.pose
    sole = np.array([(pose.rotation @ [x, y, 0.0] + pose.translation)[:2] for x, y in contact.corners])
    full = abs(polygon_area(sole))
    if full < 1e-9:
        return None
    if polygon_area(sole) < 0:
        sole = sole[::-1]
    inside = polygon_clip(sole, patch.footprint())
    area = abs(polygon_area(inside))
    if area >= full * (1 - 1e-6) or area < 1e-9:
        return None
    local = [pose.actInv(patch.point_at(p))[:2] for p in inside]
    return np.array(local)


def stance_on(stance, terrain: Terrain, surfaces: dict | None = None):
    """The stance with every contact as it is on the terrain (:func:`with_friction`); ``surfaces``
    names a contact's surface (else its position tells)."""

    surfaces = surfaces or {}
    named = {n: s for n, s in surfaces.items() if isinstance(s, str)}
    return Stance([with_friction(c, terrain, named.get(c.name)) for c in stance.contacts])


def builtin_terrain(name: str) -> Path:
    """Path of a shipped terrain config (``"ladder"``, ``"flat"``, ``"stairs"``...)."""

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
        seed: Seed of the random parts (a ladder's uneven rung offsets, stones, obstacles).
        offsets: A ladder's explicit per-rung offsets [m] instead of drawing them.

    Raises:
        ConfigError: Missing file or malformed config, or surfaces no plan can use (overlapping,
            facing down, a goal inside an obstacle); the message names the file, key and value.
    """
    if isinstance(config, dict):
        raw, where = config, "terrain"
    else:
        p = terrain_file(config)
        raw = read_yaml(p, what="terrain config file")
        where = str(p)
    doc = validate(TERRAIN_SCHEMA, raw, where)
    kind = doc["type"]
    if kind == "stones":
        for key in ("size", "gap", "height"):
            lo, hi = doc["stones"][key]
            if not lo <= hi:
                fail(where, f"stones.{key}", "must be [low, high] with low <= high", [lo, hi])
        if doc["stones"]["size"][0] <= 0.05:
            fail(where, "stones.size", "stones must be larger than 5 cm", doc["stones"]["size"])
    if offsets is not None:
        if kind != "ladder":
            raise ConfigError(f"offsets: only a ladder has rung offsets, this terrain is {kind!r}")
        n, spacing = doc["ladder"]["rungs"], doc["ladder"]["spacing"]
        offs = np.asarray(offsets, dtype=float)
        if offs.shape != (n,) or not np.all(np.isfinite(offs)) or np.any(np.abs(offs) > spacing / 2):
            raise ConfigError(f"offsets: expected {n} finite values within +-{spacing / 2:g} m, got {offsets!r}")
    gen = GENERATORS[kind](doc, where, seed) if kind != "ladder" else GENERATORS[kind](doc, where, seed, offsets)
    check_surfaces(gen.surfaces, gen.obstacles, gen.goal, where)
    if gen.ladder is not None:
        _refuse_overlaps(gen.ladder, where)
    # the seed is recorded where it drew something (a ladder's: unless its offsets were given)
    random = kind == "stones" or (kind == "flat" and doc["random_obstacles"] > 0)
    random = random or (kind == "ladder" and offsets is None)
    return Terrain(
        kind,
        doc["ground"]["friction"],
        gen.surfaces,
        gen.obstacles,
        gen.goal,
        gen.floor,
        gen.ladder,
        gen.climb_rungs,
        seed if random else None,
        raw,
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
    t = load_terrain(d["source"], seed=d.get("seed"), offsets=d.get("offsets"))
    return replace(t, seed=d.get("seed"))
