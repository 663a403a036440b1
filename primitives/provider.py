"""Primitives as the planner's priors: a nominal-path provider backed by a primitive library.

:func:`natmo.planner.plan_sequence` asks its ``nominal`` provider for each step's nominal path
with a :class:`~natmo.planner.StepContext`. :func:`library_provider` answers from a
:class:`~natmo.primitives.library.PrimitiveLibrary`, choosing the primitive by the step's actual
contact change (:func:`step_signature`): which limb, from which kind of surface (free, ground,
rung) to which, and where the other limb of its pair is (free, behind the target level, or
already on it). On a ladder that is one of eight moves (the right limb leads, the left follows, as
the sequence planner takes them):

==========================  =================================================================
primitive                   contact change
==========================  =================================================================
ladder_right_hand_grasp     right hand from standing to its first rung, the left hand free
ladder_left_hand_grasp      left hand from standing to the right hand's rung
ladder_right_foot_onto      right foot from the ground to rung 0, the left foot on the ground
ladder_left_foot_onto       left foot from the ground to rung 0, the right foot already there
ladder_right_hand_up        right hand one rung up, the left hand on the same rung
ladder_left_hand_up         left hand one rung up, to the right hand's rung
ladder_right_foot_up        right foot one rung up, the left foot on the same rung
ladder_left_foot_up         left foot one rung up, to the right foot's rung
==========================  =================================================================

A ladder ``remove`` step (the weight shift before a move, within the stance that still holds the
limb) gets the ``weight_shift`` primitive of the move it prepares (``ladder_<move>_shift``,
:mod:`~natmo.primitives.weight_shift`): the planner states that move in ``StepContext.next_target``.

On the ground with no hand holding, a foot's step uses the walking primitive that moves that foot
and whose placement is nearest the step's (:func:`walking_placement`: the swing foot's start and
end heights and its end's yaw, in the stance foot's frame): the flat step ``walk_step_<side>``, a
turning step, a step up a flight over the stance foot's tread, onto the next tread or up beside
the stance foot, a step down. ``add`` steps get the primitive's swing;
``remove`` steps (weight shifts) the part before its swing. A step with no matching primitive
gets None, the planner falls back to its interpolated stand-in, counts the step (its
``stats.nominal`` is ``"interpolated"``) and records why, naming the move
(:meth:`LibraryProvider.missing`: ``stats.nominal_missing``).

The primitive is computed for the ladder of its spec; the step's ladder differs (uneven rungs,
another spacing or inclination). :func:`warp_path` adapts it (motion warping, after Witkin and
Popovic 1995): the path is moved rigidly to the step's anchor contact, then a smooth displacement
``(1 - w(t)) d0 + w(t) d1`` is added in the planner's ambient coordinates so that it starts at the
step's start and ends at its transition configuration exactly, and every inner point is projected
onto the actual stance with the moving limb on the primitive's own arc, displaced the same way in
Cartesian space. The primitive's shape -- the arc that clears the rungs, the CoM and body motion
-- is kept; only its ends move. Where the step's rung is higher or farther back than the
primitive's, the arc takes that offset by the time it first comes up to the rung's height (so it
comes no nearer the rung than the primitive's), and a climbing foot turns as on the primitive.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.errors import ProjectionError
from natmo.robot import CoM, CoordinateSet, FrameOrientation, FramePosition, project
from natmo.robot.configuration import q_from_x, x_from_q
from natmo.robot.holding import FEET
from natmo.world.types import GROUND, GROUND_LEVEL, ChangeKind, surface_level

if TYPE_CHECKING:
    from natmo.primitives.library import Primitive, PrimitiveLibrary
    from natmo.robot import Robot
    from natmo.world.prior import StepContext

__all__ = [
    "LibraryProvider",
    "PrimitiveNominalPath",
    "library_provider",
    "primitive_for_step",
    "walking_placement",
    "step_placement",
    "step_signature",
    "describe_move",
    "warp_path",
    "move_signatures",
    "covers",
]


@dataclass(frozen=True)
class PrimitiveNominalPath:
    """A segment of a primitive's nominal path (implements the planner's ``NominalPath``)."""

    path: np.ndarray
    times: np.ndarray
    anchor_contact: str
    anchor_pose: pin.SE3
    primitive: str


def _pair(limb: str) -> str:
    side, kind = limb.split("_")
    return f"{'left' if side == 'right' else 'right'}_{kind}"


def surface_class(surface: str | None, terrain=None) -> str:
    """The class of the surface a contact is on: ``"free"`` (none), ``"patch"``, ``"bar"`` (horizontal)
    or ``"rail"`` (an upright bar), by the terrain's surface, else by its name (``"ground"`` a patch,
    ``"rung i"`` a bar)."""
    if surface is None:
        return "free"
    if terrain is not None and terrain.has_surface(surface):
        found = terrain.surface(surface)
        return "rail" if found.kind == "bar" and not found.horizontal else found.kind
    return "patch" if surface_level(surface) == GROUND_LEVEL else "bar"


def signature(limb: str, source: str, target: str, other: str) -> tuple[str, str, str, str]:
    """The contact change as (limb, from, to, other limb of the pair): from/to ``free``, ``patch``
    or ``bar``; the other ``free``, ``behind`` (lower than the target) or ``level`` (at its height)."""
    return limb, source, target, other


#: The other limb of a pair is ``level`` with a target within this height of it [m].
LEVEL_TOLERANCE = 0.05


def step_signature(ctx: StepContext) -> tuple[str, str, str, str] | None:
    """The signature of the move a step belongs to: an ``add`` step's own contact change, a
    ``remove`` step's coming one (to its ``next_target``); None for other steps."""
    if ctx.contact.count("_") != 1:
        return None
    if ctx.kind == ChangeKind.ADD:
        target = ctx.target
    elif ctx.kind == ChangeKind.REMOVE and ctx.next_target is not None:
        target = ctx.next_target
    else:
        return None
    pair = _pair(ctx.contact)
    other = ctx.surfaces.get(pair)
    if other is None:
        rel = "free"
    elif ctx.target_pose is not None and pair in ctx.stance:
        dz = float(ctx.stance[pair].pose.translation[2] - ctx.target_pose.translation[2])
        rel = "level" if abs(dz) <= LEVEL_TOLERANCE else "behind" if dz < 0 else "ahead"
    else:  # told by names only: level on the same surface
        rel = "level" if other == target else "behind"
    t = ctx.terrain
    return signature(ctx.contact, surface_class(ctx.source, t), surface_class(target, t), rel)


