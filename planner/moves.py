"""The contact-sequence search's vocabulary: its options (:class:`PlannerOptions`), the state of
one search (:class:`Search`), the contacts held (:class:`Held`), the goal test and the candidate
moves (:func:`candidate_moves`: a limb and its :class:`Target` on the terrain, best first), and
the ladder check made before searching (:func:`check_ladder`).

Used by :mod:`natmo.planner.sequence` (the search) and :mod:`natmo.planner.transitions`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from natmo.planner.samplers import NominalPath

from natmo.errors import ConfigError, InfeasibleError
from natmo.robot.contacts import Stance, make_contact
from natmo.robot.reach import chain_length
from natmo.robot.roles import joint_body_frame, role_joint, side_of
from natmo.world.plan import PlanStep
from natmo.world.prior import StepContext
from natmo.world.terrain import with_friction
from natmo.world.types import GROUND, GROUND_LEVEL, Failure, TerrainKind, surface_name
from natmo.world.validity import CollisionChecker

if TYPE_CHECKING:
    from collections.abc import Callable

    from natmo.robot.model import Robot
    from natmo.world.terrain import Terrain

__all__ = [
    "FEET",
    "HANDS",
    "Target",
    "PlannerOptions",
    "Search",
    "Held",
    "contact_on",
    "stance_of",
    "goal_reached",
    "candidate_moves",
    "check_ladder",
]


FEET = ("left_foot", "right_foot")


HANDS = ("left_hand", "right_hand")


@dataclass(frozen=True)
class Target:
    """A contact candidate: a limb's placement on a terrain surface.

    Attributes:
        surface: ``"ground"`` or ``"rung i"``.
        pose: World placement of the contact frame.
        level: Rung index (ground: -1), or the foothold's x on flat ground [m].
    """

    surface: str
    pose: pin.SE3
    level: float


#: The orders a ladder's moves may take (:attr:`PlannerOptions.climb_order`).
CLIMB_ORDERS = ("lateral", "feet_first", "staggered")


@dataclass
class PlannerOptions:
    """Tunables of :func:`~natmo.planner.sequence.plan_sequence` (defaults suit the shipped terrains).

    Attributes:
        stride: Flat ground: stride candidates (how far the moving foot lands ahead of the other) [m].
        foot_y: Lateral offset of footholds from the centre line [m].
        hand_y: Lateral offset of hand grasps on a rung [m].
        hand_height: Preferred height of the first grasps above the feet [m].
        min_hand_gap: Smallest number of rungs between the feet's rung and the hands' rung.
        max_hand_gap: Largest such number.
        min_hand_rise: A foot moves up only where the lower hand's rung is at least this much
            higher than the foot's target rung [m] (None: the rung count ``min_hand_gap`` alone).
        hand_rise: Where the lower hand's rung is less than this much above the foot's target [m],
            the hands move up first wherever they may, and the foot's move comes after them (a
            preference of the order, not a rule: the search still falls back to the foot). None:
            no preference. Measured with validation on ``natmo bench ladder-priors`` (61e84c2
            against 165cd61): the prior's executed ``int tau^T tau dt`` falls on all 20 ladders
            (median -16 %), the stand-in's by 9 %; on seed 15 the left foot onto rung 1 held 38.6k
            N^2 m^2 s under hands 1.01 m above its target (the stand-in's), 53.8k under 0.76 m (the
            prior's), and with both hands higher the hands move while both feet stand on one rung.
        final_hand_gap: Ladder goal: the hands end at least this many rungs above the feet (or on
            the top rung), so the robot can stand upright at the end.
        climb_order: Which move a ladder tries first where a foot and a hand may both move.
            ``"staggered"`` (default): where the hands are level, the right hand goes a rung ahead
            before the feet move, so that the feet climb as a pair (right, then left) under hands a
            rung apart and every hand moves with both feet on one rung; ``"lateral"``: a hand
            follows the foot on its side (right foot, right hand, left foot, left hand);
            ``"feet_first"``: the feet move whenever the hands are high enough, then the hands.
            Measured on ``natmo bench ladder-priors`` (20 ladders, validated, paired with the
            stand-in on the 12 seeds both plan): staggered lowers the prior's torque integral
            below the stand-in's on 9 of 12 (lateral: 5 of 12) with the same weight shifts; a
            hand moving while one foot is a rung above the other holds ~9k N^2 m^2 against ~3.6k
            with the feet level.
        min_margin: Smallest admissible equilibrium margin.
        transition_margin: Smallest margin of a ``remove`` step's end without the removed contact
            (a weight shift that leaves some slack before a limb is lifted).
        climb_transition_margin: The same on a ladder, where the stance left has one hand pulling
            against the feet's friction on a rung (measured: a climb whose weight shifts left
            margin 0.02 fell when a hand let go; at 0.05 it was executed).
        load_safety: Every planned configuration is balanced with its grasp wrenches and joint
            torques within this fraction of their bounds (:class:`~natmo.robot.balance.Equilibrium`'s
            ``bound_scale``), leaving the controller room for what dynamics adds (measured: a climb
            planned at the full bounds had a wrist at its 30 N m limit holding one grasp, and fell).
        max_samples: Samples per step planning (a deterministic budget; None: the time limit only).
        shortcut_attempts: Random shortcut attempts per step.
        keep_nominal: A nominal path that is valid as it is stays the step's path (no
            shortcutting): the primitive's motion is kept. False (default): every path is
            shortcut alike (measured on 3 ladders: shortcut primitive paths move the limbs that
            keep their contact 2x less and take half the time of kept ones).
        repair: Where a nominal path is not valid as it is, its valid ends seed the two
            trees of RRT-Connect and most samples go between them (True, default); False: the
            trees grow from the step's ends alone, samples around the whole path (measured on
            ``ladder-priors``: median 352 samples against 685, and slower steps where a path was
            repaired; see the README's *Economy on ladders*).
        max_steps: Give up after this many steps in the plan.
    """

    stride: tuple[float, ...] = (0.2, 0.15, 0.1)
    foot_y: float = 0.09
    hand_y: float = 0.25
    hand_height: float = 1.0
    min_hand_gap: int = 2
    max_hand_gap: int = 3
    min_hand_rise: float | None = 0.6
    hand_rise: float | None = 0.85
    final_hand_gap: int = 3
    climb_order: str = "staggered"
    min_margin: float = 0.0
    transition_margin: float = 0.02
    climb_transition_margin: float = 0.05
    load_safety: float = 0.8
    max_samples: int | None = 3000
    shortcut_attempts: int = 30
    keep_nominal: bool = False
    repair: bool = True
    max_steps: int = 200

    def __post_init__(self):
        if self.climb_order not in CLIMB_ORDERS:
            raise ConfigError(f"climb_order must be one of {list(CLIMB_ORDERS)}, got {self.climb_order!r}")


@dataclass
class Search:
    """The state of one contact-sequence search: its inputs, the steps planned so far, the failures
    (messages and :class:`~natmo.world.types.Failure` records) and the step-planning records."""

    robot: Robot
    terrain: Terrain
    sampler: str
    time_limit: float
    rng_seed: int
    options: PlannerOptions
    nominal: Callable[[StepContext], NominalPath | None] | None
    progress: Callable[[int, PlanStep], None] | None
    collision: CollisionChecker
    deadline: float
    steps: list[PlanStep] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)
    causes: list[Failure] = field(default_factory=list)  # one record per failure, beside its message
    attempts: int = 0
    records: list[dict] = field(default_factory=list)


@dataclass(frozen=True)
class Held:
    """A contact the robot holds: the contact, its surface (``"ground"``, ``"rung i"``) and level."""

    contact: Any
    surface: str
    level: float


def contact_on(s: Search, name: str, surface: str, *, pose=None, q=None):
    """A contact on a terrain surface: a foot with that surface's friction (:func:`with_friction`)."""
    return with_friction(make_contact(s.robot, name, pose, q=q), s.terrain, surface)


