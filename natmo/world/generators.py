"""Terrain generators: each terrain kind of ``configs/terrain/*.yaml`` as contact surfaces.

A kind is a generator of :mod:`~natmo.world.surfaces` (patches, bars, obstacles) and a
:class:`~natmo.world.surfaces.Goal`, nothing more: the planner never asks which kind it plans on.

* ``flat``: the ground; a goal pose (``distance``/``bearing`` or ``x``/``y``, optional ``yaw``);
  boxes on the way (``obstacles``, or ``random_obstacles`` drawn from the seed).
* ``stairs``: ``count`` treads of ``rise`` and ``run`` up to a top landing; ``handrails`` 0, 1
  (left) or 2 bars along the flight at ``handrail_height`` above the nosings.
* ``stones``: two rows of square stones, one a foot's (sizes, gaps and heights drawn from the
  seed), over a pit between a start and a goal platform.
* ``ladder``: rungs (bars a hand grasps and a foot stands on) between two rails (bars a hand
  grasps at any height); optionally a ``landing`` at the top, the rails running on above it.
* ``surfaces``: patches, bars and obstacles written by hand.

Frames: the robot starts at the origin facing +x; the ground is z = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from natmo.schema import fail
from natmo.world.surfaces import Bar, Goal, Obstacle, Patch, rectangle
from natmo.world.types import GROUND

__all__ = ["Rung", "Ladder", "Generated", "GENERATORS", "RAIL_RADIUS", "ground_patch"]

#: Radius of a ladder's rails [m].
RAIL_RADIUS = 0.025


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

    def bar(self) -> Bar:
        half = np.array([0.0, 0.5 * self.length, 0.0])
        return Bar(f"rung {self.index}", self.center - half, self.center + half, self.radius, self.friction)


@dataclass(frozen=True)
class Ladder:
    """A straight ladder of rungs between two rails (the parameters its generator drew).

    Attributes:
        rungs: The rungs, bottom first.
        inclination: Angle of the rails from the ground [rad].
        width: Distance between the rails [m].
        distance: Horizontal distance from the origin to the rails' foot [m].
        offsets: The per-rung height offsets that were applied [m].
        spacing: Nominal vertical rung spacing [m].
        rail_top: Height of the rails' top [m] (one spacing above the last rung, or above a landing).
    """

    rungs: tuple[Rung, ...]
    inclination: float
    width: float
    distance: float
    offsets: np.ndarray
    spacing: float
    rail_top: float | None = None

    def rail_x(self, z: float) -> float:
        """x of the rails' centre line at height z [m]."""
        return self.distance + z / math.tan(self.inclination)

    @property
    def top(self) -> float:
        """Height of the rails' top [m]."""
        return self.rail_top if self.rail_top is not None else self.rungs[-1].height + self.spacing


@dataclass(frozen=True)
class Generated:
    """What a generator returns: the surfaces, obstacles and goal, and kind-specific values."""

    surfaces: tuple
    obstacles: tuple
    goal: Goal
    floor: float = 0.0
    ladder: Ladder | None = None
    climb_rungs: int = 0


def ground_patch(friction: float, height: float = 0.0) -> Patch:
    """The infinite ground plane at ``height`` [m]."""
    return Patch(GROUND, rectangle([0.0, 0.0, height], [2.0, 2.0]), friction, 0.0, infinite=True)


def _box_patch(name: str, center_xy, size_xy, top: float, friction: float, depth: float, yaw: float = 0.0) -> Patch:
    return Patch(name, rectangle([center_xy[0], center_xy[1], top], size_xy, yaw=yaw), friction, depth)


def _obstacle(o: dict, name: str) -> Obstacle:
    size = np.asarray(o["size"], float)
    c = list(o["center"]) + ([0.5 * size[2]] if len(o["center"]) == 2 else [])
    return Obstacle(o.get("name", name), np.asarray(c, float), 0.5 * size, float(o.get("yaw", 0.0)))


def _random_obstacles(n: int, start, goal, rng: np.random.Generator) -> list[Obstacle]:
    """``n`` boxes near the straight way from ``start`` to ``goal`` (xy), clear of both ends."""
    out = []
    d = np.asarray(goal[:2], float) - np.asarray(start[:2], float)
    length = float(np.linalg.norm(d))
    if length < 1.6:
        return out
    u = d / length
    perp = np.array([-u[1], u[0]])
    for i in range(n):
        size = rng.uniform([0.2, 0.2, 0.4], [0.5, 0.5, 1.0])
        s = rng.uniform(0.8, length - 0.8)
        off = rng.uniform(-0.15, 0.15)
        c = np.asarray(start[:2]) + s * u + off * perp
        yaw = float(math.atan2(u[1], u[0]) + rng.uniform(-0.5, 0.5))
        out.append(Obstacle(f"box {i}", np.array([c[0], c[1], 0.5 * size[2]]), 0.5 * size, yaw))
    return out