def primitive_signature(prim: Primitive) -> tuple[str, str, str, str] | None:
    """The signature of the move of a climbing primitive, or of the move a weight shift prepares
    (from its ``start``/``to`` parameters: rung indices or ``ground``)."""
    if prim.kind not in _STEP_KINDS.values():
        return None
    return _signature_of(prim.moving_contact, prim.parameters)


def move_signatures(specs) -> frozenset:
    """The moves a set of primitive specs (:class:`~natmo.primitives.spec.PrimitiveSpec`) serves:
    ``("walking", foot)`` per walking step, ``("climbing", signature)`` per climbing move."""
    out = set()
    for spec in specs:
        if spec.kind == "walking":
            out.add(("walking", f"{spec.parameters['side']}_foot"))
        elif spec.kind == "climbing":
            sig = _signature_of(spec.parameters.get("limb"), spec.parameters)
            if sig is not None:
                out.add(("climbing", sig))
    return frozenset(out)


def covers(moves: frozenset, ctx: StepContext) -> bool:
    """Whether an ``add`` step (its context) is one of ``moves`` (:func:`move_signatures`)."""
    walking = not any(n.endswith("hand") for n in ctx.stance.names)
    if ctx.contact.endswith("foot") and walking and surface_class(ctx.target, ctx.terrain) == "patch":
        return surface_class(ctx.source, ctx.terrain) in ("free", "patch") and ("walking", ctx.contact) in moves
    sig = step_signature(ctx)
    return sig is not None and ("climbing", sig) in moves


