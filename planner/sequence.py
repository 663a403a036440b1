"""Contact-sequence planning: a stance graph search with per-step OMPL motion planning.

After Hauser et al. and Bretl: the planner chooses the next contact change, finds a *transition
configuration* that lies in both stances (projection with a CoM target over the new support,
then validity), plans the step's motion on the current stance's constrained space, and moves on;
when no candidate of a move works it backtracks to the previous move (depth-first search with
heuristic ordering of the candidates).

A *move* relocates one limb: a ``remove`` step (shift the weight within the current stance to a
configuration balanced without that limb) followed by an ``add`` step (bring the free limb to its
new contact). Free hands (at the start) are added directly.

* Flat ground: the rear foot moves ahead of the other by one of the stride candidates until both
  feet stand at the goal distance (their midpoint within the goal tolerance).
* Ladder: both hands grasp rungs, then the feet climb one rung at a time and the hands follow,
  keeping hands at least ``min_hand_gap`` rungs above the feet, until both feet stand on rung
  ``terrain.climb_rungs`` (1 = the first rung).
"""

from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from natmo.planner.samplers import (
    SAMPLERS,
    NominalPath,
    Sampler,
    interpolated_nominal_path,
)
from natmo.planner.step_planner import solve_step

from natmo.errors import ConfigError, InfeasibleError, ProjectionError
from natmo.robot.configuration import base_rotation
from natmo.robot.contacts import Stance, make_contact
from natmo.robot.coordinates import CoM, CoordinateSet, FramePosition
from natmo.robot.ik import Posture, project
from natmo.robot.roles import joint_body_frame, role_joint, side_of
from natmo.world.plan import ContactChange, Plan, PlanStats, PlanStep
from natmo.world.prior import StepContext
from natmo.world.terrain import with_friction
from natmo.world.types import GROUND, GROUND_LEVEL, ChangeKind, Failure, TerrainKind, surface_name
from natmo.world.validity import MAX_BASE_TILT_DEG, CollisionChecker, StepValidity, Swing

if TYPE_CHECKING:
    from collections.abc import Callable

    from natmo.robot.model import Robot
    from natmo.world.terrain import Terrain

__all__ = [
    "Target",
    "StepContext",
    "PlannerOptions",
    "plan_sequence",
    "check_ladder",
    "limb_travel",
    "base_box",
    "FEET",
    "HANDS",
]

# Transition configurations keep their joints this far inside the limits [rad]: OMPL's
# projections and geodesic motions near a configuration at a limit leave the bounds and fail.
LIMIT_MARGIN = 0.01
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


@dataclass
class PlannerOptions:
    """Tunables of :func:`plan_sequence` (defaults suit the shipped terrains).

    Attributes:
        stride: Flat ground: stride candidates (how far the moving foot lands ahead of the other) [m].
        foot_y: Lateral offset of footholds from the centre line [m].
        hand_y: Lateral offset of hand grasps on a rung [m].
        hand_height: Preferred height of the first grasps above the feet [m].
        min_hand_gap: Smallest number of rungs between the feet's rung and the hands' rung.
        max_hand_gap: Largest such number.
        final_hand_gap: Ladder goal: the hands end at least this many rungs above the feet (or on
            the top rung), so the robot can stand upright at the end.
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
        max_steps: Give up after this many steps in the plan.
    """

    stride: tuple[float, ...] = (0.2, 0.15, 0.1)
    foot_y: float = 0.09
    hand_y: float = 0.25
    hand_height: float = 1.0
    min_hand_gap: int = 2
    max_hand_gap: int = 3
    final_hand_gap: int = 3
    min_margin: float = 0.0
    transition_margin: float = 0.02
    climb_transition_margin: float = 0.05
    load_safety: float = 0.8
    max_samples: int | None = 3000
    shortcut_attempts: int = 30
    keep_nominal: bool = False
    max_steps: int = 200


@dataclass
class _Search:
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


