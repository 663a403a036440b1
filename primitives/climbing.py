"""Ladder-climbing primitives by instantaneous posture optimization (paper Fig. 8).

On the shipped ladder with even rungs (``load_terrain("ladder", offsets=np.zeros(8))``), the
climbing cycle starts from a 4-contact stance with both soles on rung ``k`` (sole centre on top of
the rung, ``+-foot_width/2`` along y) and both hands grasping rung ``k + hand_offset`` (grasp point
on the rung's axis at ``+-hand_width/2``, grasp frame = world frame pitched by ``grasp_pitch``
about world y, so its y axis lies along the rung). Four primitives, chained in this order, climb
one rung; each moves one limb up one rung while the other three contacts stay:

=====================  ======================================  =====================================
primitive              start (right hand, left hand, rf, lf)    moving contact / anchor contact
=====================  ======================================  =====================================
ladder_left_hand_up    (h, h, k, k)   -> (h, h+1, k, k)          left_hand / left_foot
ladder_right_hand_up   (h, h+1, k, k) -> (h+1, h+1, k, k)        right_hand / right_foot
ladder_left_foot_up    (h+1, h+1, k, k) -> (h+1, h+1, k, k+1)    left_foot / right_foot
ladder_right_foot_up   (h+1, h+1, k, k+1) -> (h+1, h+1, k+1, k+1)  right_foot / left_foot
=====================  ======================================  =====================================

(``h = k + hand_offset``; after the fourth the robot is in the first one's start stance one rung
higher.) A primitive may instead state its move (``ClimbingParams.start`` and ``to``): any start
stance -- feet on rungs or on the ground, a hand free -- and the rung its limb goes to. The
shipped library states one move for each step of a climb as :mod:`natmo.planner.sequence` takes it
(a hand from standing to its first rung, a foot from the ground to rung 0, a limb one rung up;
the right limb leading, the left following; ``configs/primitives/ladder_*.yaml``).

The free limb follows a prescribed collision-avoiding arc (:func:`limb_arc`): a foot first lifts
off, then backs away from the ladder (-x), rises, comes back in over its target and sets down; a
hand backs away, rises and comes back in; its orientation is interpolated (slerp). With the
ladder's terrain given, the step planner's own validity test is a constraint of the optimization
(every via point collision-free, a swinging sole 1 cm clear of its supports; :func:`check_clearance`):
the smallest clearance that passes is kept. Every via point uses the 3-contact stance of the three
holding limbs (the free limb's pose is a coordinate of that mode, prescribed on the rung at the
first and last via points, where the schedule holds all four contacts). The other prescribed
coordinates (``com_y``, body roll and yaw, waist yaw, head, grippers) blend from the start stance's
posture to the end stance's. Optimized per via point, as in the paper: ``L^T L`` over ``(com_x,
com_z, body_pitch, waist_pitch)`` subject to static equilibrium with friction at every contact
(:class:`natmo.robot.Equilibrium` margin >= 0: friction pyramids, grasp wrench bounds, torque
limits). A free hand that is not the moving limb is described by its arm's joints, so it keeps its
posture relative to the body.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from natmo.errors import ConfigError, InfeasibleError, ProjectionError
from natmo.primitives.holds import cheapest_hold, kept_hold
from natmo.primitives.posture import PostureResult, ViaPoint, optimize_postures
from natmo.robot import CoM, CoordinateSet, Equilibrium, Robot, Stance, coordinates_for, make_contact, project
from natmo.robot.coordinates import Joints
from natmo.robot.holding import contact_error
from natmo.robot.roles import resolve_roles, role_joint, side_of
from natmo.world.terrain import with_friction
from natmo.world.types import GROUND, GROUND_LEVEL, surface_name
from natmo.world.validity import CollisionChecker, StepValidity, Swing

__all__ = [
    "collision_checker",
    "ClimbingParams",
    "ClimbingStep",
    "CLIMB_ORDER",
    "DEFAULT_CLIMB_VARS",
    "ladder_stance",
    "climbing_step",
    "check_feasibility",
    "cycle_configurations",
    "move_configurations",
    "check_clearance",
    "move_validity",
    "limb_arc",
    "anchor_for",
]

CLIMB_ORDER = ("left_hand", "right_hand", "left_foot", "right_foot")
DEFAULT_CLIMB_VARS = ("com_x", "com_z", "body_pitch", "waist_pitch")  # joints by role (natmo.robot.roles)
DEFAULT_CLIMB_BOUNDS = {"com_x": (-0.1, 0.1), "com_z": (-0.1, 0.1), "body_pitch": (-0.3, 0.3)}
FEET = ("left_foot", "right_foot")
# Projection seeds of a limb reaching its new contact: the leg's hip pitch/knee lifted, the arm raised forward [rad].
_LIMB_PRESET = {
    "left_foot": ("left_leg", np.array([0.0, 0.0, -1.3, 1.6, -0.3, 0.0])),
    "right_foot": ("right_leg", np.array([0.0, 0.0, -1.3, 1.6, -0.3, 0.0])),
    "left_hand": ("left_arm", np.array([-1.6, 0.0, 0.0, -0.3, 0.0, 0.0])),
    "right_hand": ("right_arm", np.array([-1.6, 0.0, 0.0, -0.3, 0.0, 0.0])),
}
_ANCHOR = {"left_hand": "left_foot", "right_hand": "right_foot", "left_foot": "right_foot", "right_foot": "left_foot"}


@dataclass(frozen=True)
class ClimbingParams:
    """Parameters of a climbing primitive.

    Attributes:
        foot_rung: Rung ``k`` the feet start on (0-based).
        hand_offset: Rungs between the feet and the hands at the cycle's start.
        grasp_pitch: Pitch of the grasp frames about world y [rad].
        hand_width: Distance between the hands along the rung [m].
        foot_width: Distance between the sole centres along the rung [m].
        duration: Duration of the primitive [s].
        via_points: Number of via points.
        hand_clearance: How far a moving hand backs away from the ladder [m].
        foot_clearance: How far a moving foot backs away from the ladder [m].
        lift: Extra height of a moving limb's arc above the straight line [m].
        momentum_vars: Coordinates minimizing ``L^T L`` under static equilibrium.
        torque_vars: Coordinates minimizing the static ``tau^T tau`` first (eq. 10; none by default).
        bounds: Offsets ``(name, low, high)`` from nominal for the optimized coordinates [m, rad].
        regularization: See :func:`~natmo.primitives.posture.optimize_postures`.
        joint_velocity_weight: Weight of the joints' speed beside ``L^T L`` (``optimize_postures``).
        max_change: Largest change of an optimized coordinate between via points [m, rad].
        start: The move's start stance as ``((contact, level), ...)``, level a rung index or
            :data:`GROUND_LEVEL` (-1, feet only: on the ground at the ladder's foot where the robot
            stands in half sitting); a contact left out is free (a hand not yet grasping). None:
            the 4-contact climbing cycle of ``foot_rung`` and ``hand_offset`` (the table above).
        to: The rung the moving limb goes to (with ``start``).
        clearance_tries: Factors on ``hand_clearance``/``foot_clearance`` and ``lift`` tried in
            turn, smallest first, until every via point passes the planner's validity test (rung
            collisions, a swinging sole's clearance; :func:`check_clearance`): the shortest arc.
        hold_torque: A stated move's ends (with the ladder's terrain) are the configurations that
            cost least to hold on the three holding limbs (eq. 10 over the CoM's place,
            :func:`~natmo.robot.holding.lowest_torque_posture`), collision-free and balanced;
            False: the first collision-free projections.
    """

    foot_rung: int = 0
    hand_offset: int = 3
    grasp_pitch: float = float(np.radians(-60.0))
    hand_width: float = 0.50
    foot_width: float = 0.18
    duration: float = 5.0
    via_points: int = 30
    hand_clearance: float = 0.025
    foot_clearance: float = 0.12
    lift: float = 0.03
    momentum_vars: tuple[str, ...] = DEFAULT_CLIMB_VARS
    torque_vars: tuple[str, ...] = ()
    bounds: tuple[tuple[str, float, float], ...] = tuple((k, *v) for k, v in DEFAULT_CLIMB_BOUNDS.items())
    regularization: float = 1e-3
    max_change: float = 0.03
    start: tuple[tuple[str, int], ...] | None = None
    to: int | None = None
    clearance_tries: tuple[float, ...] = (1.0, 1.5, 2.0)
    hold_torque: bool = True
    joint_velocity_weight: float = 0.01

    def __post_init__(self):
        if not isinstance(self.via_points, int) or self.via_points < 3:
            raise ConfigError(f"climbing: via_points must be an integer >= 3, got {self.via_points!r}")
        if not self.duration > 0:
            raise ConfigError(f"climbing: duration must be > 0, got {self.duration!r}")
        if not isinstance(self.hand_offset, int) or self.hand_offset < 1:
            raise ConfigError(f"climbing: hand_offset must be an integer >= 1, got {self.hand_offset!r}")
        if (self.start is None) != (self.to is None):
            raise ConfigError("climbing: start and to go together (a move's start stance and its target rung)")
        if self.start is not None:
            for name, level in self.start:
                if name not in CLIMB_ORDER:
                    raise ConfigError(f"climbing: start: unknown contact {name!r}; known: {list(CLIMB_ORDER)}")
                if (
                    not isinstance(level, int)
                    or level < GROUND_LEVEL
                    or (level == GROUND_LEVEL and name.endswith("hand"))
                ):
                    raise ConfigError(
                        f"climbing: start.{name} must be a rung index >= 0 (feet: or ground), got {level!r}"
                    )
            if not isinstance(self.to, int) or self.to < 0:
                raise ConfigError(f"climbing: to must be a rung index >= 0, got {self.to!r}")


@dataclass
class ClimbingStep:
    """A computed climbing primitive.

    Attributes:
        limb: The moving contact (``left_hand``...).
        result: The posture optimization's result.
        via_points: The schedule.
        start_stance, end_stance: The 4-contact stances before and after.
        anchor_contact: A contact held throughout; ``anchor_pose`` its placement.
        rungs: Contact name -> (start rung, end rung).
    """

    limb: str
    result: PostureResult
    via_points: list[ViaPoint]
    start_stance: Stance
    end_stance: Stance
    anchor_contact: str
    anchor_pose: pin.SE3
    rungs: dict[str, tuple[int | None, int | None]]
    clearance: dict = field(default_factory=dict)

    def phases(self) -> list[dict]:
        """The contact schedule: the start stance, the limb moving on the others, the end stance."""
        t = self.result.times
        start, end = list(self.start_stance.names), list(self.end_stance.names)
        held = [n for n in start if n != self.limb]
        return [
            {"phase": "hold", "t_start": float(t[0]), "t_end": float(t[0]), "contacts": start},
            {"phase": f"move_{self.limb}", "t_start": float(t[0]), "t_end": float(t[-1]), "contacts": held},
            {"phase": "hold", "t_start": float(t[-1]), "t_end": float(t[-1]), "contacts": end},
        ]


def _rungs_for(params: ClimbingParams, stage: int) -> dict[str, int]:
    """Rung of each contact at the start of stage ``stage`` (0..4) of the cycle."""
    k, h = params.foot_rung, params.foot_rung + params.hand_offset
    rung = {"right_hand": h, "left_hand": h, "right_foot": k, "left_foot": k}
    for limb in CLIMB_ORDER[:stage]:
        rung[limb] += 1
    return rung


def ladder_stance(robot: Robot, ladder, rungs: dict[str, int], *, params: ClimbingParams, terrain=None) -> Stance:
    """The stance with each named contact on the given rung of the ladder (feet: or :data:`GROUND_LEVEL`).

    A foot on the ground stands where it is in half sitting at the origin (where the planner
    starts the robot). With ``terrain`` (the ladder's), each foot has its surface's friction
    (:func:`~natmo.world.terrain.with_friction`), else the robot file's.

    Raises:
        ConfigError: A rung number not on the ladder.
    """
    contacts = []
    rot = pin.rpy.rpyToMatrix(0.0, params.grasp_pitch, 0.0)
    for name, i in rungs.items():
        if i == GROUND_LEVEL and name.endswith("foot"):
            contacts.append(_on(make_contact(robot, name, q=robot.posture("half_sitting")), terrain, GROUND))
            continue
        if not 0 <= i < len(ladder.rungs):
            raise ConfigError(f"climbing: {name} on rung {i}, the ladder has rungs 0..{len(ladder.rungs) - 1}")
        rung = ladder.rungs[i]
        sign = -1.0 if name.startswith("right") else 1.0
        if name.endswith("hand"):
            pose = pin.SE3(rot, rung.center + np.array([0.0, sign * params.hand_width / 2, 0.0]))
        else:
            pose = pin.SE3(np.eye(3), rung.center + np.array([0.0, sign * params.foot_width / 2, rung.radius]))
        contacts.append(_on(make_contact(robot, name, pose), terrain, surface_name("rung", i)))
    return Stance(contacts)


def _on(contact, terrain, surface: str):
    return contact if terrain is None else with_friction(contact, terrain, surface)


def anchor_for(limb: str, moving: Stance) -> str:
    """The contact a move of ``limb`` is anchored to: the pair's other foot for a foot, the same side's
    foot for a hand (when held, else the first contact of ``moving``, the stance without the limb)."""
    return _ANCHOR[limb] if _ANCHOR[limb] in moving else moving.contacts[0].name


def _initial_guess(robot: Robot, stance: Stance, back: float = 0.05) -> np.ndarray:
    """Half sitting moved under the stance's feet (``back`` [m] behind them when they are up on
    rungs), the arms of grasping hands raised forward."""
    q = robot.posture("half_sitting")
    ref = np.mean([robot.frame_placement(q, robot.contact_spec(f).frame).translation for f in FEET], axis=0)
    feet = [stance[f].pose.translation for f in FEET if f in stance]
    if feet:
        shift = np.mean(feet, axis=0) - ref
        q[:3] += shift - np.array([back, 0.0, 0.0]) * (shift[2] > 0.05)
    for hand in ("right_hand", "left_hand"):
        if hand in stance:
            q[7 + robot.joint_index(role_joint(robot, f"{side_of(hand)}_shoulder_pitch"))] = np.radians(-80.0)
    return q


def _balanced(robot: Robot, q: np.ndarray, stance: Stance, what, com_back: float | None = None) -> np.ndarray:
    """Projection onto the stance (with the CoM ``com_back`` [m] behind the feet, when given), balanced."""
    try:
        if com_back is None:
            q = project(robot, q, stance, max_iter=200).q
        else:
            feet = np.mean([stance[f].pose.translation for f in FEET if f in stance], axis=0)
            target = np.array([feet[0] - com_back, feet[1]])
            q = project(robot, q, stance, coordinates=CoordinateSet(robot, [CoM("xy")]), targets=target, max_iter=200).q
    except ProjectionError as exc:
        raise InfeasibleError(f"climbing: the stance {what} is out of reach: {exc}") from exc
    m = Equilibrium(robot, stance).check(q)
    if m.margin < 0:
        raise InfeasibleError(f"climbing: the stance {what} is not balanced (margin {m.margin:.3g}, {m.limiting})")
    return q


def cycle_configurations(
    robot: Robot, ladder, *, params: ClimbingParams, terrain=None
) -> list[tuple[Stance, np.ndarray]]:
    """The five 4-contact stances of a climbing cycle and a configuration on each (by projection;
    with ``terrain``, the feet have its friction).

    Raises:
        InfeasibleError: A stance out of reach or not in static equilibrium (margin < 0).
    """
    out = []
    q = None
    for stage in range(5):
        rungs = _rungs_for(params, stage)
        st = ladder_stance(robot, ladder, rungs, params=params, terrain=terrain)
        q = _balanced(robot, _initial_guess(robot, st) if q is None else q, st, rungs)
        out.append((st, q.copy()))
    return out


def move_configurations(robot: Robot, ladder, *, limb: str, params: ClimbingParams, terrain=None):
    """Start and end stances of a stated move (``params.start``, ``params.to``) and a configuration on each.

    With ``terrain``, each configuration must also be free of collisions with the ladder (the start
    is projected with the CoM over the feet, then 5 and 10 cm behind them, from half sitting and
    from a knee lifted for each foot up on a rung, until one is).

    Returns:
        ``(start_stance, q_start, end_stance, q_end, rungs)`` with ``rungs`` mapping each contact
        to its (start, end) level (None where free).

    Raises:
        ConfigError: The moving limb is not free or on a lower level than ``to``.
        InfeasibleError: A stance out of reach or not in static equilibrium.
    """
    start = dict(params.start)
    if limb in start and start[limb] >= params.to:
        raise ConfigError(f"climbing: {limb} starts on level {start[limb]}, not below its target rung {params.to}")
    end = {**start, limb: params.to}
    st0 = ladder_stance(robot, ladder, start, params=params, terrain=terrain)
    st1 = ladder_stance(robot, ladder, end, params=params, terrain=terrain)
    rungs = {n: (start.get(n), end.get(n)) for n in CLIMB_ORDER}
    free = _collision_free(robot, terrain, st0, rungs)
    preset = _LIMB_PRESET[limb]
    idx = robot.joint_indices(preset[0])
    first = None
    guesses = [_initial_guess(robot, st0)]
    for foot in FEET:  # the same with one knee lifted (another IK branch of a leg up on a rung)
        if start.get(foot, GROUND_LEVEL) > GROUND_LEVEL:
            g = guesses[0].copy()
            leg = robot.joint_indices(_LIMB_PRESET[foot][0])
            g[7 + leg] = np.clip(_LIMB_PRESET[foot][1], robot.lower[leg], robot.upper[leg])
            guesses.append(g)
    for guess, back in [(g, b) for g in guesses for b in (None, 0.0, 0.05, 0.10)]:
        try:
            q0 = _balanced(robot, guess, st0, start, back)
        except InfeasibleError:
            if back is None and guess is guesses[0]:
                raise
            continue
        seed = q0.copy()
        seed[7 + idx] = np.clip(preset[1], robot.lower[idx], robot.upper[idx])
        for s in (q0, seed):
            q = q1 = _balanced(robot, s, st1, end)
            first = first or (q0, q1)
            if free(q0) and free(q1):
                if params.hold_torque and terrain is not None:
                    moving = st0.without(limb) if limb in st0 else st0
                    q0 = cheapest_hold(robot, q0, st0, moving, free, foot=limb in FEET, reach=st1)
                    q1 = kept_hold(robot, q0, st1, moving, free) if limb.endswith("hand") else None
                    if q1 is None:  # a foot's move, or a hand's that cannot end with the body where it started
                        q1 = cheapest_hold(robot, q, st1, moving, free, foot=limb in FEET)
                return st0, q0, st1, q1, rungs
    return st0, *first[:1], st1, first[1], rungs  # none collision-free: check_clearance will say so


def _collision_free(robot: Robot, terrain, stance: Stance, rungs):
    """A test of collisions with the terrain (the contacts' geoms against their own surfaces excepted)."""
    if terrain is None:
        return lambda q: True
    surfaces = {
        n: tuple(surface_name(v) for v in lv if v is not None)
        for n, lv in rungs.items()
        if any(v is not None for v in lv)
    }
    validity = StepValidity(robot, collision_checker(robot, terrain), stance, surfaces=surfaces, min_margin=-np.inf)
    return lambda q: validity.check(q).ok


def collision_checker(robot: Robot, terrain):
    """The robot's :class:`~natmo.world.validity.CollisionChecker` against a terrain, built once per
    (robot model, terrain fingerprint) and shared: the :data:`CHECKERS_KEPT` last used are kept."""
    key = (robot.model_hash, terrain.fingerprint)
    checker = _checkers.pop(key) if key in _checkers else CollisionChecker(robot, terrain)
    _checkers[key] = checker  # the most recently used last
    while len(_checkers) > CHECKERS_KEPT:
        _checkers.popitem(last=False)
    return checker


def limb_arc(
    p0: np.ndarray, p1: np.ndarray, s: float, *, clearance: float, lift: float, liftoff: bool = True
) -> np.ndarray:
    """Point of the free limb's path at phase ``s`` in [0, 1].

    With ``liftoff`` (feet): up, back from the ladder, over, in, down, one after the other where a
    toe could catch a rung. The limb first rises ``lift`` off its support (``s`` in [0, 0.2]: a
    sole leaves its rung or the ground without dragging), backs ``clearance`` away in -x during
    [0.15, 0.35], moves between its two ends during [0.25, 0.6] (``lift`` above the straight
    line), comes back in ``lift`` above its goal during [0.6, 0.8] and sets down by ``lift`` during
    [0.8, 1] (the toe passes over the goal rung ``lift`` above it, not while it is still rising:
    the planner keeps a swinging sole :attr:`~natmo.world.validity.Swing.rung_clearance` from the
    rungs).
    Without (hands): back during [0, 0.25], between the ends during [0.15, 0.85] with a
    ``lift * sin^2`` bump on z, in during [0.75, 1]. Every part is a quintic with zero velocity and
    acceleration at its ends.
    """

    def quintic(u):
        u = np.clip(u, 0.0, 1.0)
        return u**3 * (10 - 15 * u + 6 * u**2)

    if not liftoff:
        back = quintic(s / 0.25) - quintic((s - 0.75) / 0.25)
        move = quintic((s - 0.15) / 0.7)
        return p0 + (p1 - p0) * move + np.array([-clearance * back, 0.0, lift * np.sin(np.pi * s) ** 2])
    up = quintic(s / 0.2) - quintic((s - 0.8) / 0.2)
    back = quintic((s - 0.15) / 0.2) - quintic((s - 0.6) / 0.2)
    move = quintic((s - 0.25) / 0.35)
    return p0 + (p1 - p0) * move + np.array([-clearance * back, 0.0, lift * up])


def climbing_step(
    robot: Robot, ladder, *, limb: str, params: ClimbingParams | None = None, terrain=None
) -> ClimbingStep:
    """Compute the climbing primitive that moves ``limb`` up one rung (or onto its first rung).

    The move is the climbing cycle's stage of ``limb`` (:data:`CLIMB_ORDER`), or the stated move
    ``params.start`` -> ``params.to``. With ``terrain`` (the ladder's :class:`Terrain`), the free
    limb's arc is a constraint: the clearance factors ``params.clearance_tries`` are tried in turn
    and the first whose every via point passes :func:`check_clearance` is kept (else the one with
    the fewest failing via points; ``ClimbingStep.clearance`` records which and how many failed).

    Args:
        robot: The robot.
        ladder: A :class:`natmo.world.terrain.Ladder` (even rungs for the library).
        limb: One of :data:`CLIMB_ORDER`.
        params: Parameters (default :class:`ClimbingParams`).
        terrain: The terrain of ``ladder``, for the clearance constraint (None: not checked).

    Raises:
        ConfigError: Unknown limb, bad parameters, an unknown coordinate name.
        InfeasibleError: The start or end stance out of reach or unbalanced.
    """
    params = params or ClimbingParams()
    if limb not in CLIMB_ORDER:
        raise ConfigError(f"climbing: limb must be one of {list(CLIMB_ORDER)}, got {limb!r}")
    if params.start is None:
        stage = CLIMB_ORDER.index(limb)
        cycle = cycle_configurations(robot, ladder, params=params, terrain=terrain)
        (st0, q0), (st1, q1) = cycle[stage], cycle[stage + 1]
        r0, r1 = _rungs_for(params, stage), _rungs_for(params, stage + 1)
        rungs = {n: (r0[n], r1[n]) for n in r0}
    else:
        st0, q0, st1, q1, rungs = move_configurations(robot, ladder, limb=limb, params=params, terrain=terrain)
    moving = st0.without(limb) if limb in st0 else st0
    anchor = anchor_for(limb, moving)
    best, best_score = None, None
    for factor in params.clearance_tries if terrain is not None else (1.0,):
        admissible = None
        if terrain is not None:
            admissible = move_validity(robot, terrain, moving, limb, rungs[limb], q0, q1)
        vps, res = _optimize_move(robot, params, limb, moving, q0, q1, st1, factor, admissible, limb not in st0)
        failing = check_clearance(robot, terrain, moving, limb, res.q, rungs[limb]) if terrain is not None else []
        step = ClimbingStep(limb, res, vps, st0, st1, anchor, moving[anchor].pose.copy(), rungs)
        step.clearance = {"factor": factor, "failing_via_points": len(failing), "first_failure": failing[:1]}
        score = (not res.success, len(failing))
        if best is None or score < best_score:
            best, best_score = step, score
        if score == (False, 0):
            break
    return best


def _optimize_move(
    robot, params: ClimbingParams, limb: str, moving: Stance, q0, q1, st1: Stance, factor, admissible, free_start=False
):
    """Via points of the free limb's arc (clearances scaled by ``factor``) and their posture optimization."""
    cs = _move_coordinates(robot, moving, limb)
    eta0, eta1 = cs.value(q0), cs.value(q1)
    short = {"left_hand": "lh", "right_hand": "rh", "left_foot": "lf", "right_foot": "rf"}[limb]
    pos_idx = cs.indices([f"{short}_x", f"{short}_y", f"{short}_z"])
    rot_idx = cs.indices([f"{short}_roll", f"{short}_pitch", f"{short}_yaw"])
    m0, m1 = robot.frame_placement(q0, robot.contact_spec(limb).frame), st1[limb].pose
    clearance = factor * (params.hand_clearance if limb.endswith("hand") else params.foot_clearance)
    if free_start:
        clearance = 0.0  # a hand reaching its first rung comes from below: no need to back away
    lift = factor * params.lift
    times = np.linspace(0.0, params.duration, params.via_points)
    vps = []
    for t in times:
        s = t / params.duration
        w = s**3 * (10 - 15 * s + 6 * s**2)
        eta = eta0 + (eta1 - eta0) * w
        eta[pos_idx] = limb_arc(m0.translation, m1.translation, s, clearance=clearance, lift=lift, liftoff=limb in FEET)
        rot = pin.exp3(pin.log3(m0.rotation.T @ m1.rotation) * w)
        eta[rot_idx] = pin.rpy.matrixToRpy(m0.rotation @ rot)
        vps.append(ViaPoint(float(t), moving, cs, eta, f"move_{limb}"))
    res = optimize_postures(
        robot,
        vps,
        q_init=q0,
        momentum_vars=resolve_roles(robot, params.momentum_vars),
        torque_vars=resolve_roles(robot, params.torque_vars),
        bounds={resolve_roles(robot, [n])[0]: (lo, hi) for n, lo, hi in params.bounds},
        equilibrium=True,
        regularization=params.regularization,
        max_change=params.max_change,
        admissible=admissible,
        joint_velocity_weight=params.joint_velocity_weight,
    )
    return vps, res


def _move_coordinates(robot: Robot, moving: Stance, limb: str) -> CoordinateSet:
    """The mode's coordinates (:func:`~natmo.robot.coordinates_for`, free hands by their pose), except
    that a free hand that is not the moving limb is described by its arm's joints: it keeps its
    posture relative to the body instead of its place in the world."""
    items, done = [], set()
    for item in coordinates_for(robot, moving, arms="pose").items:
        frame = getattr(item, "frame", None)
        hand = next((h for h in ("left_hand", "right_hand") if robot.contact_spec(h).frame == frame), None)
        if hand is not None and hand != limb and hand not in moving:
            if hand not in done:
                items.append(Joints(f"{hand.split('_')[0]}_arm"))
                done.add(hand)
            continue
        items.append(item)
    return CoordinateSet(robot, items)


def check_clearance(
    robot: Robot, terrain, moving: Stance, limb: str, path, levels: tuple[int | None, int]
) -> list[tuple[int, str]]:
    """Via points of a move that the step planner's validity test refuses, with the reason.

    The test is the planner's own (:class:`natmo.world.validity.StepValidity` on ``terrain``):
    collisions with the rungs, rails and ground (the moving limb's geoms included, except near its
    two contacts), a swinging sole's clearance above its lower end away from its two ends
    (:class:`~natmo.world.validity.Swing`), joint limits. Balance is checked separately
    (:func:`check_feasibility`). ``levels`` are the limb's start and end levels (start None: free;
    :data:`GROUND_LEVEL`: the ground); the path's first and last points are the swing's ends.
    """
    validity = move_validity(robot, terrain, moving, limb, levels, path[0], path[-1])
    out = []
    for k, q in enumerate(path):
        r = validity.check(q)
        if not r.ok:
            out.append((k, r.reason))
    return out


def move_validity(robot: Robot, terrain, moving: Stance, limb: str, levels, q0, q1):
    """The step planner's validity test of a move, without balance (see :func:`check_clearance`)."""
    frame = robot.contact_spec(limb).frame
    swing = None
    if limb in FEET:
        swing = Swing(limb, robot.frame_placement(q0, frame).translation, robot.frame_placement(q1, frame).translation)
    surfaces = {n: terrain.surface_at(moving[n].pose.translation) for n in moving.names}
    names = tuple(surface_name(v) for v in levels if v is not None)
    surfaces[limb] = names if len(names) > 1 else names[0]
    return StepValidity(
        robot, collision_checker(robot, terrain), moving, surfaces=surfaces, min_margin=-np.inf, swing=swing
    )


CHECKERS_KEPT = 8  # collision checkers kept by collision_checker (a library build uses one or two ladders)
_checkers: OrderedDict[tuple[str, str], CollisionChecker] = OrderedDict()


def check_feasibility(robot: Robot, step: ClimbingStep) -> dict[str, float]:
    """Feasibility figures of a climbing primitive at every via point.

    Returns:
        ``min_margin`` (static-equilibrium margin under the 3-contact stance; >= 0 is balanced),
        ``end_margin`` (the first and last via points under the 4-contact stances), ``max_contact_error``
        (largest SE(3) error of the held contacts [m, rad]), ``max_limit_violation`` (largest joint
        excursion beyond its range [rad]; 0 when within), ``max_joint_step`` (largest change of a
        joint angle between consecutive via points [rad]) and ``max_velocity_ratio`` (largest
        finite-difference joint speed over its velocity limit; <= 1 within the limits).
    """
    q = step.result.q
    moving = step.via_points[0].stance
    eq = Equilibrium(robot, moving)
    margins = [eq.check(qk).margin for qk in q]
    err = max(contact_error(robot, qk, moving) for qk in q)
    lim = max(float(np.max(np.maximum(robot.lower - qk[7:], qk[7:] - robot.upper))) for qk in q)
    end = min(
        Equilibrium(robot, st).check(qk).margin for st, qk in ((step.start_stance, q[0]), (step.end_stance, q[-1]))
    )
    err = max(err, contact_error(robot, q[0], step.start_stance), contact_error(robot, q[-1], step.end_stance))
    dq = np.abs(np.diff(q[:, 7:], axis=0)) if len(q) > 1 else np.zeros((1, robot.n_joints))
    dt = np.diff(step.result.times)[:, None] if len(q) > 1 else np.ones((1, 1))
    return {
        "max_joint_step": float(dq.max()),
        "max_velocity_ratio": float(np.max(dq / dt / robot.velocity_limit)),
        "min_margin": float(min(margins)),
        "end_margin": float(end),
        "max_contact_error": err,
        "max_limit_violation": max(lim, 0.0),
    }