def nearest_signature(sig: tuple[str, str, str, str], available) -> tuple[str, str, str, str] | None:
    """The signature among ``available`` whose primitive serves a move of signature ``sig``: itself,
    else the one of the same limb, source class and relation to the other limb that goes to another
    class of surface (a foot from a rung onto a landing gets the rung-to-rung move, whose arc rises
    first and keeps back from the ladder: the warp moves its end), the first such in
    ``available``'s order; None: none. A move from another class of surface is never served (its
    start, where the weight shift before it ends, is another posture). The search still prefers the
    moves served as they are: :func:`covers` counts those only."""
    available = list(available)
    if sig in available:
        return sig
    near = [a for a in available if (a[0], a[1], a[3]) == (sig[0], sig[1], sig[3])]
    return near[0] if near else None


def _signature_of(limb: str | None, parameters: dict) -> tuple[str, str, str, str] | None:
    start, to = parameters.get("start"), parameters.get("to")
    if start is None or to is None or limb is None:
        return None

    def cls(level):  # a spec names the ground, a built primitive stores its level
        return "free" if level is None else "patch" if level in (GROUND, GROUND_LEVEL) else "bar"

    other = start.get(_pair(limb))
    rel = "free" if other is None else "level" if other == to else "behind"
    return signature(limb, cls(start.get(limb)), cls(int(to)), rel)


# The primitive kind that serves each kind of ladder step.
_STEP_KINDS = {ChangeKind.ADD: "climbing", ChangeKind.REMOVE: "weight_shift"}


def describe_move(ctx: StepContext) -> str:
    """The move a step belongs to, in words (what a missing primitive would have stated)."""
    pair = _pair(ctx.contact) if ctx.contact.count("_") == 1 else None
    other = ctx.surfaces.get(pair) if pair else None
    beside = f", {pair} {'free' if other is None else 'on ' + other}" if pair else ""
    if ctx.kind == ChangeKind.REMOVE:
        if ctx.next_target is None:
            return f"the weight shift that frees {ctx.contact} from {ctx.source} (its next target not stated)"
        return f"the weight shift before {ctx.contact} moves from {ctx.source} to {ctx.next_target}{beside}"
    return f"{ctx.contact} moving from {ctx.source or 'free'} to {ctx.target}{beside}"


#: Metres of height that weigh as much as a radian of yaw in :func:`placement_distance`.
YAW_WEIGHT = 0.3


def _relative(anchor: pin.SE3, pose: pin.SE3) -> tuple[float, float]:
    rel = anchor.actInv(pose)
    return float(rel.translation[2]), float(pin.rpy.matrixToRpy(rel.rotation)[2])


def walking_placement(prim: Primitive) -> tuple[float, float, float] | None:
    """``(start height, end height, end yaw)`` of a walking primitive's swing foot in its stance
    foot's frame [m, m, rad] (from its first and last stances); None for other primitives."""
    if prim.kind != "walking" or len(prim.stances) < 2:
        return None
    anchor = pin.XYZQUATToSE3(np.asarray(prim.stances[0][prim.anchor_contact]))
    ends = [pin.XYZQUATToSE3(np.asarray(st[prim.moving_contact])) for st in (prim.stances[0], prim.stances[-1])]
    (z0, _), (z1, yaw) = (_relative(anchor, e) for e in ends)
    return z0, z1, yaw


def step_placement(ctx: StepContext, robot: Robot) -> tuple[float, float | None, float | None] | None:
    """The same figures for a foot's step (its ``target_pose``: the end; None where not stated), or
    None where the other foot is not held."""
    pair = _pair(ctx.contact)
    if pair not in ctx.stance:
        return None
    anchor = ctx.stance[pair].pose
    if ctx.contact in ctx.stance:
        start = ctx.stance[ctx.contact].pose
    else:
        start = robot.frame_placement(ctx.q_start, robot.contact_spec(ctx.contact).frame)
    z0 = _relative(anchor, start)[0]
    if ctx.target_pose is None:
        return z0, None, None
    return (z0, *_relative(anchor, ctx.target_pose))