def stance_of(contacts: dict[str, Held]) -> Stance:
    return Stance([h.contact for h in contacts.values()])


def goal_reached(s: Search, contacts: dict[str, Held]) -> bool:
    t = s.terrain
    if not all(f in contacts for f in FEET):
        return False
    if t.kind == TerrainKind.FLAT:
        mid = (contacts["left_foot"].contact.pose.translation + contacts["right_foot"].contact.pose.translation) / 2
        return abs(mid[0] - t.goal_distance) <= t.goal_tolerance and abs(mid[1]) <= t.goal_tolerance
    goal = t.climb_rungs - 1
    if not all(contacts[f].surface == surface_name("rung", goal) for f in FEET):
        return False
    # hands high enough to stand upright at the end (as high as the ladder allows)
    hands = min(contacts[h].level for h in HANDS if h in contacts) if all(h in contacts for h in HANDS) else -1
    return hands >= min(goal + s.options.final_hand_gap, len(t.ladder.rungs) - 1)


def candidate_moves(s: Search, contacts: dict[str, Held], q: np.ndarray) -> list[tuple[str, Target]]:
    """Candidate moves (limb, target), best first."""
    t, o = s.terrain, s.options
    out: list[tuple[str, Target]] = []
    if t.kind == TerrainKind.FLAT:
        lf, rf = (contacts[f].contact.pose.translation for f in FEET)
        rear = "left_foot" if lf[0] < rf[0] - 1e-9 else "right_foot" if rf[0] < lf[0] - 1e-9 else "right_foot"
        other = lf if rear == "right_foot" else rf
        y = o.foot_y if rear == "left_foot" else -o.foot_y
        for stride in o.stride:
            x = min(other[0] + stride, t.goal_distance)
            if x <= contacts[rear].contact.pose.translation[0] + 1e-6 or any(abs(x - m[1].level) < 1e-6 for m in out):
                continue
            out.append((rear, Target(GROUND, pin.SE3(np.eye(3), np.array([x, y, 0.0])), x)))
        return out
    lad = t.ladder
    rungs = lad.rungs
    feet_level = max(contacts[f].level for f in FEET if f in contacts)
    free_hands = [h for h in HANDS if h not in contacts]
    if free_hands:  # first grasps: rungs near hand_height above the feet, nearest first
        h = "right_hand" if "right_hand" in free_hands else free_hands[0]
        other = [contacts[x].level for x in HANDS if x in contacts]
        cands = [r for r in rungs if r.index >= feet_level + o.min_hand_gap]
        if other:
            cands = [r for r in cands if r.index == other[0]] + [r for r in cands if r.index != other[0]]
        else:
            cands.sort(key=lambda r: abs(r.height - o.hand_height))
        return [(h, _hand_target(s, h, r, q)) for r in cands[:3]]
    hands_level = min(contacts[h].level for h in HANDS)
    goal = t.climb_rungs - 1
    # Feet move while the hands are far enough above; otherwise the lower hand moves up.
    lf_level, rf_level = contacts["left_foot"].level, contacts["right_foot"].level
    foot = "right_foot" if rf_level <= lf_level else "left_foot"
    nxt = int(min(lf_level, rf_level)) + 1 if lf_level == rf_level else int(max(lf_level, rf_level))
    rise = rungs[int(hands_level)].height - rungs[nxt].height if nxt < len(rungs) else 0.0
    if (
        nxt <= goal
        and nxt <= hands_level - o.min_hand_gap
        and (o.min_hand_rise is None or rise >= o.min_hand_rise - 1e-9)
    ):
        out.append((foot, _foot_target(s, foot, rungs[nxt])))
    lh, rh = contacts["left_hand"].level, contacts["right_hand"].level
    hand = "right_hand" if rh <= lh else "left_hand"
    for up in (1, 2):
        k = int(min(lh, rh)) + up if lh == rh else int(max(lh, rh))
        if (
            k < len(rungs)
            and k - feet_level <= o.max_hand_gap + 1
            and not any(m[0] == hand and m[1].level == k for m in out)
        ):
            out.append((hand, _hand_target(s, hand, rungs[k], q)))
        if lh != rh:
            break
    if o.climb_order == "lateral" and lf_level != rf_level:  # the hand on the side of the foot that is up
        up = "right" if rf_level > lf_level else "left"
        out.sort(key=lambda m: m[0] != f"{up}_hand")
    elif o.climb_order == "staggered" and lh == rh:  # level hands: one goes ahead before the feet move
        out.sort(key=lambda m: m[0] not in HANDS)
    if o.hand_rise is not None and rise < o.hand_rise - 1e-9:  # hands low over the foot's target: they go first
        out.sort(key=lambda m: m[0] not in HANDS)
    return out