def plan_sequence(
    terrain: Terrain,
    *,
    robot: Robot | str | Path | None = None,
    sampler: str = "primitive",
    time_limit: float = 10.0,
    total_time: float | None = None,
    seed: int = 0,
    nominal: Callable[[StepContext], NominalPath | None] | None = None,
    library=None,
    options: PlannerOptions | None = None,
    progress: Callable[[int, PlanStep], None] | None = None,
) -> Plan:
    """Plan a contact sequence and the motion of every step.

    Args:
        terrain: Flat ground or a ladder (:func:`natmo.planner.load_terrain`).
        robot: The robot, or a shipped name or YAML path (default ``hrp2``); starts in ``half_sitting`` at the origin.
        sampler: ``"primitive"`` (the prior around the optimized primitives' adapted paths),
            ``"interpolated"`` (the same prior around the interpolated stand-in path),
            ``"uniform"`` (baseline) or ``"fixed"`` (the primitives' adapted paths as they are).
        time_limit: Planning time per step [s] (> 0).
        total_time: Time for the whole search [s] (default: ``50 * time_limit``).
        seed: Seed of every random choice (same seed, same plan, unless a time limit cuts a search).
        nominal: Provider of a step's nominal path; called with a :class:`StepContext`; returning
            None uses :func:`~natmo.planner.samplers.interpolated_nominal_path` (the step is
            counted in ``plan.stats.steps_without_primitive``). Default for ``"primitive"`` and
            ``"fixed"``: :func:`natmo.primitives.provider.library_provider` of ``library``.
        library: A :class:`~natmo.primitives.library.PrimitiveLibrary` or its folder, loaded as it
            is (a truncated or stale file is a ``LibraryError``); default: the shipped primitives
            in the cache, ``$NATMO_CACHE/primitives/<robot hash>``, built there when missing or
            out of date.
        options: :class:`PlannerOptions`.
        progress: Called as ``progress(index, step)`` after each planned step.

    Returns:
        The :class:`~natmo.planner.Plan` (``plan.stats.success`` is True).

    Raises:
        ConfigError: Unknown sampler, non-positive time limit, or a terrain that is not a Terrain.
        LibraryError: An explicit library folder with a refused (truncated, stale) or no primitive file.
        InfeasibleError: A ladder that no sequence can climb (refused before the search: rungs
            narrower than the limbs' spacing or beyond their reach, no handhold above the goal;
            ``err.causes``), or no contact
            sequence found; the message names the step and the reason, ``err.causes`` holds one
            :class:`~natmo.world.types.Failure` per failed step or transition.
    """
    from natmo.robot.model import Robot

    seed = _check_arguments(terrain, sampler, time_limit, total_time, seed, options, library)
    robot = robot if isinstance(robot, Robot) else Robot.load("hrp2" if robot is None else robot)
    options = PlannerOptions() if options is None else options
    check_ladder(robot, terrain, options)
    if nominal is None and Sampler(sampler).uses_library:
        nominal = _library_provider(robot, library)
    total = 50.0 * time_limit if total_time is None else float(total_time)
    t0 = time.perf_counter()
    search = _Search(
        robot,
        terrain,
        sampler,
        float(time_limit),
        int(seed),
        options,
        nominal,
        progress,
        CollisionChecker(robot, terrain),
        t0 + total,
    )
    q0 = robot.posture("half_sitting")
    contacts = {n: _Held(_contact(search, n, GROUND, q=q0), GROUND, -1.0) for n in FEET}
    ok = _dfs(search, contacts, q0, depth=0)
    stats = _plan_stats(search, ok, time.perf_counter() - t0, time_limit)
    plan = Plan(robot.model_hash, terrain.to_dict(), list(search.steps), sampler, int(seed), stats, robot.config.name)
    if not ok:
        raise _no_sequence(search, plan)
    return plan


def _no_sequence(search: _Search, plan: Plan) -> InfeasibleError:
    """The search's failure: its most frequent cause and its last failure, with the partial plan
    (``err.plan``), every failure's message (``err.failures``) and record (``err.causes``)."""
    why = search.failures[-1] if search.failures else "no candidate move"
    err = InfeasibleError(
        f"no contact sequence found on {search.terrain.kind} terrain with sampler {search.sampler!r} "
        f"after {search.attempts} attempted steps; {_most_often(search.causes)}last failure: {why}"
    )
    err.plan, err.failures, err.causes = plan, list(search.failures), tuple(search.causes)
    return err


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
    from natmo.robot.reach import chain_length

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


