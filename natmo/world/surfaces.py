"""Contact surfaces: what a terrain is made of, for the planner, the collision checker and MuJoCo.

A terrain (:class:`~natmo.world.terrain.Terrain`) is a set of contact surfaces, obstacles and a
goal region; its kind (``flat``, ``stairs``, ``stones``, ``ladder``, ``surfaces``) only says how
they were generated (:mod:`natmo.world.generators`). The planner reads nothing else:

* :class:`Patch`: a planar convex polygon with its normal and friction, the top of a solid of
  ``thickness`` below it -- the ground (``infinite``: the whole plane), a stair tread, a
  stepping stone, a landing. Feet stand on patches.
* :class:`Bar`: a cylinder between two points -- a ladder's rung or rail, a handrail. Hands grasp
  bars (``graspable``); feet stand on horizontal ones (``standable``).
* :class:`Obstacle`: a box the robot must not touch.
* :class:`Goal`: where the feet are to end: their midpoint within ``tolerance`` of ``position``
  (horizontally), optionally on one surface and at a heading.

Frames: world z is up; the robot starts at the origin facing +x. Lengths in metres, angles in
radians.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from natmo.errors import ConfigError
from natmo.world.types import Failure

__all__ = [
    "Patch",
    "Bar",
    "Obstacle",
    "Goal",
    "Surface",
    "MAX_PATCH_SLOPE_DEG",
    "rectangle",
    "check_surfaces",
    "polygon_clip",
]

#: The steepest patch a foot may stand on [deg]: steeper ones are refused (a wall is an obstacle).
MAX_PATCH_SLOPE_DEG = 30.0
#: Half the side of the square that stands for the infinite ground in footprint tests [m].
GROUND_HALF_SIZE = 50.0


@dataclass(frozen=True, eq=False)
class Patch:
    """A planar convex polygon a foot stands on, the top of a solid ``thickness`` deep.

    Attributes:
        name: Unique surface name (``"ground"``, ``"tread 2"``, ``"stone 5"``, ``"landing"``).
        vertices: ``(k, 3)`` corners in world coordinates, counter-clockwise seen from above.
        friction: Coulomb friction coefficient.
        thickness: Depth of the solid below the polygon [m] (its collision body and MuJoCo geom).
        infinite: The whole plane (the ground); ``vertices`` then only give the plane.
    """

    name: str
    vertices: np.ndarray
    friction: float = 0.8
    thickness: float = 0.0
    infinite: bool = False
    normal: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        v = np.asarray(self.vertices, dtype=float)
        object.__setattr__(self, "vertices", v)
        n = np.zeros(3)
        for a, b in zip(v, np.roll(v, -1, axis=0), strict=True):  # Newell's normal
            n += np.cross(a, b)
        norm = float(np.linalg.norm(n))
        object.__setattr__(self, "normal", n / norm if norm > 1e-12 else np.array([0.0, 0.0, 1.0]))

    @property
    def kind(self) -> str:
        return "patch"

    @property
    def center(self) -> np.ndarray:
        return self.vertices.mean(axis=0)

    @property
    def height(self) -> float:
        """Height of the polygon's centre [m]."""
        return float(self.center[2])

    def height_at(self, xy) -> float:
        """Height of the patch's plane above the point ``xy`` [m]."""
        n, c = self.normal, self.center
        return float(c[2] - (n[0] * (xy[0] - c[0]) + n[1] * (xy[1] - c[1])) / n[2])

    def point_at(self, xy) -> np.ndarray:
        """The point of the patch's plane above ``xy`` [m]."""
        return np.array([float(xy[0]), float(xy[1]), self.height_at(xy)])

    def footprint(self) -> np.ndarray:
        """The polygon seen from above, ``(k, 2)`` counter-clockwise (the ground: a large square)."""
        if self.infinite:
            h = GROUND_HALF_SIZE
            return np.array([[-h, -h], [h, -h], [h, h], [-h, h]])
        return self.vertices[:, :2]

    def contains(self, xy, margin: float = 0.0) -> bool:
        """Whether ``xy`` lies inside the footprint, at least ``margin`` [m] from its edges."""
        return polygon_margin(self.footprint(), np.asarray(xy, float)[:2]) >= margin

    def slope_deg(self) -> float:
        return math.degrees(math.acos(max(-1.0, min(1.0, float(self.normal[2])))))