def placement_distance(step, prim) -> float:
    """How far a primitive's placement is from a step's (heights in metres, yaw weighted by
    :data:`YAW_WEIGHT`; what the step does not state is left out)."""
    weights = (1.0, 1.0, YAW_WEIGHT)
    return sum(w * abs(a - b) for w, a, b in zip(weights, step, prim, strict=True) if a is not None)


def _moves(prim: Primitive, kind: str, contact: str) -> bool:
    return prim.kind == kind and prim.moving_contact == contact


def primitive_for_step(ctx: StepContext, library: PrimitiveLibrary, robot: Robot | None = None) -> str | None:
    """The library name of the primitive that matches a step, or None.

    Ground steps of a foot with no hand holding: the walking primitive of ``library`` that moves
    that foot (its swing for ``add``, its weight shift for ``remove``) with the nearest placement
    (:func:`placement_distance`; of those as near, the most level). Ladder ``add`` steps: the
    climbing primitive of ``library`` with the step's signature; ladder ``remove`` steps: the
    weight-shift primitive of the move they prepare. Matched by what a primitive states (kind,
    moving contact, start and target levels), not by its name.
    """
    walking = not any(n.endswith("hand") for n in ctx.stance.names)
    dest = ctx.target if ctx.kind == ChangeKind.ADD or ctx.next_target is None else ctx.next_target
    on_patches = surface_class(dest, ctx.terrain) == "patch"
    source = surface_class(ctx.source, ctx.terrain)
    if ctx.contact.endswith("foot") and on_patches and source in ("free", "patch") and walking:
        walks = [n for n in library.names() if _moves(library.get(n), "walking", ctx.contact)]
        step = step_placement(ctx, robot if robot is not None else library.robot)
        placed = [(n, walking_placement(library.get(n))) for n in walks]
        if not placed or step is None or any(pl is None for _, pl in placed):
            return walks[0] if walks else None

        def key(item):  # the nearest (to a micrometre); of those as near, the most level (a weight
            # shift whose coming foothold is not stated gets the flat step's)
            return round(placement_distance(step, item[1]), 6), sum(map(abs, item[1]))

        return min(placed, key=key)[0]
    sig = step_signature(ctx)
    if sig is None:
        return None
    kind = _STEP_KINDS[ctx.kind]
    served = [(n, primitive_signature(p)) for n in library.names() if (p := library.get(n)).kind == kind]
    near = nearest_signature(sig, [k for _, k in served if k is not None])
    return next((n for n, k in served if k == near), None) if near is not None else None


def _segment(prim: Primitive, kind: str) -> tuple[np.ndarray, np.ndarray] | None:
    """The swing part (``kind`` ``"add"``) or the part before it (``"remove"``) of a primitive (a
    weight shift: all of it, for ``"remove"``)."""
    if prim.kind == "weight_shift":
        return (prim.path, prim.times) if kind == ChangeKind.REMOVE else None
    moving = prim.moving_contact
    phases = prim.schedule or []
    swing = [ph for ph in phases if moving is not None and moving not in ph.get("contacts", [])]
    if not swing:
        return (prim.path, prim.times) if kind == ChangeKind.ADD else None
    if kind == ChangeKind.ADD:
        t0, t1 = swing[0]["t_start"], swing[-1]["t_end"]
    else:
        t0, t1 = prim.times[0], swing[0]["t_start"]
    mask = (prim.times >= t0 - 1e-9) & (prim.times <= t1 + 1e-9)
    if mask.sum() < 2:
        return None
    return prim.path[mask], prim.times[mask] - prim.times[mask][0]


#: Any limb's arc keeps its clearance upward (walking primitives: their two ends are level).
CLEAR_UP = ((2, 1.0),)
#: A climbing limb's arc keeps its clearance upward and back from the ladder (-x).
CLIMB_CLEAR_AXES = (*CLEAR_UP, (0, -1.0))