def flat(doc: dict, where: str, seed) -> Generated:
    g = doc["goal"]
    if "x" in g or "y" in g:
        if "distance" in g or "bearing" in g:
            fail(where, "goal", "give the goal as x and y, or as distance and bearing, not both", g)
        x, y = float(g.get("x", 0.0)), float(g.get("y", 0.0))
    elif "distance" in g:
        bearing = float(g.get("bearing", 0.0))
        x, y = g["distance"] * math.cos(bearing), g["distance"] * math.sin(bearing)
    else:
        fail(where, "goal", "needs x and y, or a distance (and a bearing)", g)
    if math.hypot(x, y) < 1e-6 and "yaw" not in g:
        fail(where, "goal", "the goal is where the robot starts; move it or give a yaw to turn to", g)
    goal = Goal(np.array([x, y, 0.0]), g["tolerance"], GROUND, g.get("yaw"), g["yaw_tolerance"])
    obstacles = [_obstacle(o, f"obstacle {i}") for i, o in enumerate(doc.get("obstacles", []))]
    n = int(doc.get("random_obstacles", 0))
    obstacles += _random_obstacles(n, [0.0, 0.0], [x, y], np.random.default_rng([0x0B57, 0 if seed is None else seed]))
    return Generated((ground_patch(doc["ground"]["friction"]),), tuple(obstacles), goal)


def stairs(doc: dict, where: str, seed) -> Generated:
    s, friction = doc["stairs"], doc["ground"]["friction"]
    n, rise, run, width, x0 = s["count"], s["rise"], s["run"], s["width"], s["distance"]
    mu = s.get("friction", friction)
    surfaces: list = [ground_patch(friction)]
    for i in range(1, n + 1):
        depth = run if i < n else s["landing"]
        cx = x0 + (i - 1) * run + 0.5 * depth
        surfaces.append(
            _box_patch(f"tread {i}" if i < n else "landing", [cx, 0.0], [depth, width], i * rise, mu, i * rise)
        )
    h = s["handrail_height"]
    ends = (np.array([x0 - 0.3, 0.0, h]), np.array([x0 + (n - 1) * run, 0.0, h + n * rise]))
    top = np.array([x0 + (n - 1) * run + 0.8 * s["landing"], 0.0, h + n * rise])
    for side, sign in (("left", 1.0), ("right", -1.0))[: s["handrails"]]:
        y = np.array([0.0, sign * (0.5 * width + 0.06), 0.0])
        r = s["handrail_radius"]
        surfaces.append(Bar(f"handrail {side}", ends[0] + y, ends[1] + y, r, mu, graspable=True, standable=False))
        surfaces.append(Bar(f"handrail {side} top", ends[1] + y, top + y, r, mu, graspable=True, standable=False))
    gx = x0 + (n - 1) * run + min(0.5 * s["landing"], 0.4)
    goal = Goal(np.array([gx, 0.0, n * rise]), doc["goal"]["tolerance"], "landing")
    return Generated(tuple(surfaces), (), goal)


def stones(doc: dict, where: str, seed) -> Generated:
    s = doc["stones"]
    mu, rng = s["friction"], np.random.default_rng([0x5701, 0 if seed is None else seed])
    pit = -s["depth"]
    (slo, shi), (glo, ghi), (hlo, hhi) = s["size"], s["gap"], s["height"]
    start_len = s["platform"]
    surfaces: list = [_box_patch("start", [start_len / 2 - 0.35, 0.0], [start_len, 0.7], 0.0, mu, s["depth"])]
    x_start = start_len - 0.35
    ends = []
    # two rows, a foot's each: a stone's inner edge is half the rows' gap (plus a jitter) off the
    # centre line, so the rows never overlap whatever the sizes
    for row, sign in (("left", 1.0), ("right", -1.0)):
        x = x_start + (float(rng.uniform(0.0, 0.5 * shi)) if row == "right" else 0.0)
        for i in range(s["count"]):
            size = float(rng.uniform(slo, shi))
            x += float(rng.uniform(glo, ghi)) + 0.5 * size
            inner = 0.5 * s["row_gap"] + float(rng.uniform(0.0, s["lateral"]))
            top = float(rng.uniform(hlo, hhi))
            cy = sign * (inner + 0.5 * size)
            surfaces.append(_box_patch(f"stone {row} {i}", [x, cy], [size, size], top, mu, top - pit))
            x += 0.5 * size
        ends.append(x)
    gx0 = max(ends) + float(rng.uniform(glo, ghi))
    surfaces.append(_box_patch("goal", [gx0 + start_len / 2, 0.0], [start_len, 0.7], 0.0, mu, s["depth"]))
    goal = Goal(np.array([gx0 + 0.25, 0.0, 0.0]), doc["goal"]["tolerance"], "goal")
    return Generated(tuple(surfaces), (), goal, floor=pit)


