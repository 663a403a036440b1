"""The contact search: weighted A* over stances, each move planned when the sequence is taken.

After Hauser, Bretl, Harada and Latombe (2005-2006), who search the stance graph first and plan
each step's motion only along the sequence found, the search has two levels:

* :func:`stance_search`, weighted A* over stances: a stance's moves are the contact candidates
  its surfaces offer (:func:`~natmo.planner.candidates.candidate_moves`: reachable, supported),
  each costing its estimated time plus the comfort of the stance it makes
  (:func:`~natmo.planner.candidates.stance_cost`); the cost to go is the feet's foothold-way
  distance to the goal and the hand moves still needed (:meth:`~natmo.planner.moves.Search.cost_to_go`),
  weighted by :attr:`PlannerOptions.heuristic_weight`. No configuration is computed: a node costs
  milliseconds.
* :func:`best_first` plans the moves of that sequence one after the other (the weight shift,
  then the limb's motion: :func:`~natmo.planner.sequence.try_move`). A move that cannot be
  planned is struck from the stance graph and the stance search runs again from where the plan
  stands; where no sequence is left from there, the last move taken is struck too and the plan
  steps back (lazy search: the expensive test only on the edges of the best path).

The search ends at the first stance with both feet in the goal region, standing where the goal
asks it (the base as high above the feet as half sitting, within :data:`STAND_TOLERANCE`), or
when its budget is spent (:attr:`PlannerOptions.max_moves` moves planned or failed, the total
time), or when no sequence is left. Before it starts, :func:`check_terrain` refuses a goal no
foothold way reaches, one farther than the step budget, and a goal on a bar with nothing to hold
above it. Nothing here asks which kind of terrain it plans on.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass
from itertools import count
from typing import TYPE_CHECKING

import numpy as np

from natmo.errors import InfeasibleError
from natmo.planner.candidates import BODY_RADIUS, candidate_moves, grasp_pose, shoulder_of, yaw_of
from natmo.planner.guide import Guide
from natmo.planner.moves import FEET, HANDS, Held, PlannerOptions, Search, Target
from natmo.robot.contacts import make_contact
from natmo.world.surfaces import Bar
from natmo.world.terrain import with_friction
from natmo.world.types import Failure

if TYPE_CHECKING:
    from natmo.robot.model import Robot
    from natmo.world.plan import PlanStep
    from natmo.world.terrain import Terrain

__all__ = ["Node", "best_first", "stance_search", "check_terrain", "standing", "STAND_TOLERANCE", "start_soles"]

#: A plan ends standing where its base is at most this far below half sitting's height above the feet [m].
STAND_TOLERANCE = 0.05
#: The most stances one stance search expands.
MAX_STANCES = 4000


@dataclass
class Node:
    """A stance the plan reached: its contacts, configuration, the steps that led there, and the move."""

    contacts: dict[str, Held]
    q: np.ndarray
    parent: Node | None = None
    steps: tuple = ()
    move: tuple | None = None  # (stance key, limb, target key) of the move from the parent
    depth: int = 0

    def plan_steps(self) -> list[PlanStep]:
        """Every step from the start to this stance."""
        chain, node = [], self
        while node is not None:
            chain.append(node.steps)
            node = node.parent
        return [st for steps in reversed(chain) for st in steps]


def start_soles(robot: Robot) -> np.ndarray:
    """Where the soles stand at the start: half sitting at the origin [m]."""
    q0 = robot.posture("half_sitting")
    return np.array([robot.frame_placement(q0, robot.contact_spec(f).frame).translation for f in FEET])


def standing(robot: Robot, contacts: dict[str, Held], q: np.ndarray) -> bool:
    """Whether the base stands as high above the highest foot as in half sitting (within the tolerance)."""
    top = max(contacts[f].contact.pose.translation[2] for f in FEET if f in contacts)
    return bool(q[2] >= top + robot.posture("half_sitting")[2] - STAND_TOLERANCE)


def _feet(contacts: dict[str, Held]) -> dict:
    return {
        f: (contacts[f].surface, contacts[f].contact.pose.translation, yaw_of(contacts[f].contact.pose.rotation))
        for f in FEET
        if f in contacts
    }


def geometric_goal(s: Search, contacts: dict[str, Held]) -> bool:
    """Whether a stance is a goal stance: both feet in the goal region, and where a sole stands on a bar
    (a line), both hands at least ``min_hand_rise`` above the feet (so that the body can stand)."""
    goal = s.terrain.goal
    if not goal.reached(_feet(contacts)):
        return False
    if not goal.stand or not any(isinstance(s.terrain.surface(contacts[f].surface), Bar) for f in FEET):
        return True
    top = max(contacts[f].contact.pose.translation[2] for f in FEET)
    return all(h in contacts and contacts[h].level >= top + _stand_rise(s.options) - 1e-9 for h in HANDS)


def _stand_rise(o: PlannerOptions) -> float:
    """How high above the feet a hand holds for the body to stand on bars [m]."""
    return o.min_hand_rise if o.min_hand_rise is not None else o.hand_rise


def goal_reached(s: Search, contacts: dict[str, Held], q: np.ndarray) -> bool:
    """The plan's goal test: the goal stance reached, standing where the goal asks it."""
    goal = s.terrain.goal
    if not all(f in contacts for f in FEET) or not goal.reached(_feet(contacts)):
        return False
    return not goal.stand or standing(s.robot, contacts, q)