def _smoothstep(s: np.ndarray) -> np.ndarray:
    """The minimum-jerk blend ``10 s^3 - 15 s^4 + 6 s^5`` of a phase clipped to [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def warp_path(
    robot: Robot,
    path: np.ndarray,
    times: np.ndarray,
    *,
    anchor: str,
    anchor_pose: pin.SE3,
    ctx: StepContext,
    limb: str | None,
    keep_com: bool = False,
    clear_axes: tuple[tuple[int, float], ...] = CLEAR_UP,
    keep_orientation: bool = False,
) -> np.ndarray:
    """A primitive's path moved onto a step: rigidly to its anchor, then warped to its two ends.

    Returns the ``(K, nq)`` path, starting at ``ctx.q_start`` and ending at ``ctx.q_goal``; inner
    points are projected onto ``ctx.stance`` with ``limb``'s frame (when given) on the
    primitive's arc displaced to the step's ends, and with ``keep_com`` the CoM's horizontal
    position on the primitive's own CoM path displaced the same way (a walking step's balance
    over its one sole is where the primitive put it; a point whose projection fails keeps its
    warped joint values; the planner projects again). ``clear_axes``: ``(axis, safe side)`` of
    the world coordinates of the limb's arc that are warped so as to keep the limb no closer to
    its target than the primitive's arc (:func:`_clear_blend`; default: up only). With
    ``keep_orientation`` the limb's frame also turns as on the primitive, the rotations between
    its and the step's ends blended in (a foot the primitive keeps flat stays flat: from the
    joints' blend alone, a foot coming in over rung 0 pitched 4.6° toe down, and its toe met the
    rung).
    """
    transform = ctx.stance[anchor].pose * anchor_pose.inverse()
    moved = []
    for q in np.asarray(path, dtype=float):
        base = transform * pin.XYZQUATToSE3(q[:7])
        moved.append(np.concatenate([pin.SE3ToXYZQUAT(base), q[7:]]))
    moved = np.array(moved)
    u = (times - times[0]) / max(times[-1] - times[0], 1e-9)
    w = _smoothstep(u)[:, None]
    x = np.array([x_from_q(q) for q in moved])
    x += (1 - w) * (x_from_q(ctx.q_start) - x[0]) + w * (x_from_q(ctx.q_goal) - x[-1])
    out = [np.asarray(ctx.q_start, dtype=float)]
    parts, tracks = [], []
    if limb is not None:
        frame = robot.contact_spec(limb).frame
        parts.append(FramePosition(frame, "limb"))
        placed = [robot.frame_placement(q, frame) for q in moved]
        tracks.append(_limb_track(robot, frame, np.array([m.translation for m in placed]), ctx, u, w, clear_axes))
        if keep_orientation:  # the limb turned as on the primitive, the ends' offsets blended in (feet:
            # their roll-pitch-yaw stays far from the +-90 deg pitch where it is singular)
            parts.append(FrameOrientation(frame, "limb"))
            rot = [m.rotation for m in placed]
            e0 = robot.frame_placement(ctx.q_start, frame).rotation @ rot[0].T
            e1 = robot.frame_placement(ctx.q_goal, frame).rotation @ rot[-1].T
            turn = pin.log3(e1 @ e0.T)
            blend = [pin.exp3(wk * turn) @ e0 @ r for wk, r in zip(w[:, 0], rot, strict=True)]
            tracks.append(np.array([pin.rpy.matrixToRpy(r) for r in blend]))
    if keep_com:
        parts.append(CoM("xy"))
        com = np.array([robot.com(q)[:2] for q in moved])
        c0, c1 = robot.com(ctx.q_start)[:2], robot.com(ctx.q_goal)[:2]
        tracks.append(com + (1 - w) * (c0 - com[0]) + w * (c1 - com[-1]))
    coords = CoordinateSet(robot, parts) if parts else None
    targets = np.hstack(tracks) if tracks else None
    for k in range(1, len(x) - 1):
        q = q_from_x(x[k])
        try:
            if coords is None:
                q = project(robot, q, ctx.stance, limit_margin=0.01).q
            else:
                q = project(robot, q, ctx.stance, coordinates=coords, targets=targets[k], limit_margin=0.01).q
        except ProjectionError:
            pass
        out.append(q)
    out.append(np.asarray(ctx.q_goal, dtype=float))
    return np.array(out)


def _limb_track(robot: Robot, frame: str, arc: np.ndarray, ctx: StepContext, u, w, clear_axes) -> np.ndarray:
    """The positions ``(K, 3)`` of a limb's frame along a warped primitive: its arc (the frame's
    positions on the rigidly moved primitive) displaced from the arc's ends to the step's (blend
    ``w`` at phases ``u``; :func:`_clear_blend` on ``clear_axes``)."""
    p0 = robot.frame_placement(ctx.q_start, frame).translation
    p1 = robot.frame_placement(ctx.q_goal, frame).translation
    track = arc + (1 - w) * (p0 - arc[0]) + w * (p1 - arc[-1])
    for axis, sign in clear_axes:
        d0, d1 = p0[axis] - arc[0, axis], p1[axis] - arc[-1, axis]
        if sign * (d1 - d0) > 1e-6:  # the target on the safe side of the primitive's: keep away from it
            track[:, axis] = arc[:, axis] + _clear_blend(u, arc[:, 2], d0, d1)
    return track


def _clear_blend(u: np.ndarray, z: np.ndarray, d0: float, d1: float) -> np.ndarray:
    """One coordinate of a limb's arc displacement: from ``d0`` at its start to ``d1`` by the time the
    arc (heights ``z`` at phases ``u``) first comes up to its target's height, then ``d1``.

    :func:`warp_path` uses it where the step's target lies on the safe side of the primitive's
    (higher, or farther back from a ladder): from there on, the limb is as far from its target as
    on the primitive's own arc, and before it, farther than with the plain blend. The plain blend
    ``(1 - w) d0 + w d1`` brings it in nearer: measured, a sole 1-2 cm above its rung 12 cm behind
    its placement, and a toe 1.6 cm farther in over a rung closer than the primitive's, both inside
    the planner's 2 cm rung clearance. Where the target lies the other way, the plain blend already
    keeps the limb farther from it (keeping the primitive's displacement longer instead would
    lift a foot toward the rung above). An arc that does not rise to its target takes its highest
    point.
    """
    up = np.flatnonzero(z[1:] >= z[-1] - 1e-3)
    k = int(up[0]) + 1 if z[0] < z[-1] - 1e-3 and up.size else int(np.argmax(z))
    w = _smoothstep(u / u[k]) if u[k] > 1e-9 else np.ones_like(u)
    return d0 + (d1 - d0) * w


class LibraryProvider:
    """A ``nominal`` provider for :func:`natmo.planner.plan_sequence` backed by a library.

    Called with a step's :class:`~natmo.planner.StepContext`, it returns the matching primitive's
    segment warped onto the step (:func:`warp_path`), or None. :meth:`start_configuration` tells
    the planner where an ``add`` step's primitive starts, so that the weight shift before it ends
    there.
    """

    def __init__(self, library: PrimitiveLibrary, robot: Robot | None = None):
        self.library = library
        self.robot = robot if robot is not None else library.robot

    def _primitive(self, ctx: StepContext) -> Primitive | None:
        name = primitive_for_step(ctx, self.library, self.robot)
        if name is None or name not in self.library:
            return None
        prim = self.library.get(name)
        if not prim.success or prim.anchor_contact not in ctx.stance:
            return None
        return prim

    def __call__(self, ctx: StepContext) -> PrimitiveNominalPath | None:
        prim = self._primitive(ctx)
        seg = None if prim is None else _segment(prim, ctx.kind)
        if seg is None:
            return None
        limb = ctx.contact if ctx.kind == ChangeKind.ADD else None
        path = warp_path(
            self.robot, seg[0], seg[1], anchor=prim.anchor_contact, anchor_pose=prim.anchor_pose, ctx=ctx, limb=limb,
            keep_com=prim.kind == "walking", clear_axes=CLIMB_CLEAR_AXES if prim.kind == "climbing" else CLEAR_UP,
            keep_orientation=prim.kind == "climbing" and limb in FEET,
        )  # fmt: skip
        first = ctx.stance.contacts[0]
        return PrimitiveNominalPath(path, seg[1], first.name, first.pose.copy(), prim.name)

    def missing(self, ctx: StepContext) -> str | None:
        """Why no primitive serves the step, naming its move (None: one does). The planner records it
        as the step's ``stats.nominal_missing`` when it falls back to the stand-in."""
        name = primitive_for_step(ctx, self.library, self.robot)
        move = describe_move(ctx)
        if name is None or name not in self.library:
            sig = step_signature(ctx)
            stated = f" (signature {sig})" if sig is not None else ""
            return f"no primitive in {self.library.folder} for {move}{stated}"
        prim = self.library.get(name)
        if not prim.success:
            return f"primitive {name!r} for {move} failed at build time: {prim.stats.failures[:1]}"
        if prim.anchor_contact not in ctx.stance:
            return f"primitive {name!r} for {move} is anchored to {prim.anchor_contact}, not held in the step"
        if _segment(prim, ctx.kind) is None:
            return f"primitive {name!r} has no part for the {ctx.kind} step of {move}"
        return None

    def start_configuration(self, ctx: StepContext) -> np.ndarray | None:
        """The first configuration of the ``add`` step's primitive, moved rigidly to its anchor contact.

        A climbing primitive's first configuration; a walking primitive's at the start of its
        swing (the weight already over the stance foot: where the weight shift before the swing
        is to end). Not yet on the actual stance: the planner projects it and checks it as a
        transition.
        """
        return self._swing_end(ctx, 0)

    def swing_path(self, ctx: StepContext) -> np.ndarray | None:
        """The ``add`` step's primitive's path while its limb moves, as the primitive has it (not
        warped onto the step; the planner times it to know how long the step's start is held);
        None without a primitive."""
        prim = self._primitive(ctx)
        seg = None if prim is None else _segment(prim, ChangeKind.ADD)
        return None if seg is None else seg[0]

    def end_configuration(self, ctx: StepContext) -> np.ndarray | None:
        """Where the ``add`` step's walking primitive sets its foot down (the end of its swing),
        moved rigidly to its anchor contact; None for other primitives (a climbing move ends where
        the planner's transition puts it).

        Not yet on the actual stance: the planner projects it, the limb at its actual target,
        and checks it as the step's transition.
        """
        prim = self._primitive(ctx)
        return None if prim is None or prim.kind != "walking" else self._swing_end(ctx, -1)

    def _swing_end(self, ctx: StepContext, end: int) -> np.ndarray | None:
        prim = self._primitive(ctx)
        if prim is None or prim.kind not in ("climbing", "walking"):
            return None
        if prim.kind == "walking":
            seg = _segment(prim, ChangeKind.ADD)
            if seg is None:
                return None
            q = seg[0][end]
        else:
            q = prim.path[0]
        transform = ctx.stance[prim.anchor_contact].pose * prim.anchor_pose.inverse()
        if prim.kind == "walking" and end == 0:
            # the swing starts with the CoM between the feet as the primitive has it: moved forward by
            # half of how far the rear foot actually is from where the primitive's starts (the first
            # step starts with the feet side by side, not a stride apart)
            frame = self.robot.contact_spec(prim.moving_contact).frame
            actual = self.robot.frame_placement(ctx.q_start, frame).translation
            planned = (transform * self.robot.frame_placement(q, frame)).translation
            transform = pin.SE3(np.eye(3), np.array([0.5 * (actual[0] - planned[0]), 0.0, 0.0])) * transform
        base = transform * pin.XYZQUATToSE3(q[:7])
        return np.concatenate([pin.SE3ToXYZQUAT(base), q[7:]])


def library_provider(library: PrimitiveLibrary, *, robot: Robot | None = None) -> LibraryProvider:
    """A ``nominal`` provider for :func:`natmo.planner.plan_sequence` backed by ``library``."""
    return LibraryProvider(library, robot)