def _check_arguments(terrain, sampler, time_limit, total_time, seed, options, library) -> int:
    """:func:`plan_sequence`'s argument checks (ConfigError naming the argument); the seed as an int."""
    from natmo.checks import existing_dir, nonneg_int, positive_float, positive_int
    from natmo.world.terrain import Terrain

    if sampler not in SAMPLERS:
        raise ConfigError(f"sampler: unknown sampler {sampler!r}; choose one of {list(SAMPLERS)}")
    if not isinstance(time_limit, int | float) or not math.isfinite(time_limit) or time_limit <= 0:
        raise ConfigError(f"time_limit: must be a positive number of seconds, got {time_limit!r}")
    if total_time is not None:
        positive_float("total_time", total_time)
    if options is not None and options.max_samples is not None:
        positive_int("options.max_samples", options.max_samples)
    if isinstance(library, str | Path):
        existing_dir("library", library)
    if not isinstance(terrain, Terrain):
        raise ConfigError(f"terrain: expected a Terrain (natmo.planner.load_terrain), got {type(terrain).__name__}")
    return nonneg_int("seed", seed)


def _library_provider(robot: Robot, library) -> Callable[[StepContext], NominalPath | None]:
    """The library prior: ``library`` (a PrimitiveLibrary, its folder, or None: the cached shipped one)."""
    from natmo.primitives.library import PrimitiveLibrary, library_for
    from natmo.primitives.provider import library_provider

    if not isinstance(library, PrimitiveLibrary):  # an explicit folder is loaded, never rebuilt
        library = library_for(robot, library)[0]
    return library_provider(library, robot=robot)


def _plan_stats(search: _Search, ok: bool, elapsed: float, time_limit: float) -> PlanStats:
    """The whole Plan's statistics, summed over its steps."""
    steps = search.steps
    return PlanStats(
        success=bool(ok),
        time=elapsed,
        time_limit=float(time_limit),
        steps=len(steps),
        attempted_steps=search.attempts,
        samples=int(sum(s.stats.samples for s in steps)),
        validity_checks=int(sum(s.stats.validity_checks for s in steps)),
        steps_without_primitive=sum(1 for st in steps if st.stats.nominal == "interpolated"),
        missing_primitives=sorted({st.stats.nominal_missing for st in steps} - {""}),
        primitives_used=sorted({st.stats.nominal for st in steps} - {"interpolated"}),
        step_records=search.records,
    )


@dataclass(frozen=True)
class _Held:
    contact: Any
    surface: str
    level: float


def _contact(s: _Search, name: str, surface: str, *, pose=None, q=None):
    """A contact on a terrain surface: a foot with that surface's friction (:func:`with_friction`)."""
    return with_friction(make_contact(s.robot, name, pose, q=q), s.terrain, surface)


def _stance(contacts: dict[str, _Held]) -> Stance:
    return Stance([h.contact for h in contacts.values()])


def _goal_reached(s: _Search, contacts: dict[str, _Held]) -> bool:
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


def _moves(s: _Search, contacts: dict[str, _Held], q: np.ndarray) -> list[tuple[str, Target]]:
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
    if nxt <= goal and nxt <= hands_level - o.min_hand_gap:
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
    return out


def _foot_target(s: _Search, foot: str, rung) -> Target:
    y = s.options.foot_y if foot == "left_foot" else -s.options.foot_y
    return Target(
        surface_name("rung", rung.index), pin.SE3(np.eye(3), rung.top_pose().translation + [0, y, 0]), rung.index
    )


def _hand_target(s: _Search, hand: str, rung, q: np.ndarray) -> Target:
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


def _dfs(s: _Search, contacts: dict[str, _Held], q: np.ndarray, depth: int) -> bool:
    if _goal_reached(s, contacts):
        return True
    if time.perf_counter() > s.deadline or len(s.steps) >= s.options.max_steps:
        s.failures.append("search time or step budget exhausted")
        s.causes.append(Failure("budget", "", math.nan, len(s.steps)))
        return False
    for limb, target in _moves(s, contacts, q):
        n_before = len(s.steps)
        new_contacts, q_end = _try_move(s, contacts, q, limb, target)
        if new_contacts is not None and _dfs(s, new_contacts, q_end, depth + 1):
            return True
        del s.steps[n_before:]
        if time.perf_counter() > s.deadline:
            return False
    return False