def stance_key(contacts: dict[str, Held]) -> tuple:
    """A stance's identity: its contacts' surfaces and places to 2 cm."""
    return tuple(sorted((n, h.surface, *np.round(h.contact.pose.translation / 0.02)) for n, h in contacts.items()))


def target_key(limb: str, target: Target) -> tuple:
    return (limb, target.surface, *np.round(target.pose.translation / 0.02))


def _placed(s: Search, contacts: dict[str, Held], limb: str, target: Target) -> dict[str, Held]:
    after = dict(contacts)
    contact = with_friction(make_contact(s.robot, limb, target.pose), s.terrain, target.surface)
    after[limb] = Held(contact, target.surface, target.level)
    return after


def stance_search(s: Search, contacts: dict[str, Held], bad: set, *, q=None) -> list[tuple[str, Target]] | None:
    """Weighted A* over stances from ``contacts``: the moves to the nearest goal stance, best first
    (``[]``: ``contacts`` is one), or None where no sequence is left (moves in ``bad`` struck)."""
    o = s.options
    tie = count()
    heap = [(0.0, 0, next(tie), contacts, None, None, 0.0, q)]
    parents: dict[tuple, tuple] = {}
    closed: set = set()
    expanded = 0
    while heap and expanded < MAX_STANCES:
        _, neg_depth, _, cur, parent, move, g, q_here = heapq.heappop(heap)
        key = stance_key(cur)
        if key in closed:
            continue
        closed.add(key)
        parents[key] = (parent, move)
        if geometric_goal(s, cur):
            moves = []
            while parents[key][0] is not None:
                parent, move = parents[key]
                moves.append(move)
                key = parent
            return moves[::-1]
        expanded += 1
        struck = (lambda limb, target, key=key: (key, *target_key(limb, target)) in bad) if bad else None
        for limb, target, est in candidate_moves(s, cur, q_here, exclude=struck):
            after = _placed(s, cur, limb, target)
            if stance_key(after) in closed:
                continue
            g2 = g + est
            f = g2 + o.heuristic_weight * s.cost_to_go(after)
            heapq.heappush(heap, (f, neg_depth - 1, next(tie), after, key, (limb, target), g2, None))
    return None


