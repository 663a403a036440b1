"""Validity of a configuration during a step: joint limits, collisions, static equilibrium.

* **Joint limits**: ``robot.lower <= theta <= robot.upper``.
* **Collisions** (coal, through Pinocchio's geometry model): the robot's collision geometry from
  its MJCF (``pin.buildGeomFromMJCF``) against itself and against the terrain (the ground as a
  half-space, each rung and each rail as a cylinder). Self pairs are skipped between bodies at
  most three joints apart in the kinematic tree (hip, shoulder and wrist joints share one
  physical body place) and for pairs already touching in the reference posture (the
  half-sitting soles overlap by 2 cm in y in this model); :attr:`CollisionChecker.excluded` lists
  them. A contact's own geometry (a sole, a palm and finger) is not checked against the surface
  it is on, is leaving or is moving to; soles are kept above the ground by checking their corner sites
  (``z >= floor - 1 mm``) instead of the sole box against the half-space, and a swinging foot must keep
  1 cm of clearance away from its two ends (:class:`Swing`), so it is lifted, not dragged.
* **Static equilibrium** under the step's stance (:class:`natmo.robot.Equilibrium`: friction
  pyramids, grasp wrench bounds and joint torque limits), margin ``>= min_margin``.

A failed check carries a :class:`~natmo.world.types.Failure` record (kind, contact/joint/pair,
value); an equilibrium failure is named by the LP's multipliers
(:attr:`natmo.robot.balance.EquilibriumResult.limits`), not by the smallest slack.
:class:`StepValidity` counts its failures by ``(kind, where)`` and :meth:`StepValidity.top` names
the most frequent kind.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import coal
import numpy as np
import pinocchio as pin

from natmo.robot.balance import FRICTION, KINDS, SOLE_EDGE, Equilibrium, EquilibriumResult
from natmo.robot.config import FootSpec
from natmo.robot.configuration import base_tilt
from natmo.robot.contacts import Stance, shrink_sole
from natmo.world.surfaces import Bar, Patch
from natmo.world.types import GROUND, Failure

if TYPE_CHECKING:
    from natmo.robot.model import Robot
    from natmo.world.terrain import Terrain

__all__ = ["MAX_BASE_TILT_DEG", "max_tilt_deg", "CollisionChecker", "StepValidity", "Swing", "ValidityResult"]

#: The largest base tilt (from the vertical) a Plan may have [deg]: walking (no hand holds or moves)
#: and climbing (a hand holds or moves to a bar). Climbing, the primitives lean the body toward the
#: bars (up to ~30 deg); walking stays upright.
MAX_BASE_TILT_DEG = {"walking": 10.0, "climbing": 35.0}


def max_tilt_deg(contacts) -> float:
    """The largest base tilt of a step whose contacts (names, a stance's or a mapping's keys) are
    these [deg]: :data:`MAX_BASE_TILT_DEG`'s climbing where a hand is among them, else walking's."""
    return MAX_BASE_TILT_DEG["climbing" if any(str(n).endswith("_hand") for n in contacts) else "walking"]


class CollisionChecker:
    """Self- and terrain collision of the robot (coal through Pinocchio).

    Args:
        robot: The robot.
        terrain: The terrain whose ground, rungs and rails are obstacles.
        reference: Configuration whose touching self pairs are excluded (default: half-sitting).

    Attributes:
        geom_model: Pinocchio geometry model (robot geoms, then terrain objects).
        excluded: Names of the self pairs that are never checked, with the reason.
        contact_geoms: Contact name -> names of the robot geoms that touch its surface.
    """

    def __init__(self, robot: Robot, terrain: Terrain, *, reference: np.ndarray | None = None):
        self.robot = robot
        self.floor = float(terrain.floor)
        model = robot.model
        gm = pin.buildGeomFromMJCF(model, str(robot.config.model_path), pin.GeometryType.COLLISION)
        self.n_robot = gm.ngeoms
        self.surfaces: dict[str, list[int]] = {}
        for name, geom, placement in _terrain_objects(terrain):
            gid = gm.addGeometryObject(pin.GeometryObject(name, 0, 0, placement, geom))
            self.surfaces.setdefault(name.split(":")[0], []).append(gid)
        self.geom_model = gm
        names = [g.name for g in gm.geometryObjects]
        self.contact_geoms: dict[str, list[str]] = {}
        for cname in robot.contact_names:
            joint = model.frames[robot.frame_id(robot.contact_spec(cname).frame)].parentJoint
            sub = set(model.subtrees[joint])
            self.contact_geoms[cname] = [g.name for g in gm.geometryObjects[: self.n_robot] if g.parentJoint in sub]
        ref = robot.posture("half_sitting") if reference is None else reference
        gd = gm.createData()
        self.excluded: list[str] = []
        for i in range(self.n_robot):
            for j in range(i + 1, self.n_robot):
                ji, jj = gm.geometryObjects[i].parentJoint, gm.geometryObjects[j].parentJoint
                if _tree_distance(model, ji, jj) <= 3:
                    continue
                gm.addCollisionPair(pin.CollisionPair(i, j))
        gd = gm.createData()
        pin.computeCollisions(model, model.createData(), gm, gd, ref, False)
        touching = [k for k, r in enumerate(gd.collisionResults) if r.isCollision()]
        self._touching = set()
        for k in touching:
            p = gm.collisionPairs[k]
            self.excluded.append(f"{names[p.first]}-{names[p.second]} (touching in the reference posture)")
            self._touching.add((p.first, p.second))
        for i in range(self.n_robot):
            for gids in self.surfaces.values():
                for j in gids:
                    gm.addCollisionPair(pin.CollisionPair(i, j))
        self._pairs = [(p.first, p.second) for p in gm.collisionPairs]
        self._names = names
        self._data = model.createData()
        self._sole_ids = {
            g: [i for i, gg in enumerate(names[: self.n_robot]) if gg in geoms]
            for g, geoms in self.contact_geoms.items()
            if isinstance(robot.contact_spec(g), FootSpec)
        }

    def geometry_data(self, ignored: dict[str, str | tuple[str, ...]], *, touching: bool = False) -> pin.GeometryData:
        """A geometry data whose active pairs ignore each named contact's geoms against its surface(s).

        Args:
            ignored: Contact name -> surface name (``"ground"``, ``"rung 2"``) it touches, or a tuple
                of names (a moving limb: the surface it leaves and the one it goes to).
            touching: Also check the self pairs that touch in the reference posture (the soles).

        Soles are never checked against the ground (their corners are, by :class:`StepValidity`).
        """
        off: set[tuple[int, int]] = set()
        name_to_id = {n: i for i, n in enumerate(self._names)}
        for cname, sids in self._sole_ids.items():
            del cname
            for i in sids:
                for j in self.surfaces.get(GROUND, []):
                    off.add((i, j))
        for cname, surface in ignored.items():
            for surf in (surface,) if isinstance(surface, str) else surface:
                for g in self.contact_geoms[cname]:
                    for j in self.surfaces.get(surf, []):
                        off.add((name_to_id[g], j))
        if not touching:
            off |= self._touching
        gd = self.geom_model.createData()
        for k, p in enumerate(self._pairs):
            if p in off:
                gd.deactivateCollisionPair(k)
        return gd

    def set_margin(self, gd: pin.GeometryData, contact: str, surfaces: str | tuple[str, ...], margin: float) -> int:
        """Make ``gd`` report the contact's geoms closer than ``margin`` [m] to the surfaces as colliding.

        Sets coal's ``security_margin`` of those pairs (active or not); returns how many pairs it set.
        The ground is never affected (soles are not checked against it, see :meth:`geometry_data`).
        """
        mine = {i for i, n in enumerate(self._names[: self.n_robot]) if n in self.contact_geoms[contact]}
        named = (surfaces,) if isinstance(surfaces, str) else surfaces
        theirs = {j for surf in named for j in self.surfaces.get(surf, [])}
        theirs -= set(self.surfaces.get(GROUND, []))
        n = 0
        for k, (a, b) in enumerate(self._pairs):
            if (a in mine and b in theirs) or (b in mine and a in theirs):
                gd.collisionRequests[k].security_margin = float(margin)
                n += 1
        return n

    def first_collision(self, q: np.ndarray, gd: pin.GeometryData) -> str | None:
        """The first colliding active pair of ``gd`` (from :meth:`geometry_data`) as ``"a-b"``, or None."""
        if not pin.computeCollisions(self.robot.model, self._data, self.geom_model, gd, q, True):
            return None
        for k, r in enumerate(gd.collisionResults):
            if gd.activeCollisionPairs[k] and r.isCollision():
                a, b = self._pairs[k]
                return f"{self._names[a]}-{self._names[b]}"
        return "unknown pair"


@dataclass(frozen=True)
class Swing:
    """A foot on its way to a new contact: away from its two ends, its sole keeps a clearance.

    Farther than ``near`` [m] from its start and goal sole positions, every sole corner must be at
    least ``clearance`` [m] above ``floor`` (the lower of the two ends' heights), so a swinging
    foot is lifted instead of dragged along the ground or a rung, and the foot's geometry keeps
    ``rung_clearance`` [m] from every surface but the ground (the rungs it leaves and goes to, a stair's
    nosing it passes over): a toe that grazes a rung in the
    plan catches on it in physics (measured: a foot planned 0-2 mm from a rung's top stuck there,
    12.8 cm short of its placement).

    Attributes:
        contact: Foot contact name.
        start, goal: Sole frame positions at the step's ends [m].
        clearance: [m].
        near: [m].
        rung_clearance: [m].
    """

    contact: str
    start: np.ndarray
    goal: np.ndarray
    clearance: float = 0.01
    near: float = 0.03
    rung_clearance: float = 0.02

    @property
    def floor(self) -> float:
        return float(min(self.start[2], self.goal[2]))


#: The order in which a tie between failure kinds is broken (the checks' order, then the balance's).
FAILURE_KINDS = ("joint limit", "ground", "swing clearance", "collision", *KINDS)


@dataclass(frozen=True)
class ValidityResult:
    """Outcome of one validity check.

    Attributes:
        ok: Valid.
        reason: The first violated condition, for people (``""`` if valid).
        margin: The equilibrium margin (NaN when the check stopped before the equilibrium test).
        failure: The first violated condition as a record (None if valid).
        equilibrium: The failed equilibrium test, for a closer look (:attr:`EquilibriumResult.cause`).
    """

    ok: bool
    reason: str = ""
    margin: float = math.nan
    failure: Failure | None = None
    equilibrium: EquilibriumResult | None = field(default=None, repr=False, compare=False)

    def __bool__(self) -> bool:
        return self.ok


class StepValidity:
    """The validity test of the configurations of one step (an OMPL state validity checker).

    Args:
        robot: The robot.
        collision: The collision checker of the terrain.
        stance: The stance whose equilibrium is required.
        surfaces: Contact name -> surface it touches or moves to (collisions against it ignored).
        min_margin: Smallest admissible equilibrium margin.
        swing: A foot moving to a new contact, kept off the surfaces it leaves and goes to.
        max_tilt_deg: Largest tilt of the base from the vertical [deg] (None: unbounded; the
            planner and ``verify_plan`` use :data:`MAX_BASE_TILT_DEG` of the terrain's kind).
        bound_scale: The equilibrium's grasp bounds and torque limits as a fraction of the robot's
            (:class:`~natmo.robot.balance.Equilibrium`; the planner's ``load_safety``).
        sole_margin: The equilibrium's soles shrunk by this much on every side [m]
            (:func:`~natmo.robot.contacts.shrink_sole`; the planner's ``sole_margin``).
        min_base_z: Lowest height of the base [m] (None: unbounded; a move into a goal stance that
            asks to stand sets it, failing ``"crouched"``).

    Attributes:
        checks: Number of checks made.
        failures: ``(kind, where)`` of each failed check -> count (:attr:`Failure.key`).
    """

    def __init__(
        self,
        robot: Robot,
        collision: CollisionChecker,
        stance: Stance,
        *,
        surfaces: dict[str, str | tuple[str, ...]],
        min_margin: float = 0.0,
        swing: Swing | None = None,
        max_tilt_deg: float | None = None,
        bound_scale: float = 1.0,
        sole_margin: float = 0.0,
        min_base_z: float | None = None,
    ):
        self.robot = robot
        self.max_tilt_deg = max_tilt_deg
        self.min_base_z = min_base_z
        self.collision = collision
        self.stance = stance
        balanced = Stance([shrink_sole(c, sole_margin) for c in stance.contacts]) if sole_margin > 0 else stance
        self.equilibrium = Equilibrium(robot, balanced, bound_scale=bound_scale)
        self.min_margin = min_margin
        self.swing = swing
        if swing is not None:
            spec = robot.contact_spec(swing.contact)
            self._swing_corners = [robot.frame_id(c) for c in spec.corners]
            self._swing_frame = robot.frame_id(spec.frame)
        self.geom_data = collision.geometry_data(surfaces)
        # away from its ends a swinging foot is checked against the surfaces it leaves and goes to
        self._geom_far = (
            collision.geometry_data({k: v for k, v in surfaces.items() if k != swing.contact})
            if swing is not None
            else self.geom_data
        )
        if swing is not None:  # every surface but the ground (its corners are checked), not only its two ends
            collision.set_margin(self._geom_far, swing.contact, tuple(collision.surfaces), swing.rung_clearance)
        self._corners = [
            robot.frame_id(c)
            for n in robot.contact_names
            if isinstance(s := robot.contact_spec(n), FootSpec)
            for c in s.corners
        ]
        self._data = robot.model.createData()
        self.checks = 0
        self.failures: Counter[tuple[str, str]] = Counter()
        self._worst: dict[str, ValidityResult] = {}  # kind -> its failure with the lowest value

    def check(self, q: np.ndarray) -> ValidityResult:
        """Check a Pinocchio configuration; the result names the first violated condition."""
        self.checks += 1
        r = self._check(q)
        if not r.ok:
            f = r.failure
            self.failures[f.key] += 1
            worst = self._worst.get(f.kind)
            if worst is None or f.value < worst.failure.value:
                self._worst[f.kind] = r
        return r

    def top(self) -> tuple[Failure, int] | None:
        """The kind that failed most often and how often (None if nothing failed).

        Ties between kinds are broken in :data:`FAILURE_KINDS`' order. ``where`` names, sorted,
        the contacts, joints or pairs that failed at least half as often as that kind's most
        frequent one; ``value`` is the kind's worst (lowest) value. When the feet's pyramid rows
        bind (``friction``), the worst such check decides between ``friction`` and ``sole edge``
        (:attr:`~natmo.robot.balance.EquilibriumResult.cause`: computed here, once).
        """
        if not self.failures:
            return None
        by_kind: Counter[str] = Counter()
        names: dict[str, Counter[str]] = {}
        for (kind, where), n in self.failures.items():
            by_kind[kind] += n
            for name in where.split(", "):
                names.setdefault(kind, Counter())[name] += n
        order = {k: i for i, k in enumerate(FAILURE_KINDS)}
        kind = min(by_kind, key=lambda k: (-by_kind[k], order.get(k, len(order)), k))
        best = max(names[kind].values())
        where = ", ".join(sorted(n for n, c in names[kind].items() if c >= best / 2 and n))
        worst, count = self._worst[kind], by_kind[kind]
        if kind == FRICTION and worst.equilibrium is not None and worst.equilibrium.cause.kind == SOLE_EDGE:
            kind = SOLE_EDGE
        return Failure(kind, where, worst.failure.value), count

    def _check(self, q: np.ndarray) -> ValidityResult:
        robot = self.robot
        theta = q[7:]
        if np.any(theta < robot.lower - 1e-9) or np.any(theta > robot.upper + 1e-9):
            over = np.maximum(robot.lower - theta, theta - robot.upper)
            j = int(np.argmax(over))
            name = robot.joint_names[j]
            return ValidityResult(False, f"joint limit: {name}", failure=Failure("joint limit", name, -float(over[j])))
        if self.max_tilt_deg is not None and (tilt := math.degrees(base_tilt(q))) > self.max_tilt_deg:
            return ValidityResult(
                False,
                f"base tilt: {tilt:.1f} deg > {self.max_tilt_deg:g} deg",
                failure=Failure("base tilt", "base", tilt),
            )
        if self.min_base_z is not None and q[2] < self.min_base_z:
            return ValidityResult(
                False,
                f"crouched: the base at z = {q[2]:.3f} m < {self.min_base_z:.3f} m",
                failure=Failure("crouched", "base", float(q[2] - self.min_base_z)),
            )
        pin.framesForwardKinematics(robot.model, self._data, q)
        low = min(self._data.oMf[f].translation[2] for f in self._corners)
        if low < self.collision.floor - 1e-3:
            return ValidityResult(
                False, f"ground: a sole corner at z = {low:.3f} m", failure=Failure("ground", "", low)
            )
        sw = self.swing
        geom = self.geom_data
        if sw is not None:
            p = self._data.oMf[self._swing_frame].translation
            if min(np.linalg.norm(p - sw.start), np.linalg.norm(p - sw.goal)) > sw.near:
                z = min(self._data.oMf[f].translation[2] for f in self._swing_corners)
                if z < sw.floor + sw.clearance:
                    up = z - sw.floor
                    why = Failure("swing clearance", sw.contact, up)
                    return ValidityResult(False, f"swing clearance: {sw.contact} sole {up:.3f} m up", failure=why)
                geom = self._geom_far
        hit = self.collision.first_collision(q, geom)
        if hit is not None:
            return ValidityResult(False, f"collision: {hit}", failure=Failure("collision", hit))
        eq = self.equilibrium.check(q)
        if eq.margin < self.min_margin:
            b = eq.binding  # the multipliers' verdict (cheap); eq.cause adds the sole-edge test
            why = Failure(b.kind, b.where, eq.margin)
            return ValidityResult(False, f"equilibrium: margin {eq.margin:.3f} ({b})", eq.margin, why, eq)
        return ValidityResult(True, "", eq.margin)

    def __call__(self, q: np.ndarray) -> bool:
        return self.check(q).ok


def _tree_distance(model: pin.Model, a: int, b: int) -> int:
    """Number of joints between joints ``a`` and ``b`` along the kinematic tree."""
    pa = list(model.supports[a])
    pb = list(model.supports[b])
    common = 0
    for x, y in zip(pa, pb, strict=False):
        if x != y:
            break
        common += 1
    return (len(pa) - common) + (len(pb) - common)


def _terrain_objects(terrain: Terrain):
    """(name, coal geometry, placement) of the terrain's solids: the floor (a half-space, named as the
    ground), every patch's solid (a box or a convex prism), every bar (a cylinder) and every obstacle
    (a box); a surface's solid is named as the surface."""
    up = np.array([0.0, 0.0, 1.0])
    out = [(GROUND, coal.Halfspace(up, float(terrain.floor)), pin.SE3.Identity())]
    for s in terrain.surfaces:
        if isinstance(s, Patch) and s.infinite:
            continue
        if isinstance(s, Bar):
            rot = pin.Quaternion.FromTwoVectors(up, s.axis).toRotationMatrix()
            out.append((s.name, coal.Cylinder(s.radius, s.length), pin.SE3(rot, s.center)))
            continue
        depth = max(float(s.thickness), 0.01)
        pts = coal.StdVec_Vec3s()
        for p in np.vstack([s.vertices, s.vertices - [0.0, 0.0, depth]]) - s.center:
            pts.append(p)
        out.append((s.name, coal.Convex.convexHull(pts, False, None), pin.SE3(np.eye(3), s.center.copy())))
    for o in terrain.obstacles:
        out.append((o.name, coal.Box(*(2.0 * o.half_size)), pin.SE3(o.rotation, o.center.copy())))
    return out
