"""Contact-sequence planning: a search over stances with per-step OMPL motion planning.

After Hauser et al. and Bretl: the planner chooses the next contact change, finds a *transition
configuration* that lies in both stances (projection with a CoM target over the new support,
then validity), plans the step's motion on the current stance's constrained space, and moves on.

A *move* relocates one limb: a ``remove`` step (shift the weight within the current stance to a
configuration balanced without that limb) followed by an ``add`` step (bring the free limb to its
new contact). Free hands (at the start) are added directly. Which move comes next is the
best-first search's choice (:mod:`natmo.planner.search`) among the contact candidates that the
terrain's surfaces offer (:mod:`natmo.planner.candidates`), on any terrain: ladders, stairs,
stepping stones, flat ground with a goal pose and obstacles, surfaces written by hand.

Here: :func:`plan_sequence` (the whole planning), :func:`try_move` (a move's steps) and the
planning of one step; the search's options and state are in :mod:`natmo.planner.moves`, its
transition configurations in :mod:`natmo.planner.transitions`.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.checks import existing_dir, nonneg_int, positive_float, positive_int
from natmo.errors import ConfigError, InfeasibleError
from natmo.planner.moves import FEET, HANDS, Held, PlannerOptions, Search, Target, contact_on, stance_of
from natmo.planner.samplers import SAMPLERS, NominalPath, Sampler, interpolated_nominal_path
from natmo.planner.search import best_first, check_terrain, geometric_goal
from natmo.planner.step_planner import solve_step
from natmo.planner.transitions import (
    LIMIT_MARGIN,
    nominal_posture,
    search_rng,
    step_validity,
    top_failure,
    transition_add,
    transition_remove,
)
from natmo.primitives.library import PrimitiveLibrary, library_for
from natmo.primitives.provider import covers, library_provider, move_signatures
from natmo.primitives.spec import builtin_specs, load_spec
from natmo.robot.contacts import Stance
from natmo.robot.model import Robot
from natmo.world.plan import ContactChange, Plan, PlanStats, PlanStep
from natmo.world.prior import StepContext
from natmo.world.terrain import Terrain
from natmo.world.types import ChangeKind, Failure
from natmo.world.validity import CollisionChecker, Swing

if TYPE_CHECKING:
    from collections.abc import Callable

__all__ = [
    "Target",
    "StepContext",
    "PlannerOptions",
    "plan_sequence",
    "check_terrain",
    "try_move",
    "limb_travel",
    "base_box",
    "nominal_posture",
    "LIMIT_MARGIN",
    "FEET",
    "HANDS",
]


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
        InfeasibleError: A goal that no sequence reaches (refused before the search,
            :func:`~natmo.planner.search.check_terrain`: no foothold way, beyond the step budget, no
            handhold; ``err.causes``), or no contact sequence found within the search's budget;
            the message names the step and the reason, ``err.causes`` holds one
            :class:`~natmo.world.types.Failure` per failed step or transition, and ``err.plan`` the
            partial Plan of the stance the search got nearest the goal from.
    """
    seed = _check_arguments(terrain, sampler, time_limit, total_time, seed, options, library)
    robot = robot if isinstance(robot, Robot) else Robot.load("hrp2" if robot is None else robot)
    options = PlannerOptions() if options is None else options
    guide = check_terrain(robot, terrain, options)
    if nominal is None and Sampler(sampler).uses_library:
        nominal = _library_provider(robot, library)
    total = 50.0 * time_limit if total_time is None else float(total_time)
    t0 = time.perf_counter()
    search = Search(robot, terrain, sampler, float(time_limit), int(seed), options, nominal, progress,
                    CollisionChecker(robot, terrain), t0 + total, guide, _coverage(library))  # fmt: skip
    q0 = robot.posture("half_sitting")
    ok, node = best_first(search, _start_stance(search, q0), q0, try_move)
    search.steps[:] = node.plan_steps()
    stats = _plan_stats(search, ok, time.perf_counter() - t0, time_limit)
    plan = Plan(robot.model_hash, terrain.to_dict(), list(search.steps), sampler, int(seed), stats, robot.config.name)
    if not ok:
        raise _no_sequence(search, plan)
    return plan