def _foot_target(s: Search, foot: str, rung) -> Target:
    y = s.options.foot_y if foot == "left_foot" else -s.options.foot_y
    return Target(
        surface_name("rung", rung.index), pin.SE3(np.eye(3), rung.top_pose().translation + [0, y, 0]), rung.index
    )


def _hand_target(s: Search, hand: str, rung, q: np.ndarray) -> Target:
    """Grasp frame on the rung: y along the rung, -z (wrist to fingers) pointing from the shoulder to the rung."""
    robot = s.robot
    y = s.options.hand_y if hand == "left_hand" else -s.options.hand_y
    pos = rung.center + np.array([0.0, y, 0.0])
    joint = role_joint(robot, f"{side_of(hand)}_shoulder_pitch")
    shoulder = robot.frame_placement(q, joint_body_frame(robot, joint)).translation
    d = pos - shoulder
    phi = math.atan2(d[2], max(d[0], 1e-3))
    beta = -(math.pi / 2 + phi)
    return Target(surface_name("rung", rung.index), pin.SE3(pin.utils.rotate("y", beta), pos), rung.index)


def check_ladder(robot: Robot, terrain: Terrain, o: PlannerOptions | None = None) -> None:
    """Refuse a ladder that no contact sequence of this planner can climb, before searching.

    Necessary conditions only (a refused ladder is impossible, an accepted one may still fail):
    every limb's contact point on its rung (``|hand_y|``, ``|foot_y|`` < half the rung's length),
    and every contact the sequence must make within the length of the kinematic chain
    (:func:`~natmo.robot.reach.chain_length`) from the contacts held meanwhile: the first grasps
    from both soles at their start, the first foot on rung 0 from the other sole at its start,
    and each later rung from the one below it; and a rung ``min_hand_gap`` above the goal's for
    the hands.

    Raises:
        InfeasibleError: Naming each cause; ``err.causes`` holds them as
            :class:`~natmo.world.types.Failure` records (``rung width``, ``reach``, ``handhold``).
    """
    lad, o = terrain.ladder, PlannerOptions() if o is None else o
    if lad is None:
        return
    causes, why = [], []
    for limbs, y, option in (("hands grasp", o.hand_y, "hand_y"), ("feet stand", o.foot_y, "foot_y")):
        if abs(y) >= lad.width / 2:
            causes.append(Failure("rung width", limbs.split()[0], lad.width))
            why.append(
                f"the rungs are {lad.width:g} m long, and the {limbs} {abs(y):g} m off their centre "
                f"(PlannerOptions.{option}): beyond the rung"
            )
    goal, top = terrain.climb_rungs - 1, len(lad.rungs) - 1
    if goal + o.min_hand_gap > top:
        causes.append(Failure("handhold", surface_name("rung", goal), float(top - goal)))
        why.append(
            f"the feet are to end on rung {goal} (climb_rungs {terrain.climb_rungs}) with the hands at least "
            f"{o.min_hand_gap} rungs above them (PlannerOptions.min_hand_gap), but the top rung is {top}: "
            f"climb at most {top + 1 - o.min_hand_gap} rungs of this ladder"
        )
    for failure, text in _reach_problems(robot, terrain, o):
        causes.append(failure)
        why.append(text)
    if causes:
        err = InfeasibleError(f"this ladder cannot be climbed: {'; '.join(why)}")
        err.plan, err.failures, err.causes = None, why, tuple(causes)
        raise err


