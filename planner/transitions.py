"""Transition configurations of the contact-sequence search: where a step ends, a configuration that
lies in both stances (:func:`transition_remove`: balanced without the limb to lift;
:func:`transition_add`: the limb at its new contact), projected toward :func:`nominal_posture`;
and the step validity, seeds and failure records the search's steps share.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from natmo.errors import ProjectionError
from natmo.planner.moves import FEET, HANDS, Held, Search, Target, stance_of
from natmo.planner.samplers import Sampler
from natmo.planner.search import STAND_TOLERANCE
from natmo.planner.step_planner import time_parameterize
from natmo.robot.configuration import base_rotation
from natmo.robot.contacts import Stance
from natmo.robot.coordinates import CoM, CoordinateSet, FramePosition
from natmo.robot.holding import in_stance, kept_body, static_torque_sq
from natmo.robot.ik import Posture, project
from natmo.world.prior import StepContext
from natmo.world.types import ChangeKind, Failure
from natmo.world.validity import StepValidity, Swing, max_tilt_deg

if TYPE_CHECKING:
    from natmo.robot.model import Robot

__all__ = [
    "LIMIT_MARGIN",
    "step_validity",
    "search_rng",
    "transition_remove",
    "transition_add",
    "nominal_posture",
    "top_failure",
]


# Transition configurations keep their joints this far inside the limits [rad]: OMPL's
# projections and geodesic motions near a configuration at a limit leave the bounds and fail.
LIMIT_MARGIN = 0.01
# A hand is set on its rung with the body kept only where the base is at most this far below half
# sitting's height above the highest foot [m]: a climb must end standing, risen by its height within
# 5 cm (the validator's test), and a body kept crouched would end it crouched.
KEPT_CROUCH = 0.03
# How long an ``add`` step holds its start, where the provider does not say [s] (a foot's move on
# a ladder lasts ~5 s, a hand's ~2 s at the planner's timing).
HOLD_DURATION = 3.0


def step_validity(
    s: Search, contacts: dict[str, Held], *, balance: Stance, extra: dict | None = None, swing: Swing | None = None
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
        max_tilt_deg=max_tilt_deg(surfaces),
        bound_scale=s.options.load_safety,
        sole_margin=s.options.sole_margin,
    )


def holds(contacts) -> bool:
    """Whether a hand holds (or moves to) a bar in the stance: the robot climbs, leaning on its hands."""
    return any(h in contacts for h in HANDS)


def search_rng(s: Search, *tags: int) -> np.random.Generator:
    return np.random.default_rng([s.rng_seed, len(s.steps), s.attempts, *tags])


def transition_remove(s: Search, contacts, q, limb: str, target: Target) -> list[np.ndarray]:
    """Configurations in the current stance, balanced without ``limb``, best first (empty: none).

    The primitive's: where the primitive of the coming move starts (the provider's
    ``start_configuration``, when it has one), so that the move begins as its primitive does;
    else the CoM over the remaining feet, over the remaining support, and plain projection. Where
    a hand holds (climbing), with the library, the current configuration is a candidate too where
    it is already balanced without ``limb`` (:func:`_no_shift`: no weight shift where none is
    needed), and the two come cheapest first (:func:`_shift_cost`).
    """
    stance = stance_of(contacts)
    rest = {n: h for n, h in contacts.items() if n != limb}
    if not rest:
        return None
    check = step_validity(s, contacts, balance=stance_of(rest))
    check.max_tilt_deg = max_tilt_deg(rest)  # where it ends, the next steps start: their tilt bound
    climbing = holds(contacts)
    margin = s.options.climb_transition_margin if climbing else s.options.transition_margin
    check.min_margin = max(check.min_margin, margin)
    q_t = _from_hint(s, "start_configuration", rest, q, limb, target, contacts[limb].surface, stance, check)
    # the plain weight shifts do not depend on the target: tried once per stance, configuration and limb
    held = sorted((n, h.surface, *np.round(h.contact.pose.translation, 3)) for n, h in contacts.items())
    key = ("plain removal", limb, *held, np.round(q, 6).tobytes())
    known = s.reach.get(key)  # (message, record) of the plain shifts' failure
    if q_t is None and known is None:
        q_t = _remove_plain(s, rest, q, stance, check)
        if q_t is None:
            known = s.reach[key] = (f"no configuration balanced without {limb} ({top_failure(s, check)})", s.causes[-1])
    elif q_t is None:
        s.causes.append(replace(known[1], step=len(s.steps)))  # one record per message, as on a first try
    if q_t is None:
        s.failures.append(f"step {len(s.steps)}: {known[0]}")
        return []
    if not (climbing and Sampler(s.sampler).uses_library and _no_shift(s, q, stance, check)):
        return [q_t]
    hold = _hold_duration(s, rest, q, limb, target, contacts[limb].surface)
    kept, shifted = (_shift_cost(s, q, c, stance, stance_of(rest), hold) for c in (q, q_t))
    return [q, q_t] if kept <= shifted else [q_t, q]


def _hold_duration(s: Search, held, q, limb: str, target: Target, source) -> float:
    """How long the coming ``add`` step holds its start [s]: its primitive's swing (the provider's
    ``swing_path``) as the planner times a path, else :data:`HOLD_DURATION`."""
    fn = getattr(s.nominal, "swing_path", None)
    if fn is None:
        return HOLD_DURATION
    path = fn(_add_context(s, held, q, limb, target, source))
    return HOLD_DURATION if path is None else float(time_parameterize(s.robot, path)[-1])


def _shift_cost(s: Search, q, q_t, stance: Stance, rest: Stance, hold: float) -> float:
    """The estimated ``int tau^T tau dt`` [N^2 m^2 s] of shifting the weight from ``q`` to ``q_t``
    and holding ``q_t`` on ``rest`` while the limb moves: the shift timed as the planner times a
    path (the trapezoid of the two ends' static torques in ``stance``), then the ``add`` step's
    ``hold`` seconds: its start's half of their trapezoid, ``q_t``'s static torque in ``rest`` (where
    the add step ends is the same for every candidate)."""
    robot = s.robot
    shift = float(time_parameterize(robot, np.array([q, q_t]))[-1])
    ends = 0.5 * (static_torque_sq(robot, q, stance) + static_torque_sq(robot, q_t, stance))
    return shift * ends + 0.5 * hold * static_torque_sq(robot, q_t, rest)


def _remove_plain(s: Search, rest, q, stance: Stance, check) -> np.ndarray | None:
    """The CoM over the remaining feet, over the remaining support, and plain projection: the first valid."""
    robot = s.robot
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
    return None


def _add_context(s: Search, held, q, limb: str, target: Target, source) -> StepContext:
    """The coming ``add`` step's context, as the provider is asked about it before it is planned."""
    surfaces = {n: h.surface for n, h in held.items()}
    return StepContext(len(s.steps), ChangeKind.ADD, limb, target.surface, stance_of(held), q, q, source, surfaces,
                       None, target.pose, s.terrain)  # fmt: skip


def _from_hint(s: Search, hint: str, held, q, limb: str, target: Target, source, stance: Stance, check):
    """The provider's ``hint`` configuration (``start_configuration``: where the coming ``add``
    step's primitive starts; ``end_configuration``: where it sets the limb down) projected onto
    ``stance`` toward its own posture, when it passes ``check``; else None. Where no hand holds
    (walking), with the primitive's CoM (xy) held."""
    hint_of = getattr(s.nominal, hint, None) if Sampler(s.sampler).uses_library else None
    if hint_of is None:
        return None
    q_hint = hint_of(_add_context(s, held, q, limb, target, source))
    if q_hint is None:
        return None
    ref = Posture(q_hint[7:], rotation=base_rotation(q_hint))  # the primitive's posture is the reference
    # walking, the CoM stays where the walking primitive balances it, over the sole it keeps
    walking = not holds(held)
    com = [(CoordinateSet(s.robot, [CoM("xy")]), s.robot.com(q_hint)[:2])] if walking else []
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


def _no_shift(s: Search, q, stance: Stance, check) -> bool:
    """Whether the current configuration ``q`` can stay as it is for a ``remove`` step: it lies in
    ``stance`` and passes ``check`` (balanced without the limb, with the transition margin).

    Kept is not always cheaper: seed 0 of ``natmo bench ladder-priors`` kept a configuration that
    held 14.8k N^2 m^2 on one sole and two grasps once the other foot was lifted (75k N^2 m^2 s over
    the 5.4 s move), where the stand-in's weight shift led to 3.7k; :func:`transition_remove` orders
    the two candidates by :func:`_shift_cost`."""
    return in_stance(s.robot, q, stance) and check.check(q).ok


def _kept_hand(s: Search, q, both: Stance, check) -> np.ndarray | None:
    """A hand set on its rung with the body where it is (:func:`~natmo.robot.holding.kept_body`:
    only the moving arm changes, as the climbing primitives' hand moves end), where that is valid
    and the body is upright (its base at most :data:`KEPT_CROUCH` below standing height)."""
    if q[2] < _standing_base_z(s.robot, both) - KEPT_CROUCH:
        return None
    try:
        kept = kept_body(s.robot, q, both, limit_margin=LIMIT_MARGIN)
    except ProjectionError:
        return None
    return kept if check.check(kept).ok else None


def transition_add(s: Search, contacts, q, limb: str, new: Held, moving, *, stand: bool = False) -> np.ndarray | None:
    """A configuration in the current stance with ``limb`` at its new contact, balanced on the current stance.

    Where a hand holds or moves (climbing) the robot is kept upright: the CoM is first brought as
    high above the highest foot as it is in half sitting (then 5 and 10 cm lower), so that a climb
    ends standing with its base risen by the climbed height; then plain projection and CoM (xy)
    targets. A primitive's ``end_configuration`` (where it sets the limb down) comes first; with
    the library, before it, a hand set on its bar with the body kept where it is. With ``stand``
    (the move ends in a goal stance that asks to stand) only a configuration standing on the new
    stance (its base within :data:`~natmo.planner.search.STAND_TOLERANCE` of half sitting's height
    above the highest foot) is taken, upright targets first.
    """
    both = Stance([h.contact for h in contacts.values()] + [new.contact])
    check = step_validity(s, contacts, balance=stance_of(contacts), extra={limb: moving})
    if stand:
        check.min_base_z = _standing_base_z(s.robot, both) - STAND_TOLERANCE
    source = moving[0] if isinstance(moving, tuple) else None
    q_t = None
    if limb in HANDS and Sampler(s.sampler).uses_library:
        q_t = _kept_hand(s, q, both, check)
    if q_t is None:
        target = Target(new.surface, new.contact.pose, new.level)
        q_t = _from_hint(s, "end_configuration", contacts, q, limb, target, source, both, check)
    if q_t is None:  # no primitive's: the plain candidates
        q_t = _add_plain(s, contacts, q, limb, both, check, upright=stand)
    if q_t is None:
        s.failures.append(
            f"step {len(s.steps)}: no transition configuration to put {limb} on {new.surface} ({top_failure(s, check)})"
        )
    return q_t


def _add_plain(s: Search, contacts, q, limb: str, both: Stance, check, *, upright: bool = False) -> np.ndarray | None:
    """The plain candidates of :func:`transition_add`: the first valid."""
    robot = s.robot
    com = CoordinateSet(robot, [CoM("xy")])
    rng = search_rng(s, 1)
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
    climbing = holds(both.names)
    targets = _upright_targets(robot, both, com_xy) if climbing or upright else []
    targets += [(None, None), (com, com_xy)]
    if feet:
        targets.append((com, np.mean(feet, axis=0)[:2]))
    # Each target regularized toward the nominal posture (the result hardly depends on the seed),
    # climbing then toward the current joints with the base upright (the half-sitting arms can
    # put a shin against the rung above); last, the least-norm projections from every seed. (In a
    # walk the current joints are a weight shift's: a foot set down so lands with the CoM at the
    # old sole's edge, and the walk falls.)
    postures = (nominal_posture(robot),) + ((Posture(q[7:]),) if climbing else ())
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
    return None


def _upright_targets(robot: Robot, both: Stance, com_xy) -> list[tuple[CoordinateSet, np.ndarray]]:
    """Climbing, upright first: the base as high above the highest foot as in half sitting (then
    3 and 6 cm lower), then the CoM 5 and 10 cm below its half-sitting height above that foot."""
    top = max(c.pose.translation[2] for c in both.contacts if c.name in FEET)
    base_z = CoordinateSet(robot, [FramePosition(robot.base_frame, "base", "z")])
    com3 = CoordinateSet(robot, [CoM()])
    return [(base_z, np.array([_standing_base_z(robot, both) - d])) for d in (0.0, 0.03, 0.06)] + [
        (com3, np.array([*com_xy, top + robot.com(robot.posture())[2] - d])) for d in (0.05, 0.10)
    ]


def _standing_base_z(robot: Robot, stance: Stance) -> float:
    """The base's height when standing as in half sitting on the stance's highest foot [m]."""
    top = max(c.pose.translation[2] for c in stance.contacts if c.name in FEET)
    return top + robot.posture("half_sitting")[2]  # half sitting's soles are at z = 0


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


def top_failure(s: Search, check: StepValidity) -> str:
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