def _try_move(s: _Search, contacts, q, limb: str, target: Target):
    """Plan the steps that move ``limb`` to ``target``; (contacts after, final q) or (None, None)."""
    q_cur = q
    cur = dict(contacts)
    previous = cur[limb].surface if limb in cur else None
    if limb in cur:  # remove step: weight off the limb within the current stance
        q_t = _transition_remove(s, cur, q_cur, limb, target)
        if q_t is None:
            return None, None
        change = ContactChange(ChangeKind.REMOVE, limb, None, cur[limb].surface)
        step = _plan_step(s, cur, q_cur, q_t, change, limb, next_target=target.surface)
        if step is None:
            return None, None
        q_cur = step.path[-1]
        cur.pop(limb)
    new = _Held(_contact(s, limb, target.surface, pose=target.pose), target.surface, target.level)
    moving = target.surface if previous is None else (previous, target.surface)
    q_t = _transition_add(s, cur, q_cur, limb, new, moving)
    if q_t is None:
        return None, None
    change = ContactChange(ChangeKind.ADD, limb, target.pose.copy(), target.surface)
    step = _plan_step(s, cur, q_cur, q_t, change, limb, moving_surface=moving)
    if step is None:
        return None, None
    cur[limb] = new
    return cur, step.path[-1]


def _validity(
    s: _Search, contacts: dict[str, _Held], *, balance: Stance, extra: dict | None = None, swing: Swing | None = None
):
    surfaces = {n: h.surface for n, h in contacts.items()}
    surfaces.update(extra or {})
    return StepValidity(
        s.robot,
        s.collision,
        balance,
        surfaces=surfaces,
        min_margin=s.options.min_margin,
        swing=swing,
        max_tilt_deg=MAX_BASE_TILT_DEG[s.terrain.kind],
        bound_scale=s.options.load_safety,
    )


def _rng(s: _Search, *tags: int) -> np.random.Generator:
    return np.random.default_rng([s.rng_seed, len(s.steps), s.attempts, *tags])


def _transition_remove(s: _Search, contacts, q, limb: str, target: Target) -> np.ndarray | None:
    """A configuration in the current stance, balanced without ``limb``.

    First candidate: where the primitive of the coming move starts (the provider's
    ``start_configuration``, when it has one), so that the move begins as its primitive does;
    then the CoM over the remaining feet, over the remaining support, and plain projection.
    """
    robot = s.robot
    stance = _stance(contacts)
    rest = {n: h for n, h in contacts.items() if n != limb}
    if not rest:
        return None
    check = _validity(s, contacts, balance=_stance(rest))
    ladder = s.terrain.kind == "ladder"
    margin = s.options.climb_transition_margin if ladder else s.options.transition_margin
    check.min_margin = max(check.min_margin, margin)
    q_t = _from_hint(s, "start_configuration", rest, q, limb, target.surface, contacts[limb].surface, stance, check)
    if q_t is not None:
        return q_t
    feet = [h.contact.pose.translation for n, h in rest.items() if n in FEET]
    support = [h.contact.pose.translation for h in rest.values()]
    # CoM over the remaining feet first (the robust weight shift), then other compromises.
    targets: list[np.ndarray | None] = []
    if feet:
        targets.append(np.mean(feet, axis=0)[:2])
    targets.append(np.mean(support, axis=0)[:2])
    if feet and len(support) > len(feet):
        targets.append(0.5 * (np.mean(feet, axis=0)[:2] + robot.com(q)[:2]))
    targets.append(None)
    com = CoordinateSet(robot, [CoM("xy")])
    # Regularized toward the nominal posture first, so that a Plan's posture does not drift step
    # after step; the least-norm projections from q only where no regularized one is valid.
    for posture in (nominal_posture(robot), None):
        for tgt in targets:
            try:
                if tgt is None:
                    q_t = project(robot, q, stance, limit_margin=LIMIT_MARGIN, posture=posture).q
                else:
                    q_t = project(
                        robot, q, stance, coordinates=com, targets=tgt, limit_margin=LIMIT_MARGIN, posture=posture
                    ).q
            except ProjectionError:
                continue
            if check.check(q_t).ok:
                return q_t
    s.failures.append(f"step {len(s.steps)}: no configuration balanced without {limb} ({_top(s, check)})")
    return None