@dataclass(frozen=True, eq=False)
class Bar:
    """A cylinder a hand grasps or a foot stands on (a rung, a rail, a handrail).

    Attributes:
        name: Unique surface name (``"rung 3"``, ``"rail left"``, ``"handrail right"``).
        a, b: The ends of its axis [m].
        radius: [m].
        friction: Coulomb friction coefficient.
        graspable: A hand may grasp it.
        standable: A foot may stand on it (a horizontal bar only).
    """

    name: str
    a: np.ndarray
    b: np.ndarray
    radius: float
    friction: float = 0.8
    graspable: bool = True
    standable: bool = True

    def __post_init__(self):
        object.__setattr__(self, "a", np.asarray(self.a, dtype=float))
        object.__setattr__(self, "b", np.asarray(self.b, dtype=float))

    @property
    def kind(self) -> str:
        return "bar"

    @property
    def center(self) -> np.ndarray:
        return 0.5 * (self.a + self.b)

    @functools.cached_property
    def length(self) -> float:
        return float(np.linalg.norm(self.b - self.a))

    @functools.cached_property
    def axis(self) -> np.ndarray:
        """Unit vector from ``a`` to ``b`` (computed once: a bar is frozen)."""
        axis = (self.b - self.a) / max(self.length, 1e-12)
        axis.flags.writeable = False
        return axis

    @property
    def height(self) -> float:
        """Height of the axis' midpoint [m]."""
        return float(self.center[2])

    @property
    def horizontal(self) -> bool:
        return abs(float(self.axis[2])) < 0.05

    def closest(self, point, margin: float = 0.0) -> np.ndarray:
        """The axis point nearest ``point``, kept ``margin`` [m] inside the ends."""
        s = float(np.dot(np.asarray(point, float) - self.a, self.axis))
        s = min(max(s, margin), max(self.length - margin, margin))
        return self.a + s * self.axis

    def distance(self, point) -> float:
        """Distance from ``point`` to the axis segment [m]."""
        return float(np.linalg.norm(np.asarray(point, float) - self.closest(point)))

    def top(self, point) -> np.ndarray:
        """The top of the bar above the axis point nearest ``point``: where a sole rests [m]."""
        return self.closest(point) + np.array([0.0, 0.0, self.radius])


@dataclass(frozen=True, eq=False)
class Obstacle:
    """A box the robot must not touch.

    Attributes:
        name: Unique name.
        center: Centre of the box [m].
        half_size: Half its extents along its own axes [m].
        yaw: Its rotation about world z [rad].
    """

    name: str
    center: np.ndarray
    half_size: np.ndarray
    yaw: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "center", np.asarray(self.center, dtype=float))
        object.__setattr__(self, "half_size", np.asarray(self.half_size, dtype=float))

    @property
    def rotation(self) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def footprint(self, inflate: float = 0.0) -> np.ndarray:
        """The box seen from above, grown by ``inflate`` [m], ``(4, 2)`` counter-clockwise."""
        hx, hy = self.half_size[0] + inflate, self.half_size[1] + inflate
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        return local @ self.rotation[:2, :2].T + self.center[:2]

    def contains_xy(self, xy, inflate: float = 0.0) -> bool:
        return polygon_margin(self.footprint(inflate), np.asarray(xy, float)[:2]) >= 0.0

    @property
    def top(self) -> float:
        return float(self.center[2] + self.half_size[2])

    @property
    def bottom(self) -> float:
        return float(self.center[2] - self.half_size[2])