def best_first(s: Search, contacts: dict[str, Held], q: np.ndarray, try_move) -> tuple[bool, Node]:
    """Search from the stance ``contacts`` at ``q``; ``(found, node)``: the goal's node, or the node
    nearest the goal (the partial plan). ``try_move(s, contacts, q, limb, target)`` plans a move and
    returns ``(contacts after, q after)`` or ``(None, None)``; the steps it plans are appended to
    ``s.steps`` (reset to the node's steps before each move)."""
    o = s.options
    node = best = Node(contacts, q)
    best_h = s.cost_to_go(contacts)
    bad: set = set()
    tried = 0
    while True:
        if goal_reached(s, node.contacts, node.q):
            return True, node
        if time.perf_counter() > s.deadline or tried >= o.max_moves:
            why = f"PlannerOptions.max_moves {o.max_moves}" if tried >= o.max_moves else "the search's total time"
            s.failures.append(f"search budget spent after {tried} moves ({why})")
            s.causes.append(Failure("budget", "", float(tried), len(best.plan_steps())))
            return False, best
        moves = stance_search(s, node.contacts, bad, q=node.q)
        if moves == [] and node.parent is not None:  # a goal stance, but not standing: another way there
            moves = None
        if moves is None or not moves:
            if node.parent is None:
                s.failures.append(f"no contact sequence left after {tried} moves")
                s.causes.append(Failure("exhausted", "", float(tried), len(best.plan_steps())))
                return False, best
            bad.add(node.move)
            node = node.parent
            continue
        for limb, target in moves:
            tried += 1
            key = stance_key(node.contacts)
            tkey = target_key(limb, target)
            if limb in HANDS:  # the grasp turned to the shoulder where the body actually is
                target = Target(target.surface, grasp_pose(s.terrain.surface(target.surface),
                                                           target.pose.translation, shoulder_of(s, limb, node.q)),
                                target.level)  # fmt: skip
            s.steps[:] = node.plan_steps()
            n0 = len(s.steps)
            after, q_end = try_move(s, node.contacts, node.q, limb, target)
            if after is None:
                bad.add((key, *tkey))
                break
            node = Node(after, q_end, node, tuple(s.steps[n0:]), (key, *tkey), node.depth + 1)
            h = s.cost_to_go(after)
            if h < best_h - 1e-9:
                best, best_h = node, h
            if len(s.steps) + 2 > o.max_steps or tried >= o.max_moves:
                break
            if goal_reached(s, after, q_end):
                return True, node


def check_terrain(robot: Robot, terrain: Terrain, options: PlannerOptions | None = None, guide: Guide | None = None):
    """Refuse, before searching, a goal no plan of this planner reaches; return the :class:`Guide`.

    Necessary conditions only (a refused goal is out of reach for certain, an accepted one may
    still fail): a foothold way from the start to the goal region (:meth:`Guide.why_unreachable`);
    a goal within the step budget (each foot's way over the longest step, two steps a move, at
    most :attr:`PlannerOptions.max_steps`); and where the goal's surface is a bar (soles on a bar
    are lines, which hold the robot only with both hands), something graspable at least
    ``min_hand_rise`` above the bar's top.

    Raises:
        InfeasibleError: Naming each cause; ``err.causes`` holds them as
            :class:`~natmo.world.types.Failure` records (``unreachable``, ``budget``, ``handhold``).
    """
    o = PlannerOptions() if options is None else options
    start = start_soles(robot)
    guide = guide if guide is not None else Guide(terrain, start, step=0.45, rise=o.max_rise, body_radius=BODY_RADIUS)
    causes, why = [], []
    text = guide.why_unreachable(start)
    if text is not None:
        causes.append(Failure("unreachable", terrain.goal.surface or "", math.nan))
        why.append(text)
    else:
        ways = [guide.distance(p) for p in start]
        moves = sum(math.ceil(max(d - terrain.goal.tolerance, 0.0) / guide.step) for d in ways)
        if 2 * moves > o.max_steps:
            causes.append(Failure("budget", "", float(2 * moves)))
            why.append(
                f"the goal is {max(ways):.2f} m of footholds away: at most {guide.step:g} m a step, that is at least "
                f"{2 * moves} steps, more than the step budget (PlannerOptions.max_steps {o.max_steps})"
            )
    goal = terrain.goal
    if goal.surface is not None and isinstance(terrain.surface(goal.surface), Bar):
        bar = terrain.surface(goal.surface)
        top = bar.height + bar.radius
        heights = [max(float(b.a[2]), float(b.b[2])) - top for b in terrain.bars if b.graspable]
        need = _stand_rise(o)
        if not any(h >= need - 1e-9 for h in heights):
            best = max(heights, default=-math.inf)
            causes.append(Failure("handhold", goal.surface, best))
            why.append(
                f"the feet are to end on {goal.surface!r}, where soles on a bar stand only with both hands "
                f"holding, but nothing graspable reaches {need:g} m above it (PlannerOptions.min_hand_rise; "
                f"the highest is {best:.2f} m above)"
            )
    if causes:
        err = InfeasibleError(f"this goal cannot be reached: {'; '.join(why)}")
        err.plan, err.failures, err.causes = None, why, tuple(causes)
        raise err
    return guide