def _reach_problems(robot: Robot, terrain: Terrain, o: PlannerOptions) -> list[tuple[Failure, str]]:
    """The contacts of a climb beyond reach (see :func:`check_ladder`), with their messages."""
    rungs, q0 = terrain.ladder.rungs, robot.posture("half_sitting")
    frame = {n: robot.contact_spec(n).frame for n in (*FEET, *HANDS)}
    sole = {f: robot.frame_placement(q0, frame[f]).translation for f in FEET}
    legs = chain_length(robot, frame["left_foot"], frame["right_foot"])
    out = []

    def foothold(rung, f: str) -> np.ndarray:
        return rung.top_pose().translation + [0.0, o.foot_y if f == "left_foot" else -o.foot_y, 0.0]

    d = min(float(np.linalg.norm(foothold(rungs[0], f) - sole[g])) for f, g in (FEET, FEET[::-1]))
    if d > legs:
        text = f"rung 0's foothold is {d:.2f} m from the other sole, and the legs reach {legs:.2f} m at most"
        out.append((Failure("reach", "rung 0", d), text))
    for lo, hi in zip(rungs[: terrain.climb_rungs - 1], rungs[1 : terrain.climb_rungs], strict=True):
        d = float(np.linalg.norm(foothold(hi, "right_foot") - foothold(lo, "left_foot")))
        if d > legs:
            text = f"rung {hi.index}'s foothold is {d:.2f} m from rung {lo.index}'s (the legs reach {legs:.2f} m)"
            out.append((Failure("reach", f"rung {hi.index}", d), text))
    for h in HANDS:  # the first grasps: both feet still where they started
        y = o.hand_y if h == "left_hand" else -o.hand_y
        arm = {f: chain_length(robot, frame[f], frame[h]) for f in FEET}
        cands = [r for r in rungs if r.index >= GROUND_LEVEL + o.min_hand_gap]
        # per rung, the foot it is farthest beyond the reach of (a grasp needs both within reach)
        worst = [
            max((float(np.linalg.norm(r.center + [0.0, y, 0.0] - sole[f])) - arm[f], f) for f in FEET) for r in cands
        ]
        if cands and min(worst)[0] > 0.0:
            k = worst.index(min(worst))
            (excess, f), near = worst[k], cands[k].index
            text = (
                f"no rung {h} may grasp first is within its reach from the soles (the nearest, rung {near}, "
                f"is {excess + arm[f]:.2f} m from the {f.split('_')[0]} sole; the reach is {arm[f]:.2f} m)"
            )
            out.append((Failure("reach", f"{h} rung {near}", excess + arm[f]), text))
    return out