def _from_hint(s: _Search, hint: str, held, q, limb: str, target: str, source, stance: Stance, check):
    """The provider's ``hint`` configuration (``start_configuration``: where the coming ``add``
    step's primitive starts; ``end_configuration``: where it sets the limb down) projected onto
    ``stance`` toward its own posture, when it passes ``check``; else None."""
    hint = getattr(s.nominal, hint, None) if Sampler(s.sampler).uses_library else None
    if hint is None:
        return None
    surfaces = {n: h.surface for n, h in held.items()}
    q_hint = hint(StepContext(len(s.steps), ChangeKind.ADD, limb, target, _stance(held), q, q, source, surfaces))
    if q_hint is None:
        return None
    ref = Posture(q_hint[7:], rotation=base_rotation(q_hint))  # the primitive's posture is the reference
    # On flat ground the CoM stays where the walking primitive balances it, over the sole it keeps
    com = [(CoordinateSet(s.robot, [CoM("xy")]), s.robot.com(q_hint)[:2])] if s.terrain.kind == TerrainKind.FLAT else []
    for coords, tgt in [*com, (None, None)]:
        for posture in (ref, None):
            try:
                q_t = project(s.robot, q_hint, stance, coordinates=coords, targets=tgt, limit_margin=LIMIT_MARGIN,
                              posture=posture).q  # fmt: skip
            except ProjectionError:
                continue
            if check.check(q_t).ok:
                return q_t
    return None


def _transition_add(s: _Search, contacts, q, limb: str, new: _Held, moving) -> np.ndarray | None:
    """A configuration in the current stance with ``limb`` at its new contact, balanced on the current stance.

    On a ladder the robot is kept upright: the CoM is first brought as high above the highest
    foot as it is in half sitting (then 5 and 10 cm lower), so that a climb ends standing with its
    base risen by the climbed height; then plain projection and CoM (xy) targets.
    """
    robot = s.robot
    both = Stance([h.contact for h in contacts.values()] + [new.contact])
    check = _validity(s, contacts, balance=_stance(contacts), extra={limb: moving})
    source = moving[0] if isinstance(moving, tuple) else None
    q_t = _from_hint(s, "end_configuration", contacts, q, limb, new.surface, source, both, check)
    if q_t is not None:  # where the step's primitive sets the limb down (walking)
        return q_t
    com = CoordinateSet(robot, [CoM("xy")])
    rng = _rng(s, 1)
    com_xy = robot.com(q)[:2]
    feet = [h.contact.pose.translation for n, h in contacts.items() if n in FEET]
    seeds = [q]
    group = robot.joint_indices(limb.replace("_foot", "_leg").replace("_hand", "_arm"))
    preset = _reach_preset(robot, limb)
    if preset is not None:
        qp = q.copy()
        qp[7 + group] = preset
        seeds.append(qp)
    for _ in range(4):
        qs = seeds[-1].copy()
        qs[7 + group] += rng.normal(0.0, 0.3, len(group))
        qs[7:] = np.clip(qs[7:], robot.lower, robot.upper)
        seeds.append(qs)
    targets: list[tuple[CoordinateSet | None, np.ndarray | None]] = []
    if s.terrain.kind == TerrainKind.LADDER:  # upright first: the base as high above the feet as in half sitting
        top = max(c.pose.translation[2] for c in both.contacts if c.name in FEET)
        stand = robot.posture("half_sitting")[2]  # its soles are at z = 0
        base_z = CoordinateSet(robot, [FramePosition(robot.base_frame, "base", "z")])
        targets += [(base_z, np.array([top + stand - d])) for d in (0.0, 0.03, 0.06)]
        com3 = CoordinateSet(robot, [CoM()])
        targets += [(com3, np.array([*com_xy, top + robot.com(robot.posture())[2] - d])) for d in (0.05, 0.10)]
    targets += [(None, None), (com, com_xy)]
    if feet:
        targets.append((com, np.mean(feet, axis=0)[:2]))
    # Each target regularized toward the nominal posture (the result hardly depends on the seed),
    # on a ladder then toward the current joints with the base upright (the half-sitting arms can
    # put a shin against the rung above); last, the least-norm projections from every seed. (On
    # flat ground the current joints are a weight shift's: a foot set down so lands with the CoM
    # at the old sole's edge, and the walk falls.)
    postures = (nominal_posture(robot),) + ((Posture(q[7:]),) if s.terrain.kind == TerrainKind.LADDER else ())
    regularized = [(posture, q, c, t) for c, t in targets for posture in postures]
    plain = [(None, seed_q, c, t) for seed_q in seeds for c, t in targets]
    for posture, seed_q, coords, tgt in regularized + plain:
        try:
            q_t = project(
                robot,
                seed_q,
                both,
                coordinates=coords,
                targets=tgt,
                max_iter=150,
                limit_margin=LIMIT_MARGIN,
                posture=posture,
            ).q
        except ProjectionError:
            continue
        if check.check(q_t).ok:
            return q_t
    s.failures.append(
        f"step {len(s.steps)}: no transition configuration to put {limb} on {new.surface} ({_top(s, check)})"
    )
    return None