def ladder(doc: dict, where: str, seed, offsets=None) -> Generated:
    lad, friction, g = doc["ladder"], doc["ground"]["friction"], doc["goal"]
    n, spacing = lad["rungs"], lad["spacing"]
    if lad["uneven"] >= spacing / 2:
        fail(where, "ladder.uneven", f"must be in [0, spacing/2 = {spacing / 2:g})", lad["uneven"])
    landing = lad.get("landing")
    climb = g.get("climb_rungs", n)
    if climb > n:
        fail(where, "goal.climb_rungs", f"must be an integer in [1, ladder.rungs = {n}]", climb)
    if landing is not None and "climb_rungs" in g:
        fail(where, "goal.climb_rungs", "a ladder with a landing ends on the landing; leave climb_rungs out", climb)
    if offsets is not None:
        offs = np.asarray(offsets, dtype=float)
    elif lad["uneven"] > 0:
        offs = np.random.default_rng(seed).uniform(-lad["uneven"], lad["uneven"], n)
    else:
        offs = np.zeros(n)
    theta = math.radians(lad["inclination_deg"])
    distance, mu = lad["distance"], lad.get("friction", friction)
    rungs = []
    for i in range(n):
        z = lad["first_height"] + i * spacing + offs[i]
        rungs.append(Rung(i, np.array([distance + z / math.tan(theta), 0.0, z]), lad["rung_radius"], lad["width"], mu))
    surfaces: list = [ground_patch(friction), *(r.bar() for r in rungs)]
    nominal = Ladder(tuple(rungs), theta, lad["width"], distance, offs, spacing)
    if landing is None:
        top = nominal.top
        goal_rung = rungs[climb - 1]
        goal = Goal(goal_rung.center.copy(), 0.5, goal_rung.bar().name)
    else:
        z = lad["first_height"] + n * spacing  # the landing's top: where the next rung would be
        x = nominal.rail_x(z) + lad["rung_radius"] + 0.02
        depth, wide = landing["depth"], landing["width"]
        surfaces.append(_box_patch("landing", [x + 0.5 * depth, 0.0], [depth, wide], z, mu, z))
        top = z + landing["rail_extension"]
        goal = Goal(np.array([x + min(0.35, 0.5 * depth), 0.0, z]), 0.25, "landing")
    for side, sign in (("left", 1.0), ("right", -1.0)):
        y = sign * (0.5 * lad["width"] + RAIL_RADIUS)
        a = np.array([nominal.rail_x(0.0), y, 0.0])
        z_bend = nominal.top if landing is None else lad["first_height"] + n * spacing
        b = np.array([nominal.rail_x(z_bend), y, z_bend])
        surfaces.append(Bar(f"rail {side}", a, b, RAIL_RADIUS, mu, graspable=True, standable=False))
        if top > z_bend + 1e-9:  # above a landing the rails run on vertically
            surfaces.append(Bar(f"rail {side} top", b, b + [0.0, 0.0, top - z_bend], RAIL_RADIUS, mu, standable=False))
    view = Ladder(tuple(rungs), theta, lad["width"], distance, offs, spacing, rail_top=top)
    return Generated(tuple(surfaces), (), goal, ladder=view, climb_rungs=climb if landing is None else n)


def hand_written(doc: dict, where: str, seed) -> Generated:
    surfaces: list = []
    ground = doc.get("ground")
    if ground is not None and ground.get("standable", True):
        surfaces.append(ground_patch(ground["friction"]))
    for i, s in enumerate(doc["surfaces"]):
        name = s.get("name", f"surface {i}")
        mu = s.get("friction", 0.8)
        if s["type"] == "patch":
            surfaces.append(Patch(name, np.asarray(s["corners"], float), mu, s.get("thickness", 0.0)))
        elif s["type"] == "box":
            c = s["center"]
            surfaces.append(_box_patch(name, c[:2], s["size"], c[2], mu, s.get("thickness", c[2]), s.get("yaw", 0.0)))
        else:
            surfaces.append(
                Bar(name, s["from"], s["to"], s["radius"], mu, s.get("graspable", True), s.get("standable", False))
            )
    obstacles = [_obstacle(o, f"obstacle {i}") for i, o in enumerate(doc.get("obstacles", []))]
    g = doc["goal"]
    goal = Goal(np.array([g["x"], g["y"], g.get("z", 0.0)]), g["tolerance"], g.get("surface"), g.get("yaw"),
                g["yaw_tolerance"])  # fmt: skip
    floor = float(doc.get("floor", 0.0))
    return Generated(tuple(surfaces), tuple(obstacles), goal, floor=floor)


#: Terrain kind -> its generator ``(checked document, where, seed) -> Generated``.
GENERATORS = {"flat": flat, "stairs": stairs, "stones": stones, "ladder": ladder, "surfaces": hand_written}
