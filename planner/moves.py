"""The contact-sequence search's vocabulary: its options (:class:`PlannerOptions`), the state of
one search (:class:`Search`), the contacts held (:class:`Held`) and a limb's :class:`Target` on a
surface.

Used by :mod:`natmo.planner.search` (the best-first search), :mod:`natmo.planner.candidates`
(contact candidates and the stance's cost) and :mod:`natmo.planner.transitions`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from natmo.errors import ConfigError
from natmo.planner.samplers import NominalPath
from natmo.robot.contacts import Stance, make_contact
from natmo.world.plan import PlanStep
from natmo.world.prior import StepContext
from natmo.world.surfaces import Bar
from natmo.world.terrain import with_friction
from natmo.world.types import Failure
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
]


FEET = ("left_foot", "right_foot")

#: What a hand's move is estimated to take where the search has not planned it [s], and how high it
#: climbs [m] (a rung).
HAND_MOVE_TIME = 3.0
HAND_STEP = 0.3


HANDS = ("left_hand", "right_hand")


@dataclass(frozen=True)
class Target:
    """A contact candidate: a limb's placement on a terrain surface.

    Attributes:
        surface: The surface's name (``"ground"``, ``"rung 2"``, ``"stone left 3"``).
        pose: World placement of the contact frame.
        level: The placement's height [m].
    """

    surface: str
    pose: pin.SE3
    level: float


@dataclass
class PlannerOptions:
    """Tunables of :func:`~natmo.planner.sequence.plan_sequence` (defaults suit the shipped terrains).

    The contact search (:mod:`natmo.planner.search`) ranks its moves by a cost in seconds of motion:
    each move's planned duration, plus the *comfort* of the stance it makes
    (:func:`~natmo.planner.candidates.stance_cost`), plus ``heuristic_weight`` times the cost to go
    (the feet's foothold-way distance to the goal, :class:`~natmo.planner.guide.Guide`, at
    ``seconds_per_metre``). The comfort terms are where a climb's order comes from, on any terrain:
    measured on ``natmo bench ladder-priors`` with the earlier rule-based search, a foot moving
    up under hands less than 0.85 m above its target held 53.8k N^2 m^2 s where the same move under
    hands 1.01 m above held 38.6k (``hand_rise``), and a hand moving while one foot is a rung above
    the other held ~9k N^2 m^2 against ~3.6k with the feet level (the uneven-feet term).

    Attributes:
        stride: Strides of a walking foot: how far ahead of the other foot it lands [m] (the
            lattice of :attr:`stride_grid` adds shorter and backward placements).
        foot_y: Lateral offset of a foot from the feet's centre line on a bar [m]; on patches the
            feet stand ``lateral_grid`` apart.
        hand_y: Lateral offset of a hand's grasp on a bar across the body [m].
        hand_height: Preferred height of a grasp on a bar along the body above the feet [m].
        hand_band: Heights above the highest foot a hand may grasp at [m] (low, high).
        hand_high: Each hand held higher than this above the highest foot costs ``comfort_weight`` per
            10 cm, squared [m].
        max_turn: Largest change of a foot's heading against the other foot's [rad].
        max_rise: Largest height between a foot's new placement and the other foot, and its own
            last one [m] (on a ladder the feet climb a rung at a time).
        sole_support: Smallest share of a sole's area on its patch (a stepping stone may be shorter
            than the foot).
        hand_rise: Each hand held less than this above the highest foot costs ``comfort_weight``
            per 10 cm, squared [m].
        min_hand_rise: Below this, ten times as much per 5 cm [m] (None: no such term).
        comfort_weight: The weight of the comfort terms [s].
        heuristic_weight: The weight of the cost to go (weighted A*: > 1 trades optimality for speed).
        seconds_per_metre: The cost to go per metre of a foot's way to the goal [s/m].
        candidates: The most moves per limb a stance offers the search.
        unprimed_cost: What a move no primitive of the library serves costs beside its time [s]
            (the library's moves are the ones whose motion is optimized).
        support_margin: Smallest support margin of a candidate stance
            (:func:`~natmo.robot.support.support_margin`, in units of the weight).
        min_margin: Smallest admissible equilibrium margin.
        transition_margin: Smallest margin of a ``remove`` step's end without the removed contact
            (a weight shift that leaves some slack before a limb is lifted).
        climb_transition_margin: The same where a hand holds, and the stance left has one hand
            pulling against the feet's friction (measured: a climb whose weight shifts left margin
            0.02 fell when a hand let go; at 0.05 it was executed).
        sole_margin: Every planned configuration is balanced with its soles shrunk by this much on
            every side [m]: the centre of pressure stays that far inside each sole, room for the
            controller's feedback (measured on ``configs/terrain/walk.yaml`` and ``stairs.yaml``:
            with full soles, single-support postures planned at the sole's edge tipped the robot
            over it at the time-optimal pace). Line contacts (a sole on a bar) keep their width.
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
            ``ladder-priors``: median 352 samples against 685).
        max_steps: The most steps a Plan may have: a goal farther than that many steps is refused
            before the search, and no branch of the search grows past it.
        max_moves: The most moves the search tries (planned or failed) before it gives up.
    """

    stride: tuple[float, ...] = (0.2, 0.15, 0.1)
    foot_y: float = 0.09
    hand_y: float = 0.25
    hand_height: float = 1.0
    hand_band: tuple[float, float] = (0.3, 1.45)
    hand_high: float = 1.2
    max_turn: float = 0.4
    max_rise: float = 0.42
    sole_support: float = 0.8
    hand_rise: float = 0.85
    min_hand_rise: float | None = 0.6
    comfort_weight: float = 3.0
    heuristic_weight: float = 3.0
    seconds_per_metre: float = 14.0
    candidates: int = 3
    unprimed_cost: float = 5.0
    support_margin: float = 0.0
    min_margin: float = 0.0
    transition_margin: float = 0.02
    climb_transition_margin: float = 0.05
    sole_margin: float = 0.02
    load_safety: float = 0.8
    max_samples: int | None = 3000
    shortcut_attempts: int = 30
    keep_nominal: bool = False
    repair: bool = True
    max_steps: int = 200
    max_moves: int = 400

    def __post_init__(self):
        lo, hi = self.hand_band
        if not 0 <= lo < hi:
            raise ConfigError(f"hand_band must be (low, high) with 0 <= low < high, got {self.hand_band!r}")
        if not 0 < self.max_turn <= 1.6:
            raise ConfigError(f"max_turn must be in (0, 1.6] rad, got {self.max_turn!r}")
        if self.heuristic_weight < 1:
            raise ConfigError(f"heuristic_weight must be >= 1, got {self.heuristic_weight!r}")

    @property
    def stride_grid(self) -> tuple[float, ...]:
        """How far ahead of the other foot a foot on a patch may land [m]: the strides, two long ones
        (a step onto a landing; each costs its length beyond the strides, :func:`stance_cost`), a
        short one, level with it and a step back."""
        return tuple(sorted({*self.stride, 0.3, 0.4, 0.05, 0.0, -0.1}, reverse=True))

    @property
    def lateral_grid(self) -> tuple[float, ...]:
        """How far beside the other foot a foot on a patch may land [m]."""
        w = 2 * self.foot_y
        return (w, w + 0.06)


@dataclass
class Search:
    """The state of one contact-sequence search: its inputs, the steps planned so far, the failures
    (messages and :class:`~natmo.world.types.Failure` records), the step-planning records, and the
    caches its candidates share (support margins, reach bounds)."""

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
    guide: Any = None
    covers: Callable[[StepContext], bool] | None = None
    steps: list[PlanStep] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)
    causes: list[Failure] = field(default_factory=list)  # one record per failure, beside its message
    attempts: int = 0
    records: list[dict] = field(default_factory=list)
    support: dict = field(default_factory=dict)
    reach: dict = field(default_factory=dict)

    def cost_to_go(self, contacts: dict[str, Held]) -> float:
        """The stance's way to the goal [s]: the feet's (:meth:`goal_distance` at
        ``seconds_per_metre``) and the hands' (:meth:`hands_to_go`)."""
        feet = {f: (contacts[f].contact.pose, contacts[f].surface) for f in FEET}
        return self.options.seconds_per_metre * self.goal_distance(feet) + self.hands_to_go(contacts)

    def hands_to_go(self, contacts: dict[str, Held], feet: dict | None = None) -> float:
        """The hand moves the way still needs [s]: where the way to the goal stands on bars (soles on
        bars are lines: both hands hold), each hand must end ``min_hand_rise`` above the highest bar
        foothold of the way (or as high as the bars reach): every :data:`HAND_STEP` a hand is below
        that is one move of :data:`HAND_MOVE_TIME`, and a free hand one grasp ``hand_high`` above the
        feet. Zero where the way has no bar foothold."""
        need = self.hand_goal()
        if need is None:
            return 0.0
        top = max(contacts[f].contact.pose.translation[2] for f in FEET if f in contacts)
        moves = 0
        for h in HANDS:
            if h in contacts:
                moves += math.ceil(max(0.0, need - contacts[h].level) / HAND_STEP - 1e-6)
            else:  # a grasp as high as is comfortable from here, and the climb after it
                moves += 1 + math.ceil(max(0.0, need - top - self.options.hand_high) / HAND_STEP - 1e-6)
        return moves * HAND_MOVE_TIME

    def goal_distance(self, feet: dict) -> float:
        """The distance of feet ``{name: (pose, surface)}`` to the goal [m]: their foothold-way
        distances to the goal region, twice the midpoint's distance beyond the goal's tolerance (both
        feet still move to bring it in), and where the goal has a heading, 0.3 m per radian of the
        feet's heading off it beyond its tolerance (a turning step turns at most ``max_turn``)."""
        goal = self.terrain.goal
        d = sum(self.guide.distance(pose.translation, surface) for pose, surface in feet.values())
        mid = np.mean([pose.translation[:2] for pose, _ in feet.values()], axis=0)
        d += 2.0 * max(0.0, float(np.linalg.norm(mid - goal.position[:2])) - goal.tolerance)
        if goal.yaw is not None:
            yaws = [math.atan2(pose.rotation[1, 0], pose.rotation[0, 0]) for pose, _ in feet.values()]
            heading = math.atan2(np.mean(np.sin(yaws)), np.mean(np.cos(yaws)))
            off = abs(math.atan2(math.sin(heading - goal.yaw), math.cos(heading - goal.yaw)))
            d += 0.3 * max(0.0, off - goal.yaw_tolerance)
        return d

    def hand_goal(self) -> float | None:
        """How high the hands end on the way to the goal [m]: ``min_hand_rise`` above its highest bar
        foothold (the hands' reach at most: the highest graspable point); None without bar footholds."""
        if "hand goal" in self.reach:
            return self.reach["hand goal"]
        g = self.guide
        way = g.way(self.terrain.goal.position) if g is not None else []
        bars = [z for z, srf in way if isinstance(self.terrain.surface(srf), Bar)]
        goal_srf = self.terrain.goal.surface
        if goal_srf is not None and isinstance(self.terrain.surface(goal_srf), Bar):
            bars.append(self.terrain.surface(goal_srf).height)
        need = None
        if bars:
            rise = self.options.min_hand_rise if self.options.min_hand_rise is not None else self.options.hand_rise
            top = max((max(b.a[2], b.b[2]) for b in self.terrain.bars if b.graspable), default=0.0)
            need = min(max(bars) + rise, top)
        self.reach["hand goal"] = need
        return need


@dataclass(frozen=True)
class Held:
    """A contact the robot holds: the contact, its surface (``"ground"``, ``"rung i"``) and its height [m]."""

    contact: Any
    surface: str
    level: float


def contact_on(s: Search, name: str, surface: str, *, pose=None, q=None):
    """A contact on a terrain surface: a foot with that surface's friction (:func:`with_friction`)."""
    return with_friction(make_contact(s.robot, name, pose, q=q), s.terrain, surface)


def stance_of(contacts: dict[str, Held]) -> Stance:
    return Stance([h.contact for h in contacts.values()])