@dataclass(frozen=True)
class Goal:
    """Where a plan ends: both feet down with their midpoint within ``tolerance`` of ``position``.

    Attributes:
        position: The feet's midpoint target [m] (its height is informative only).
        tolerance: Radius of the goal region, horizontally [m].
        surface: The surface both feet must end on (None: any).
        yaw: The heading the feet end at [rad] (None: any).
        yaw_tolerance: [rad].
        stand: The plan must end standing upright (the base as high above the feet as standing).
    """

    position: np.ndarray
    tolerance: float = 0.1
    surface: str | None = None
    yaw: float | None = None
    yaw_tolerance: float = 0.2
    stand: bool = True

    def reached(self, feet: dict[str, tuple[str, np.ndarray, float]]) -> bool:
        """Whether feet ``{name: (surface, position, yaw)}`` meet the goal (standing is the planner's test)."""
        if len(feet) < 2:
            return False
        if self.surface is not None and any(s != self.surface for s, _, _ in feet.values()):
            return False
        mid = np.mean([p for _, p, _ in feet.values()], axis=0)
        if float(np.linalg.norm(mid[:2] - self.position[:2])) > self.tolerance + 1e-9:
            return False
        if self.yaw is None:
            return True
        yaws = [y for _, _, y in feet.values()]
        heading = math.atan2(np.mean(np.sin(yaws)), np.mean(np.cos(yaws)))
        return abs(wrap_angle(heading - self.yaw)) <= self.yaw_tolerance + 1e-9


Surface = Patch | Bar


def wrap_angle(a: float) -> float:
    """``a`` wrapped to (-pi, pi] [rad]."""
    return float(math.atan2(math.sin(a), math.cos(a)))


def rectangle(center, size, *, yaw: float = 0.0) -> np.ndarray:
    """The ``(4, 3)`` corners of a horizontal rectangle (counter-clockwise from above) [m]."""
    c, s = math.cos(yaw), math.sin(yaw)
    hx, hy = 0.5 * size[0], 0.5 * size[1]
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    xy = local @ np.array([[c, s], [-s, c]]) + np.asarray(center, float)[:2]
    return np.column_stack([xy, np.full(4, float(center[2]))])


def polygon_margin(poly: np.ndarray, p: np.ndarray) -> float:
    """Signed distance from ``p`` to the edges of the convex counter-clockwise polygon ``poly``:
    positive inside [m]."""
    d = math.inf
    for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        e = b - a
        n = float(np.hypot(e[0], e[1]))
        if n < 1e-12:
            continue
        d = min(d, float(e[0] * (p[1] - a[1]) - e[1] * (p[0] - a[0])) / n)
    return d


def polygon_clip(subject: np.ndarray, clip: np.ndarray) -> np.ndarray:
    """The intersection of the polygon ``subject`` with the convex counter-clockwise polygon
    ``clip`` (Sutherland-Hodgman), ``(k, 2)``; empty when they do not overlap."""
    out = [np.asarray(p, float) for p in subject]
    for a, b in zip(clip, np.concatenate((clip[1:], clip[:1])), strict=True):
        if not out:
            break
        e = b - a

        def side(p, a=a, e=e):
            return e[0] * (p[1] - a[1]) - e[1] * (p[0] - a[0])

        pts, prev = [], out[-1]
        for cur in out:
            sc, sp = side(cur), side(prev)
            if sc >= 0:
                if sp < 0:
                    pts.append(prev + (cur - prev) * (sp / (sp - sc)))
                pts.append(cur)
            elif sp >= 0:
                pts.append(prev + (cur - prev) * (sp / (sp - sc)))
            prev = cur
        out = pts
    return np.array(out) if out else np.zeros((0, 2))


def polygon_area(poly: np.ndarray) -> float:
    """Area of a simple polygon ``(k, 2)`` [m^2] (positive counter-clockwise)."""
    if len(poly) < 3:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    xn, yn = np.concatenate((x[1:], x[:1])), np.concatenate((y[1:], y[:1]))  # np.roll(-1), without its overhead
    return 0.5 * float(np.dot(x, yn) - np.dot(y, xn))


def _convex_ccw(poly: np.ndarray) -> bool:
    k = len(poly)
    for i in range(k):
        a, b, c = poly[i], poly[(i + 1) % k], poly[(i + 2) % k]
        if (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]) < -1e-9:
            return False
    return True


