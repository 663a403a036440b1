"""Contact candidates from the terrain's surfaces, and what a stance costs the search.

For a limb to move, :func:`candidate_moves` places it on every surface it may use within its
reach of the contacts held, whatever the terrain's kind:

* a foot on a patch: a lattice of placements about the other foot -- ahead by the strides of
  :attr:`PlannerOptions.stride` and more, beside it at the feet's spacing, turned toward the way to
  the goal (:class:`~natmo.planner.guide.Guide`) by at most :attr:`PlannerOptions.max_turn` -- kept
  where the sole has most of its area on the patch and clears every higher solid and obstacle;
* a foot on a standable bar (a rung): the bar's top at the foot's side of the body, the sole
  across the bar;
* a hand on a graspable bar: a bar across the body (a rung) where the hand's side of the body
  meets it; a bar along it (a rail, a handrail) at heights above the feet within the arm's band.

Each candidate must keep the robot supported (:func:`natmo.robot.support.support_margin`: with the
limb lifted and with it placed, a 5 cm disc of centres of mass is held) and within the kinematic
chain's length of every contact held (:func:`natmo.robot.reach.chain_length`). What is left is
ranked by its cost: the limb's travel, and the *comfort* of the stance it makes
(:func:`stance_cost`) -- hands too low or too high above the feet, a hand moving over uneven
feet, soles on bars without two hands -- terms of one cost, never rules of a terrain.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.planner.moves import FEET, HANDS, Held, Target, stance_of
from natmo.robot.contacts import Stance, make_contact
from natmo.robot.reach import chain_length
from natmo.robot.roles import joint_body_frame, role_joint, side_of
from natmo.robot.support import SUPPORT_RADIUS, support_margin
from natmo.world.prior import StepContext
from natmo.world.surfaces import Bar, Patch, polygon_area, polygon_clip, wrap_angle
from natmo.world.terrain import with_friction
from natmo.world.types import ChangeKind

if TYPE_CHECKING:
    from natmo.planner.moves import Search

__all__ = ["candidate_moves", "stance_cost", "yaw_of", "rot_z", "grasp_pose", "shoulder_of", "MOVE_TIME"]

#: The estimated time of a move before it is planned: a fixed part per limb [s] and per metre of travel.
MOVE_TIME = {"foot": (3.5, 6.0), "hand": (2.0, 3.0)}
#: Two candidates of a limb are this far apart at least [m, rad]: nearer ones are one move.
DISTINCT = (0.05, 0.15)
#: A sole on a patch keeps bars this far [m] from its outline below :data:`KNEE_HEIGHT` above it:
#: the shin's room (a foot set under a ladder's first rung leaves the shin against it).
SHIN_ROOM = 0.1
KNEE_HEIGHT = 0.5
#: A sole keeps this far [m] from every higher solid and obstacle (a toe against a riser catches it).
SOLE_ROOM = 0.04
#: A body standing over the feet keeps this far [m] from obstacles (half its width, with its arms).
BODY_RADIUS = 0.55
#: A patch at most this long and wide [m] (a stepping stone) gets its middle as a foothold too: the
#: whole sole on it, wherever the lattice about the other foot falls.
SMALL_PATCH = 0.5
#: A bar across the body at most this long [m] (a rung) centres the limbs on it.
SHORT_BAR = 1.2
#: A grasp keeps this far [m] from every other bar's axis (the palm's room).
PALM_ROOM = 0.06


def yaw_of(rotation: np.ndarray) -> float:
    """The heading [rad] of a frame's x axis in the horizontal plane."""
    return float(math.atan2(rotation[1, 0], rotation[0, 0]))