def nominal_posture(robot: Robot) -> Posture:
    """The posture every transition is regularized toward: half sitting with the base upright."""
    return Posture(robot.posture("half_sitting")[7:])


def _reach_preset(robot: Robot, limb: str) -> np.ndarray | None:
    """Joint angles of a limb raised forward (a projection seed for reaching a rung) [rad]."""
    if limb in FEET:  # hip yaw, roll, pitch, knee, ankle pitch, roll
        return np.clip(np.array([0.0, 0.0, -1.3, 1.6, -0.3, 0.0]), *_limits(robot, limb))
    return np.clip(np.array([-1.6, 0.0, 0.0, -0.3, 0.0, 0.0]), *_limits(robot, limb))


def _limits(robot: Robot, limb: str) -> tuple[np.ndarray, np.ndarray]:
    g = robot.joint_indices(limb.replace("_foot", "_leg").replace("_hand", "_arm"))
    return robot.lower[g], robot.upper[g]


def _top(s: _Search, check: StepValidity) -> str:
    """Why a step's or a transition's candidates failed: their most frequent failure
    (:meth:`StepValidity.top`), recorded in ``s.causes`` with the step's index."""
    top = check.top()
    if top is None:
        s.causes.append(Failure("projection", "", math.nan, len(s.steps)))
        return "every projection failed"
    failure, n = top
    s.causes.append(replace(failure, step=len(s.steps)))
    at = f" at {failure.where}" if failure.where else ""
    return f"most often {failure.kind}{at}: {n} of {sum(check.failures.values())} failed checks"


def _most_often(causes: list[Failure]) -> str:
    """``"most often friction at left_foot (9 of 12 failures); "``: the kind most failures had."""
    if not causes:
        return ""
    kinds = Counter(c.kind for c in causes)
    kind = max(kinds, key=lambda k: (kinds[k], -list(kinds).index(k)))
    names = sorted({n for c in causes if c.kind == kind for n in c.where.split(", ") if n})
    at = f" at {', '.join(names)}" if names else ""
    return f"most often {kind}{at} ({kinds[kind]} of {len(causes)} failures); "


def _base_box(contacts: dict[str, _Held], extra: pin.SE3 | None = None) -> tuple[np.ndarray, np.ndarray]:
    pts = [h.contact.pose.translation for h in contacts.values()]
    return base_box(pts if extra is None else [*pts, extra.translation])