def _start_stance(s: Search, q0: np.ndarray) -> dict[str, Held]:
    """Both soles where half sitting puts them, on the surface under them."""
    contacts = {}
    for n in FEET:
        pose = s.robot.frame_placement(q0, s.robot.contact_spec(n).frame)
        surface = s.terrain.surface_at(pose.translation)
        contacts[n] = Held(contact_on(s, n, surface, q=q0), surface, float(pose.translation[2]))
    return contacts


def _no_sequence(search: Search, plan: Plan) -> InfeasibleError:
    """The search's failure: its most frequent cause and its last failure, with the partial plan
    (``err.plan``), every failure's message (``err.failures``) and record (``err.causes``)."""
    why = search.failures[-1] if search.failures else "no candidate move"
    err = InfeasibleError(
        f"no contact sequence found on {search.terrain.kind} terrain with sampler {search.sampler!r} "
        f"after {search.attempts} attempted steps; {_most_often(search.causes)}last failure: {why}; "
        f"the partial plan has {len(plan.steps)} steps"
    )
    err.plan, err.failures, err.causes = plan, list(search.failures), tuple(search.causes)
    return err


def _check_arguments(terrain, sampler, time_limit, total_time, seed, options, library) -> int:
    """:func:`plan_sequence`'s argument checks (ConfigError naming the argument); the seed as an int."""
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


def _coverage(library) -> Callable[[StepContext], bool]:
    """Whether the library serves a move: ``library``'s primitives (a PrimitiveLibrary), else the
    shipped specs' (every sampler's search prefers the moves the library optimizes alike)."""
    if isinstance(library, PrimitiveLibrary):
        specs = [library.get(n) for n in library.names()]
    else:
        specs = [load_spec(p) for p in builtin_specs()]
    moves = move_signatures(specs)
    return lambda ctx: covers(moves, ctx)


def _library_provider(robot: Robot, library) -> Callable[[StepContext], NominalPath | None]:
    """The library prior: ``library`` (a PrimitiveLibrary, its folder, or None: the cached shipped one)."""
    if not isinstance(library, PrimitiveLibrary):  # an explicit folder is loaded, never rebuilt
        library = library_for(robot, library)[0]
    return library_provider(library, robot=robot)


def _plan_stats(search: Search, ok: bool, elapsed: float, time_limit: float) -> PlanStats:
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


def try_move(s: Search, contacts, q, limb: str, target: Target):
    """Plan the steps that move ``limb`` to ``target``; (contacts after, final q) or (None, None)."""
    q_cur = q
    cur = dict(contacts)
    previous = cur[limb].surface if limb in cur else None
    if limb not in cur:  # a free hand: added directly
        return _try_add(s, cur, q_cur, limb, target, previous)
    # remove step: weight off the limb within the current stance; the next transition where the
    # add step after it cannot be planned
    n_before = len(s.steps)
    for q_t in transition_remove(s, cur, q_cur, limb, target):
        change = ContactChange(ChangeKind.REMOVE, limb, None, cur[limb].surface)
        step = _plan_step(s, cur, q_cur, q_t, change, limb, next_target=target.surface, next_pose=target.pose)
        if step is None:
            continue
        rest = {n: h for n, h in cur.items() if n != limb}
        after, q_end = _try_add(s, rest, step.path[-1], limb, target, previous)
        if after is not None:
            return after, q_end
        del s.steps[n_before:]
    return None, None


def _ends_goal(s: Search, after: dict[str, Held]) -> bool:
    """Whether a move into the stance ``after`` ends the plan where the goal asks it to stand."""
    return s.terrain.goal.stand and all(f in after for f in FEET) and geometric_goal(s, after)


def _try_add(s: Search, cur, q_cur, limb: str, target: Target, previous):
    """Plan the ``add`` step that sets ``limb`` on ``target``; (contacts after, final q) or (None, None)."""
    new = Held(contact_on(s, limb, target.surface, pose=target.pose), target.surface, target.level)
    moving = target.surface if previous is None else (previous, target.surface)
    after = dict(cur)
    after[limb] = new
    # a move into a goal stance ends standing where the goal asks it (else the goal is not reached)
    q_t = transition_add(s, cur, q_cur, limb, new, moving, stand=_ends_goal(s, after))
    if q_t is None:
        return None, None
    change = ContactChange(ChangeKind.ADD, limb, target.pose.copy(), target.surface)
    step = _plan_step(s, cur, q_cur, q_t, change, limb, moving_surface=moving)
    if step is None:
        return None, None
    return after, step.path[-1]