def rot_z(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _sign(limb: str) -> float:
    return 1.0 if limb.startswith("left") else -1.0


def _feet_frame(contacts: dict[str, Held]) -> tuple[np.ndarray, float]:
    """The feet's midpoint [m] and their mean heading [rad]."""
    poses = [contacts[f].contact.pose for f in FEET if f in contacts]
    mid = np.mean([p.translation for p in poses], axis=0)
    yaws = [yaw_of(p.rotation) for p in poses]
    return mid, float(math.atan2(np.mean(np.sin(yaws)), np.mean(np.cos(yaws))))


def _reachable(s: Search, contacts: dict[str, Held], limb: str, point: np.ndarray) -> bool:
    """Within the kinematic chain's length of every contact held (other than the limb's own)."""
    for name, held in contacts.items():
        if name == limb:
            continue
        bound = s.reach.get((name, limb))
        if bound is None:
            fa, fb = (s.robot.contact_spec(n).frame for n in (name, limb))
            bound = s.reach.setdefault((name, limb), chain_length(s.robot, fa, fb))
        if float(np.linalg.norm(point - held.contact.pose.translation)) > bound:
            return False
    return True


def _supported(s: Search, contacts: dict[str, Held]) -> bool:
    """Whether the stance holds a 5 cm disc of centres of mass (cached by its contacts). Two grasps
    hold the robot's weight within their bounds; soles on patches hold a centre of mass over their
    support polygon (the disc inside its hull), with or without a grasp beside them (a grasp may
    carry nothing); else the LP decides."""
    hands = sum(h in contacts for h in HANDS)
    if hands == 2:
        return True
    key = tuple(
        sorted((n, h.surface, *np.round(h.contact.pose.translation, 3), round(yaw_of(h.contact.pose.rotation), 2))
               for n, h in contacts.items())
    )  # fmt: skip
    got = s.support.get(key)
    if got is not None:
        return got
    if all(isinstance(s.terrain.surface(contacts[f].surface), Patch) for f in FEET if f in contacts):
        got = _disc_in_soles([contacts[f].contact for f in FEET if f in contacts], SUPPORT_RADIUS)
        if hands == 0 or got:  # a grasp only adds to what the soles hold
            return s.support.setdefault(key, got)
    margin = support_margin(stance_of(contacts), s.robot.mass, bound_scale=s.options.load_safety)
    return s.support.setdefault(key, margin >= s.options.support_margin)


def _disc_in_soles(feet, radius: float) -> bool:
    """Whether a disc of ``radius`` about the soles' centroid lies inside the hull of their corners."""
    pts = np.array([(c.pose.rotation @ [x, y, 0.0] + c.pose.translation)[:2] for c in feet for x, y in c.corners])
    if len(pts) < 3:
        return False
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(pts)
    except QhullError:
        return False
    center = pts[hull.vertices].mean(axis=0)
    # hull.equations: n . x + d <= 0 inside, n unit
    return bool(np.all(hull.equations[:, :2] @ center + hull.equations[:, 2] <= -radius))


def _sole_fits(s: Search, patch: Patch, pose: pin.SE3, corners: np.ndarray) -> bool:
    """The sole has :attr:`PlannerOptions.sole_support` of its area on ``patch`` and clears every higher
    solid and every obstacle (its outline grown by :data:`SOLE_ROOM`); cached per search (the
    lattices of successive stances share most of their placements)."""
    key = ("sole fits", patch.name, *np.round(pose.translation, 6), round(yaw_of(pose.rotation), 6), corners.tobytes())
    got = s.reach.get(key)
    if got is None:
        got = s.reach[key] = _sole_fits_now(s, patch, pose, corners)
    return got


def _sole_fits_now(s: Search, patch: Patch, pose: pin.SE3, corners: np.ndarray) -> bool:
    world = np.array([(pose.rotation @ [x, y, 0.0] + pose.translation)[:2] for x, y in corners])
    if polygon_area(world) < 0:
        world = world[::-1]
    full = abs(polygon_area(world))
    if not patch.infinite and abs(polygon_area(polygon_clip(world, patch.footprint()))) < s.options.sole_support * full:
        return False
    out = world - world.mean(axis=0)
    grown = world + SOLE_ROOM * out / np.linalg.norm(out, axis=1)[:, None]
    lo, hi = grown.min(axis=0), grown.max(axis=0)
    z = pose.translation[2]
    for other in s.terrain.patches:
        if other is patch or other.infinite or other.height <= z + 0.005 or _apart(s, other, lo, hi):
            continue
        if abs(polygon_area(polygon_clip(grown, other.footprint()))) > 1e-6:
            return False
    for o in s.terrain.obstacles:
        if o.bottom < z + 0.3 and abs(polygon_area(polygon_clip(grown, o.footprint()))) > 1e-6:
            return False
    # the shin's room: no bar over the sole (grown by SHIN_ROOM) below knee height
    pts = _bar_points(s)
    if len(pts):
        lo, hi = world.min(axis=0) - SHIN_ROOM, world.max(axis=0) + SHIN_ROOM
        near = (pts[:, 2] > z + 0.05) & (pts[:, 2] < z + KNEE_HEIGHT)
        near &= np.all(pts[:, :2] >= lo, axis=1) & np.all(pts[:, :2] <= hi, axis=1)
        if np.any(near):
            return False
    return True


def _apart(s: Search, patch: Patch, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Whether the patch's box (cached per search) and the box ``lo``-``hi`` [m] are apart."""
    key = ("box", patch.name)
    box = s.reach.get(key)
    if box is None:
        fp = patch.footprint()
        box = s.reach.setdefault(key, (fp.min(axis=0), fp.max(axis=0)))
    return bool(np.any(box[0] > hi) or np.any(box[1] < lo))


def _body_clear(s: Search, mid: np.ndarray) -> bool:
    """Whether a body standing over ``mid`` (the feet's midpoint) keeps :data:`BODY_RADIUS` from every
    obstacle taller than its knees."""
    return not any(
        o.top > mid[2] + KNEE_HEIGHT and o.bottom < mid[2] + 1.6 and o.contains_xy(mid, BODY_RADIUS)
        for o in s.terrain.obstacles
    )


def _bar_points(s: Search) -> np.ndarray:
    """Points every 5 cm along every bar of the terrain [m] (computed once per search)."""
    if "bar points" not in s.reach:
        pts = [b.a + u * (b.b - b.a) for b in s.terrain.bars for u in np.linspace(0, 1, max(2, int(b.length / 0.05)))]
        s.reach["bar points"] = np.array(pts) if pts else np.zeros((0, 3))
    return s.reach["bar points"]


def _foot_targets(s: Search, contacts: dict[str, Held], foot: str, q: np.ndarray) -> list[tuple[Target, float]]:
    """Candidate placements of ``foot`` with their travel [m], on patches and standable bars."""
    o = s.options
    other = FEET[1] if foot == FEET[0] else FEET[0]
    po = contacts[other].contact.pose
    yaw_o = yaw_of(po.rotation)
    sign = _sign(foot)
    here = contacts[foot].contact.pose.translation if foot in contacts else po.translation
    mid = 0.5 * (here + po.translation)
    want = s.guide.heading(mid, current=yaw_o)
    turn = max(-o.max_turn, min(o.max_turn, wrap_angle(want - yaw_o)))
    yaws = sorted({round(yaw_o + turn, 6), round(yaw_o + 0.5 * turn, 6), round(yaw_o, 6)})
    corners = make_contact(s.robot, foot, pin.SE3.Identity()).corners
    out: list[tuple[Target, float]] = []
    for surf in s.terrain.surfaces:
        if isinstance(surf, Patch):
            fp = surf.footprint()
            for yaw in yaws:
                r = rot_z(yaw)
                places = po.translation[:2] + _lattice(s) @ (r[:2, :2] * [1.0, sign]).T
                if not surf.infinite:  # the lattice's points within 10 cm of the patch's box
                    lo, hi = fp.min(axis=0) - 0.1, fp.max(axis=0) + 0.1
                    places = places[np.all((places >= lo) & (places <= hi), axis=1)]
                    middle = fp.mean(axis=0)
                    beside = sign * float((r[:2, :2].T @ (middle - po.translation[:2]))[1])
                    if np.max(hi - lo) <= SMALL_PATCH + 0.2 and beside >= min(o.lateral_grid):
                        places = np.vstack([places, middle])  # a stone's middle, on the foot's side of the other
                for xy in places:
                    p = surf.point_at(xy)
                    if abs(p[2] - po.translation[2]) > o.max_rise or abs(p[2] - here[2]) > o.max_rise:
                        continue
                    pose = pin.SE3(r, p)
                    if _body_clear(s, 0.5 * (p + po.translation)) and _sole_fits(s, surf, pose, corners):
                        out.append((Target(surf.name, pose, float(p[2])), float(np.linalg.norm(p - here))))
        elif isinstance(surf, Bar) and surf.standable:
            across = surf.axis[:2]
            yaw = math.atan2(-across[0], across[1])  # the sole's x across the bar, facing the way on
            if math.cos(wrap_angle(yaw - want)) < 0:
                yaw = wrap_angle(yaw + math.pi)
            side = _across_centre(surf, mid) + rot_z(yaw) @ [0.0, sign * o.foot_y, 0.0]
            p = surf.top(side) if _lateral_ok(surf, side, o.foot_y) else None
            if p is None or abs(p[2] - po.translation[2]) > o.max_rise or abs(p[2] - here[2]) > o.max_rise:
                continue
            if abs(wrap_angle(yaw - yaw_o)) > o.max_turn:
                continue
            out.append((Target(surf.name, pin.SE3(rot_z(yaw), p), float(p[2])), float(np.linalg.norm(p - here))))
    return [(t, d) for t, d in out if _reachable(s, contacts, foot, t.pose.translation) and d > 0.02]


def _lattice(s: Search) -> np.ndarray:
    """The walking lattice ``(k, 2)``: (ahead, beside) of the other foot, :attr:`PlannerOptions.stride_grid`
    by :attr:`PlannerOptions.lateral_grid` (computed once per search)."""
    if "lattice" not in s.reach:
        o = s.options
        s.reach["lattice"] = np.array([(a, b) for a in o.stride_grid for b in o.lateral_grid], dtype=float)
    return s.reach["lattice"]


def _across_centre(bar: Bar, mid: np.ndarray) -> np.ndarray:
    """Where the body's centre line meets a bar across it: a short bar's (a rung's, at most
    :data:`SHORT_BAR` long) own middle, so that the limbs centre on it, else the point nearest the feet."""
    c = bar.center if bar.length <= SHORT_BAR else bar.closest(mid)
    return np.array([c[0], c[1], mid[2]])


def _lateral_ok(bar: Bar, point: np.ndarray, half_width: float) -> bool:
    """Whether the bar reaches ``point``'s side: its nearest axis point is within 2 cm of it along the bar."""
    c = bar.closest(point, margin=0.5 * half_width)
    d = point - c
    return abs(float(np.dot(d, bar.axis))) < 0.02


def shoulder_of(s: Search, hand: str, q: np.ndarray | None, contacts: dict[str, Held] | None = None) -> np.ndarray:
    """The hand's shoulder [m]: at ``q``, or (None) where half sitting puts it above the stance's feet."""
    joint = joint_body_frame(s.robot, role_joint(s.robot, f"{side_of(hand)}_shoulder_pitch"))
    if q is not None:
        return s.robot.frame_placement(q, joint).translation
    if "shoulders" not in s.reach:
        q0 = s.robot.posture("half_sitting")
        mid = np.mean([s.robot.frame_placement(q0, s.robot.contact_spec(f).frame).translation for f in FEET], axis=0)
        s.reach["shoulders"] = {h: shoulder_of(s, h, q0) - mid for h in HANDS}
    mid, yaw = _feet_frame(contacts)
    top = max(contacts[f].contact.pose.translation[2] for f in FEET if f in contacts)
    return np.array([mid[0], mid[1], top]) + rot_z(yaw) @ s.reach["shoulders"][hand]


def _hand_targets(s: Search, contacts: dict[str, Held], hand: str, q: np.ndarray | None) -> list[tuple[Target, float]]:
    """Candidate grasps of ``hand`` on graspable bars within the arm's band above the feet."""
    o = s.options
    mid, yaw = _feet_frame(contacts)
    top = max(contacts[f].contact.pose.translation[2] for f in FEET if f in contacts)
    fwd, left = rot_z(yaw)[:, 0], rot_z(yaw)[:, 1]
    sign = _sign(hand)
    shoulder = shoulder_of(s, hand, q, contacts)
    here = contacts[hand].contact.pose.translation if hand in contacts else shoulder
    out: list[tuple[Target, float]] = []
    for bar in s.terrain.bars:
        if not bar.graspable:
            continue
        if abs(float(np.dot(bar.axis, fwd))) < 0.5 and bar.horizontal:  # across the body: the hand's side
            side = _across_centre(bar, mid) + sign * o.hand_y * left
            c = bar.closest(side, margin=0.05)
            points = [c] if abs(float(np.dot(side - c, bar.axis))) < 0.1 else []
        else:  # along the body or upright: points in the arm's band, on the hand's side
            n = max(2, int(bar.length / 0.05))
            pts = [bar.a + u * (bar.b - bar.a) for u in np.linspace(0.0, 1.0, n)]
            points = [
                p for p in pts
                if o.hand_band[0] <= p[2] - top <= o.hand_band[1] and sign * float(np.dot(p - mid, left)) > 0.1
            ]  # fmt: skip
            points.sort(key=lambda p: abs(p[2] - top - o.hand_height))
            points = points[:: max(1, len(points) // 3)][:3]
        others = [b for b in s.terrain.bars if b is not bar]
        for p in points:
            if not o.hand_band[0] <= p[2] - top <= o.hand_band[1] or not _reachable(s, contacts, hand, p):
                continue
            if any(b.distance(p) < PALM_ROOM for b in others):
                continue
            pose = grasp_pose(bar, p, shoulder)
            out.append((Target(bar.name, pose, float(p[2])), float(np.linalg.norm(p - here))))
    return [(t, d) for t, d in out if d > 0.02]


def grasp_pose(bar: Bar, point: np.ndarray, shoulder: np.ndarray) -> pin.SE3:
    """The grasp frame on a bar: y along the bar, -z (wrist to fingers) from the shoulder to the bar."""
    y = bar.axis if bar.axis[1] >= 0 or not bar.horizontal else -bar.axis
    if not bar.horizontal and y[2] < 0:
        y = -y
    d = point - shoulder
    d = d - float(np.dot(d, y)) * y
    z = -d / max(float(np.linalg.norm(d)), 1e-9)
    x = np.cross(y, z)
    return pin.SE3(np.column_stack([x, y, z]), point.copy())


def stance_cost(s: Search, contacts: dict[str, Held], limb: str) -> float:
    """The comfort of a stance just reached by moving ``limb`` [s of move time]: what it costs the
    search beside the move's time.

    * each hand held less than :attr:`PlannerOptions.hand_rise` (or more than ``hand_band[1]``)
      above the highest foot costs :attr:`PlannerOptions.comfort_weight` per 10 cm, squared, and
      one lower than :attr:`PlannerOptions.min_hand_rise` ten times as much per 5 cm (a foot moving
      up under low hands holds its weight on bent arms);
    * each hand held higher than :attr:`PlannerOptions.hand_high` above the highest foot costs the
      weight per 10 cm, squared (an arm stretched overhead);
    * a grasp on an upright bar (a rail) costs the weight: the weight runs along its axis, where a
      hand holds by friction alone;
    * a hand moved while the feet stand at different heights costs the weight per 10 cm of their
      difference (the stance left holds one grasp against uneven feet);
    * a foot landing on a patch farther ahead of the other (on a patch too) than the longest of
      :attr:`PlannerOptions.stride` costs ten weights per 10 cm beyond it, squared (a long walking
      step where nothing else reaches);
    * a sole set over a patch's edge costs the weight per 10 % of its area off the patch;
    * each sole on a bar while fewer than two hands hold costs ten weights (a sole on a bar is a
      line, which holds no moment about the bar).
    """
    o = s.options
    w = o.comfort_weight
    feet = [contacts[f].contact.pose.translation for f in FEET if f in contacts]
    top = max(p[2] for p in feet)
    cost = 0.0
    for h in HANDS:
        if h in contacts:
            rise = contacts[h].contact.pose.translation[2] - top
            cost += w * (max(0.0, o.hand_rise - rise) / 0.1) ** 2 + w * (max(0.0, rise - o.hand_high) / 0.1) ** 2
            if o.min_hand_rise is not None:
                cost += 10.0 * w * max(0.0, o.min_hand_rise - rise) / 0.05
            bar = s.terrain.surface(contacts[h].surface)
            if isinstance(bar, Bar) and not bar.horizontal:
                cost += w
    if limb in HANDS and len(feet) == 2:
        cost += w * abs(feet[0][2] - feet[1][2]) / 0.1
    walking = (
        limb in FEET and len(feet) == 2 and all(isinstance(s.terrain.surface(contacts[f].surface), Patch) for f in FEET)
    )
    if walking:  # a stride longer than the walking strides
        other = FEET[1] if limb == FEET[0] else FEET[0]
        po, pm = contacts[other].contact.pose, contacts[limb].contact.pose
        ahead = float((po.rotation.T @ (pm.translation - po.translation))[0])
        cost += 10.0 * w * (max(0.0, ahead - max(o.stride)) / 0.1) ** 2
    hands = sum(h in contacts for h in HANDS)
    on_bars = sum(isinstance(s.terrain.surface(contacts[f].surface), Bar) for f in FEET if f in contacts)
    cost += 10.0 * w * on_bars * max(0, 2 - hands)
    if limb in FEET and isinstance(s.terrain.surface(contacts[limb].surface), Patch):
        cost += w * (1.0 - _support_share(s, contacts[limb].contact)) / 0.1
    return cost


def _support_share(s: Search, foot) -> float:
    """The share of a sole's area its support polygon on the patch has (1: all on it)."""
    full = s.reach.get(("sole area", foot.name))
    if full is None:
        whole = make_contact(s.robot, foot.name, pin.SE3.Identity()).corners
        full = s.reach.setdefault(("sole area", foot.name), abs(polygon_area(whole)))
    return min(1.0, abs(polygon_area(foot.corners)) / full) if full > 0 else 1.0


def candidate_moves(
    s: Search, contacts: dict[str, Held], q: np.ndarray | None = None, *, exclude=None
) -> list[tuple[str, Target, float]]:
    """The moves from a stance: ``(limb, target, estimated cost)``, at most
    :attr:`PlannerOptions.candidates` per limb, each keeping the robot supported, cheapest first
    (``q``: the configuration at the stance, where known; else grasps face half sitting's shoulders;
    ``exclude(limb, target)``: moves struck out, passed over before the best are chosen)."""
    o = s.options
    out = []
    stance = _stance_key(contacts) if q is None else None  # (at a known q the grasps face its shoulders)
    for limb in (*reversed(FEET), *reversed(HANDS)):  # the right limb first where costs tie
        if (limb in FEET or limb in contacts) and not _supported(s, {n: h for n, h in contacts.items() if n != limb}):
            continue
        ranked = s.reach.get(("ranked", limb, stance)) if stance is not None else None
        if ranked is None:
            ranked = _ranked(s, contacts, limb, q)
            if stance is not None:  # the stance searches after a failed move expand the same stances
                s.reach[("ranked", limb, stance)] = ranked
        kept: list = []
        for _, est, target, after in ranked:  # support checked on the best only, until enough are kept
            if len(kept) == o.candidates:
                break
            if exclude is not None and exclude(limb, target):
                continue
            if all(not _same_place(target, k[1]) for k in kept) and _supported(s, after):
                kept.append((limb, target, est))
        out += kept
    return out


def _stance_key(contacts: dict[str, Held]) -> tuple:
    """A stance's contacts to the micrometre: the key of its cached moves."""
    return tuple(
        sorted((n, h.surface, *np.round(h.contact.pose.translation, 6), round(yaw_of(h.contact.pose.rotation), 6))
               for n, h in contacts.items())
    )  # fmt: skip


def _ranked(s: Search, contacts: dict[str, Held], limb: str, q) -> list:
    """The moves of ``limb`` from a stance, ``(rank, estimated cost, target, stance after)``, best first."""
    o = s.options
    cands = _foot_targets(s, contacts, limb, q) if limb in FEET else _hand_targets(s, contacts, limb, q)
    kind = "foot" if limb in FEET else "hand"
    ranked = []
    for target, travel in cands:
        after = dict(contacts)
        after[limb] = Held(with_friction(make_contact(s.robot, limb, target.pose), s.terrain, target.surface),
                           target.surface, target.level)  # fmt: skip
        est = MOVE_TIME[kind][0] + MOVE_TIME[kind][1] * travel + stance_cost(s, after, limb)
        if s.covers is not None and not s.covers(_add_context(s, contacts, limb, target)):
            est += o.unprimed_cost
        ranked.append((est + o.heuristic_weight * s.cost_to_go(after), est, target, after))
    ranked.sort(key=lambda r: r[0])
    return ranked


def _add_context(s: Search, contacts: dict[str, Held], limb: str, target: Target) -> StepContext:
    """The ``add`` step of a move as a provider would be asked about it (stance: the limbs that stay)."""
    held = {n: h for n, h in contacts.items() if n != limb}
    source = contacts[limb].surface if limb in contacts else None
    return StepContext(0, ChangeKind.ADD, limb, target.surface, stance_of(held), None, None, source,
                       {n: h.surface for n, h in held.items()}, None, target.pose, s.terrain)  # fmt: skip


def _same_place(a: Target, b: Target) -> bool:
    """Whether two targets are one placement (:data:`DISTINCT`)."""
    if a.surface != b.surface:
        return False
    d = float(np.linalg.norm(a.pose.translation - b.pose.translation))
    turn = abs(wrap_angle(yaw_of(a.pose.rotation) - yaw_of(b.pose.rotation)))
    return d < DISTINCT[0] and turn < DISTINCT[1]


def feet_stance(contacts: dict[str, Held]) -> Stance:
    return Stance([contacts[f].contact for f in FEET if f in contacts])