def check_surfaces(surfaces, obstacles, goal: Goal, where: str) -> None:
    """Refuse surfaces that no plan can use, before any search: a ConfigError naming the surface and
    the value (with a :class:`~natmo.world.types.Failure` in ``err.causes``).

    Refused: two surfaces of one name; a patch that is not a planar convex counter-clockwise polygon
    of >= 3 corners, faces down or is steeper than :data:`MAX_PATCH_SLOPE_DEG`; a bar of no
    length or radius, or standable without being horizontal; two patches whose solids overlap;
    an obstacle of no size; a goal surface the terrain does not have, or a goal inside an obstacle.
    """

    def refuse(kind: str, name: str, value: float, text: str):
        err = ConfigError(f"{where}: {text}")
        err.causes = (Failure(kind, name, float(value)),)
        raise err

    names: set[str] = set()
    for s in [*surfaces, *obstacles]:
        if s.name in names:
            refuse("surface", s.name, math.nan, f"two surfaces or obstacles are named {s.name!r}")
        names.add(s.name)
    patches = [s for s in surfaces if isinstance(s, Patch)]
    for p in patches:
        v = p.vertices
        if v.ndim != 2 or v.shape[1] != 3 or len(v) < 3 or not np.all(np.isfinite(v)):
            refuse("surface", p.name, math.nan, f"surface {p.name!r}: needs >= 3 finite [x, y, z] corners")
        off = float(np.max(np.abs((v - p.center) @ p.normal)))
        if off > 1e-3:
            refuse("surface", p.name, off, f"surface {p.name!r}: its corners are {off:.3f} m off one plane")
        if p.normal[2] <= 0.0:
            text = f"surface {p.name!r} faces down (normal z {p.normal[2]:.2f}; list its corners counter-clockwise)"
            refuse("faces down", p.name, float(p.normal[2]), text)
        if p.slope_deg() > MAX_PATCH_SLOPE_DEG:
            text = f"surface {p.name!r} is {p.slope_deg():.1f} deg steep; feet stand on <= {MAX_PATCH_SLOPE_DEG:g} deg"
            refuse("slope", p.name, p.slope_deg(), text)
        if not p.infinite and (not _convex_ccw(v[:, :2]) or polygon_area(v[:, :2]) < 1e-4):
            refuse(
                "surface", p.name, polygon_area(v[:, :2]), f"surface {p.name!r} is not a convex polygon of some area"
            )
        if p.thickness < 0 or not math.isfinite(p.thickness):
            refuse("surface", p.name, p.thickness, f"surface {p.name!r}: thickness must be >= 0, got {p.thickness!r}")
    for i, p in enumerate(patches):
        for q in patches[i + 1 :]:
            if p.infinite or q.infinite:
                continue
            overlap = polygon_area(polygon_clip(p.footprint(), q.footprint()))
            lo, hi = (p, q) if p.height <= q.height else (q, p)
            if overlap > 1e-4 and hi.height - hi.thickness < lo.height - 1e-6:
                text = f"surfaces {p.name!r} and {q.name!r} overlap ({overlap:.3f} m^2 of their solids intersect)"
                refuse("overlap", f"{p.name}, {q.name}", overlap, text)
    for b in (s for s in surfaces if isinstance(s, Bar)):
        if b.length < 1e-3 or b.radius <= 0 or not np.all(np.isfinite([*b.a, *b.b, b.radius])):
            refuse("surface", b.name, b.length, f"bar {b.name!r} needs a length and a radius > 0")
        if b.standable and not b.horizontal:
            refuse("surface", b.name, float(b.axis[2]), f"bar {b.name!r} is standable but not horizontal")
    for o in obstacles:
        if np.any(o.half_size <= 0) or not np.all(np.isfinite([*o.center, *o.half_size, o.yaw])):
            refuse("obstacle", o.name, math.nan, f"obstacle {o.name!r} needs a finite centre and a size > 0")
        if o.contains_xy(goal.position) and o.bottom < float(goal.position[2]) + 1.5:
            text = f"the goal {np.round(goal.position[:2], 3).tolist()} lies inside obstacle {o.name!r}"
            refuse("goal in obstacle", o.name, float(np.linalg.norm(goal.position[:2] - o.center[:2])), text)
    if goal.surface is not None and goal.surface not in {s.name for s in surfaces}:
        refuse("surface", goal.surface, math.nan, f"goal.surface {goal.surface!r} is not a surface of this terrain")