def _most_often(causes: list[Failure]) -> str:
    """``"most often friction at left_foot (9 of 12 failures); "``: the kind most failures had."""
    if not causes:
        return ""
    kinds = Counter(c.kind for c in causes)
    kind = max(kinds, key=lambda k: (kinds[k], -list(kinds).index(k)))
    names = sorted({n for c in causes if c.kind == kind for n in c.where.split(", ") if n})
    at = f" at {', '.join(names)}" if names else ""
    return f"most often {kind}{at} ({kinds[kind]} of {len(causes)} failures); "


def _base_box(contacts: dict[str, Held], extra: pin.SE3 | None = None) -> tuple[np.ndarray, np.ndarray]:
    pts = [h.contact.pose.translation for h in contacts.values()]
    return base_box(pts if extra is None else [*pts, extra.translation])


def base_box(points) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the base position for a step whose contacts are at ``points`` [m]."""
    pts = np.array(points)
    return pts.min(axis=0) - np.array([0.8, 0.8, 0.2]), pts.max(axis=0) + np.array([0.8, 0.8, 1.2])


def _plan_step(
    s: Search,
    contacts: dict[str, Held],
    q_start: np.ndarray,
    q_goal: np.ndarray,
    change: ContactChange,
    limb: str,
    *,
    moving_surface: str | tuple[str, ...] | None = None,
    next_target: str | None = None,
    next_pose: pin.SE3 | None = None,
) -> PlanStep | None:
    """Plan the motion of one step in the stance ``contacts``; append it to the plan or record why not
    (``next_target``: a ``remove`` step's coming target, for the provider)."""
    robot = s.robot
    s.attempts += 1
    stance = stance_of(contacts)
    extra = {limb: moving_surface} if moving_surface is not None else None
    swing = None
    if change.kind == ChangeKind.ADD and limb in FEET:
        frame = robot.contact_spec(limb).frame
        swing = Swing(limb, robot.frame_placement(q_start, frame).translation, change.pose.translation.copy())
    validity = step_validity(s, contacts, balance=stance, extra=extra, swing=swing)
    index = len(s.steps)
    t0 = time.perf_counter()
    if change.kind == ChangeKind.REMOVE:
        source = change.target
    else:
        source = moving_surface[0] if isinstance(moving_surface, tuple) else None
    surfaces = {n: h.surface for n, h in contacts.items()}
    pose = change.pose if change.kind == ChangeKind.ADD else next_pose
    ctx = StepContext(index, change.kind, change.name, change.target, stance, q_start, q_goal, source, surfaces,
                      next_target, pose, s.terrain)  # fmt: skip
    asked = s.nominal is not None and s.sampler != Sampler.INTERPOLATED
    nominal = s.nominal(ctx) if asked else None
    origin = getattr(nominal, "primitive", "primitive") if nominal is not None else "interpolated"
    missing = _missing(s, ctx) if nominal is None and asked else ""
    if nominal is None:
        nominal = _default_nominal(s, stance, q_start, q_goal, limb, change)
    outcome, path, times = solve_step(
        robot, stance, validity, q_start=q_start, q_goal=q_goal, sampler=s.sampler, nominal=nominal,
        rng=search_rng(s, 2), time_limit=s.time_limit, base_box=_base_box(contacts, change.pose),
        max_samples=s.options.max_samples, shortcut_attempts=s.options.shortcut_attempts,
        keep_nominal=s.options.keep_nominal, repair=s.options.repair,
    )  # fmt: skip
    record = {"step": index, "change": f"{change.kind} {change.name} {change.target}", "sampler": s.sampler}
    record.update(outcome.stats.to_dict())
    record["success"] = outcome.success
    record["nominal"] = origin
    record["nominal_missing"] = missing
    s.records.append(record)
    if path is None:
        if validity.failures:
            why = f"{outcome.reason} ({top_failure(s, validity)})"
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


def _missing(s: Search, ctx: StepContext) -> str:
    """Why the provider gave the step no nominal path: its ``missing(ctx)``, naming the move."""
    why = getattr(s.nominal, "missing", None)
    return (why(ctx) if why is not None else None) or "the provider gave none"


def _default_nominal(s: Search, stance: Stance, q_start, q_goal, limb: str, change: ContactChange) -> NominalPath:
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