def base_box(points) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the base position for a step whose contacts are at ``points`` [m]."""
    pts = np.array(points)
    return pts.min(axis=0) - np.array([0.8, 0.8, 0.2]), pts.max(axis=0) + np.array([0.8, 0.8, 1.2])


def _plan_step(
    s: _Search,
    contacts: dict[str, _Held],
    q_start: np.ndarray,
    q_goal: np.ndarray,
    change: ContactChange,
    limb: str,
    *,
    moving_surface: str | tuple[str, ...] | None = None,
    next_target: str | None = None,
) -> PlanStep | None:
    """Plan the motion of one step in the stance ``contacts``; append it to the plan or record why not
    (``next_target``: a ``remove`` step's coming target, for the provider)."""
    robot = s.robot
    s.attempts += 1
    stance = _stance(contacts)
    extra = {limb: moving_surface} if moving_surface is not None else None
    swing = None
    if change.kind == ChangeKind.ADD and limb in FEET:
        frame = robot.contact_spec(limb).frame
        swing = Swing(limb, robot.frame_placement(q_start, frame).translation, change.pose.translation.copy())
    validity = _validity(s, contacts, balance=stance, extra=extra, swing=swing)
    index = len(s.steps)
    t0 = time.perf_counter()
    if change.kind == ChangeKind.REMOVE:
        source = change.target
    else:
        source = moving_surface[0] if isinstance(moving_surface, tuple) else None
    surfaces = {n: h.surface for n, h in contacts.items()}
    ctx = StepContext(index, change.kind, change.name, change.target, stance, q_start, q_goal, source, surfaces,
                      next_target)  # fmt: skip
    asked = s.nominal is not None and s.sampler != Sampler.INTERPOLATED
    nominal = s.nominal(ctx) if asked else None
    origin = getattr(nominal, "primitive", "primitive") if nominal is not None else "interpolated"
    missing = _missing(s, ctx) if nominal is None and asked else ""
    if nominal is None:
        nominal = _default_nominal(s, stance, q_start, q_goal, limb, change)
    outcome, path, times = solve_step(
        robot, stance, validity, q_start=q_start, q_goal=q_goal, sampler=s.sampler, nominal=nominal,
        rng=_rng(s, 2), time_limit=s.time_limit, base_box=_base_box(contacts, change.pose),
        max_samples=s.options.max_samples, shortcut_attempts=s.options.shortcut_attempts,
        keep_nominal=s.options.keep_nominal,
    )  # fmt: skip
    record = {"step": index, "change": f"{change.kind} {change.name} {change.target}", "sampler": s.sampler}
    record.update(outcome.stats.to_dict())
    record["success"] = outcome.success
    record["nominal"] = origin
    record["nominal_missing"] = missing
    s.records.append(record)
    if path is None:
        if validity.failures:
            why = f"{outcome.reason} ({_top(s, validity)})"
        else:
            why = outcome.reason
            s.causes.append(Failure("path", "", math.nan, index))
        s.failures.append(f"step {index} ({change.kind} {change.name} {change.target}): {why}")
        return None
    stats = replace(
        outcome.stats,
        total_time=time.perf_counter() - t0,
        validity_checks_total=validity.checks,
        nominal=origin,
        nominal_missing=missing,
        limb_travel=limb_travel(robot, path, limb),
    )
    step = PlanStep({n: h.contact.pose.copy() for n, h in contacts.items()}, change, path, times, stats)
    s.steps.append(step)
    if s.progress is not None:
        s.progress(index, step)
    return step


def _missing(s: _Search, ctx: StepContext) -> str:
    """Why the provider gave the step no nominal path: its ``missing(ctx)``, naming the move."""
    why = getattr(s.nominal, "missing", None)
    return (why(ctx) if why is not None else None) or "the provider gave none"


def _default_nominal(s: _Search, stance: Stance, q_start, q_goal, limb: str, change: ContactChange) -> NominalPath:
    """The interpolated stand-in nominal path (a foot moving to a new contact lifted 5 cm + half its rise)."""
    if change.kind != ChangeKind.ADD or limb not in FEET:
        return interpolated_nominal_path(s.robot, stance, q_start, q_goal)
    frame = s.robot.contact_spec(limb).frame
    dz = abs(
        s.robot.frame_placement(q_goal, frame).translation[2] - s.robot.frame_placement(q_start, frame).translation[2]
    )
    return interpolated_nominal_path(s.robot, stance, q_start, q_goal, swing_frame=frame, lift=0.05 + 0.5 * dz)


def limb_travel(robot: Robot, path: np.ndarray, moving: str) -> dict[str, float]:
    """Joint travel [rad] per limb group over a path (sum of ``|dtheta|``), and of the limbs that do not move.

    ``"still_limbs"`` sums the arms and legs other than ``moving``'s (the needless motion the
    prior should reduce); ``"moving_limb"`` names the limb that changes contact.
    """
    d = np.abs(np.diff(path[:, 7:], axis=0)).sum(axis=0)
    out = {}
    for g in ("left_arm", "right_arm", "left_leg", "right_leg", "torso", "head"):
        out[g] = float(d[robot.joint_indices(g)].sum())
    own = moving.replace("_foot", "_leg").replace("_hand", "_arm")
    out["still_limbs"] = float(sum(out[g] for g in ("left_arm", "right_arm", "left_leg", "right_leg") if g != own))
    out["moving_limb"] = moving
    return out
