"""Ladder-climbing primitives by instantaneous posture optimization (paper Fig. 8).

On the shipped ladder with even rungs (``load_terrain("ladder", offsets=np.zeros(6))``), the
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
higher.) The free limb follows a prescribed collision-avoiding arc: it backs away from the ladder
(-x), rises, and comes back in (:func:`limb_arc`); its orientation is interpolated (slerp).
Every via point uses the 3-contact stance of the three holding limbs (the free limb's pose is a
coordinate of that mode, prescribed on the rung at the first and last via points, where the
schedule holds all four contacts). The other prescribed coordinates (``com_y``, body roll and yaw,
waist yaw, head, grippers) blend from the start stance's posture to the end stance's. Optimized per
via point, as in the paper: ``L^T L`` over ``(com_x, com_z, body_pitch, CHEST_JOINT1)`` subject to
static equilibrium with friction at every contact (:class:`natmo.robot.Equilibrium` margin >= 0:
friction pyramids, grasp wrench bounds, torque limits).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from natmo.primitives.posture import PostureResult, ViaPoint, optimize_postures

from natmo.errors import ConfigError, InfeasibleError, ProjectionError
from natmo.robot import Equilibrium, Robot, Stance, coordinates_for, make_contact, project

__all__ = [
    "ClimbingParams",
    "ClimbingStep",
    "CLIMB_ORDER",
    "DEFAULT_CLIMB_VARS",
    "ladder_stance",
    "climbing_step",
    "check_feasibility",
    "cycle_configurations",
    "limb_arc",
]

CLIMB_ORDER = ("left_hand", "right_hand", "left_foot", "right_foot")
DEFAULT_CLIMB_VARS = ("com_x", "com_z", "body_pitch", "CHEST_JOINT1")
DEFAULT_CLIMB_BOUNDS = {"com_x": (-0.1, 0.1), "com_z": (-0.1, 0.1), "body_pitch": (-0.3, 0.3)}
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
        bounds: Offsets ``(name, low, high)`` from nominal for the optimized coordinates [m, rad].
        regularization: See :func:`~natmo.primitives.posture.optimize_postures`.
        max_change: Largest change of an optimized coordinate between via points [m, rad].
    """

    foot_rung: int = 0
    hand_offset: int = 3
    grasp_pitch: float = float(np.radians(-60.0))
    hand_width: float = 0.50
    foot_width: float = 0.18
    duration: float = 5.0
    via_points: int = 30
    hand_clearance: float = 0.10
    foot_clearance: float = 0.12
    lift: float = 0.03
    momentum_vars: tuple[str, ...] = DEFAULT_CLIMB_VARS
    bounds: tuple[tuple[str, float, float], ...] = tuple((k, *v) for k, v in DEFAULT_CLIMB_BOUNDS.items())
    regularization: float = 1e-3
    max_change: float = 0.03

    def __post_init__(self):
        if not isinstance(self.via_points, int) or self.via_points < 3:
            raise ConfigError(f"climbing: via_points must be an integer >= 3, got {self.via_points!r}")
        if not self.duration > 0:
            raise ConfigError(f"climbing: duration must be > 0, got {self.duration!r}")
        if not isinstance(self.hand_offset, int) or self.hand_offset < 1:
            raise ConfigError(f"climbing: hand_offset must be an integer >= 1, got {self.hand_offset!r}")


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
    rungs: dict[str, tuple[int, int]]

    def phases(self) -> list[dict]:
        """The contact schedule: 4 contacts at the start, 3 while the limb moves, 4 at the end."""
        t = self.result.times
        four, three = list(self.start_stance.names), [n for n in self.start_stance.names if n != self.limb]
        return [
            {"phase": "hold", "t_start": float(t[0]), "t_end": float(t[0]), "contacts": four},
            {"phase": f"move_{self.limb}", "t_start": float(t[0]), "t_end": float(t[-1]), "contacts": three},
            {"phase": "hold", "t_start": float(t[-1]), "t_end": float(t[-1]), "contacts": four},
        ]


def _rungs_for(params: ClimbingParams, stage: int) -> dict[str, int]:
    """Rung of each contact at the start of stage ``stage`` (0..4) of the cycle."""
    k, h = params.foot_rung, params.foot_rung + params.hand_offset
    rung = {"right_hand": h, "left_hand": h, "right_foot": k, "left_foot": k}
    for limb in CLIMB_ORDER[:stage]:
        rung[limb] += 1
    return rung


def ladder_stance(robot: Robot, ladder, rungs: dict[str, int], *, params: ClimbingParams) -> Stance:
    """The stance with each named contact on the given rung of the ladder.

    Raises:
        ConfigError: A rung number not on the ladder.
    """
    contacts = []
    rot = pin.rpy.rpyToMatrix(0.0, params.grasp_pitch, 0.0)
    for name, i in rungs.items():
        if not 0 <= i < len(ladder.rungs):
            raise ConfigError(f"climbing: {name} on rung {i}, the ladder has rungs 0..{len(ladder.rungs) - 1}")
        rung = ladder.rungs[i]
        sign = -1.0 if name.startswith("right") else 1.0
        if name.endswith("hand"):
            pose = pin.SE3(rot, rung.center + np.array([0.0, sign * params.hand_width / 2, 0.0]))
        else:
            pose = pin.SE3(np.eye(3), rung.center + np.array([0.0, sign * params.foot_width / 2, rung.radius]))
        contacts.append(make_contact(robot, name, pose))
    return Stance(contacts)


def _initial_guess(robot: Robot, ladder) -> np.ndarray:
    q = robot.posture("half_sitting")
    for j in ("RARM_JOINT0", "LARM_JOINT0"):
        q[7 + robot.joint_index(j)] = np.radians(-80.0)
    r0 = ladder.rungs[0]
    q[0] += r0.center[0] - 0.05
    q[2] += r0.center[2] + r0.radius
    return q


def cycle_configurations(robot: Robot, ladder, *, params: ClimbingParams) -> list[tuple[Stance, np.ndarray]]:
    """The five 4-contact stances of a climbing cycle and a configuration on each (by projection).

    Raises:
        InfeasibleError: A stance out of reach or not in static equilibrium (margin < 0).
    """
    q = _initial_guess(robot, ladder)
    q[2] += ladder.rungs[params.foot_rung].center[2] - ladder.rungs[0].center[2]
    q[0] += ladder.rungs[params.foot_rung].center[0] - ladder.rungs[0].center[0]
    out = []
    for stage in range(5):
        rungs = _rungs_for(params, stage)
        st = ladder_stance(robot, ladder, rungs, params=params)
        try:
            q = project(robot, q, st, max_iter=200).q
        except ProjectionError as exc:
            raise InfeasibleError(f"climbing: the stance {rungs} is out of reach: {exc}") from exc
        m = Equilibrium(robot, st).check(q)
        if m.margin < 0:
            raise InfeasibleError(f"climbing: the stance {rungs} is not balanced (margin {m.margin:.3g}, {m.limiting})")
        out.append((st, q.copy()))
    return out


def limb_arc(p0: np.ndarray, p1: np.ndarray, s: float, *, clearance: float, lift: float) -> np.ndarray:
    """Point of the free limb's path at phase ``s`` in [0, 1]: back from the ladder, up, in.

    The limb backs ``clearance`` away in -x during ``s`` in [0, 0.25], moves between the rungs
    during [0.15, 0.85] (quintic; ``lift`` adds a ``sin^2`` bump on z), and comes back in during
    [0.75, 1]. Every part has zero velocity at its ends.
    """

    def quintic(u):
        u = np.clip(u, 0.0, 1.0)
        return u**3 * (10 - 15 * u + 6 * u**2)

    back = quintic(s / 0.25) - quintic((s - 0.75) / 0.25)
    move = quintic((s - 0.15) / 0.7)
    return p0 + (p1 - p0) * move + np.array([-clearance * back, 0.0, lift * np.sin(np.pi * s) ** 2])


def climbing_step(robot: Robot, ladder, *, limb: str, params: ClimbingParams | None = None) -> ClimbingStep:
    """Compute the climbing primitive that moves ``limb`` up one rung.

    Args:
        robot: The robot.
        ladder: A :class:`natmo.planner.terrain.Ladder` (even rungs for the library).
        limb: One of :data:`CLIMB_ORDER`.
        params: Parameters (default :class:`ClimbingParams`).

    Raises:
        ConfigError: Unknown limb, bad parameters, an unknown coordinate name.
        InfeasibleError: The start or end stance out of reach or unbalanced.
    """
    params = params or ClimbingParams()
    if limb not in CLIMB_ORDER:
        raise ConfigError(f"climbing: limb must be one of {list(CLIMB_ORDER)}, got {limb!r}")
    stage = CLIMB_ORDER.index(limb)
    cycle = cycle_configurations(robot, ladder, params=params)
    (st0, q0), (st1, q1) = cycle[stage], cycle[stage + 1]
    moving = st0.without(limb)
    cs = coordinates_for(robot, moving, arms="pose")
    eta0, eta1 = cs.value(q0), cs.value(q1)
    short = {"left_hand": "lh", "right_hand": "rh", "left_foot": "lf", "right_foot": "rf"}[limb]
    pos_idx = cs.indices([f"{short}_x", f"{short}_y", f"{short}_z"])
    rot_idx = cs.indices([f"{short}_roll", f"{short}_pitch", f"{short}_yaw"])
    m0, m1 = st0[limb].pose, st1[limb].pose
    clearance = params.hand_clearance if limb.endswith("hand") else params.foot_clearance
    times = np.linspace(0.0, params.duration, params.via_points)
    vps = []
    for t in times:
        s = t / params.duration
        w = s**3 * (10 - 15 * s + 6 * s**2)
        eta = eta0 + (eta1 - eta0) * w
        eta[pos_idx] = limb_arc(m0.translation, m1.translation, s, clearance=clearance, lift=params.lift)
        rot = pin.exp3(pin.log3(m0.rotation.T @ m1.rotation) * w)
        eta[rot_idx] = pin.rpy.matrixToRpy(m0.rotation @ rot)
        vps.append(ViaPoint(float(t), moving, cs, eta, f"move_{limb}"))
    res = optimize_postures(
        robot,
        vps,
        q_init=q0,
        momentum_vars=params.momentum_vars,
        bounds={n: (lo, hi) for n, lo, hi in params.bounds},
        equilibrium=True,
        regularization=params.regularization,
        max_change=params.max_change,
    )
    anchor = _ANCHOR[limb]
    r0, r1 = _rungs_for(params, stage), _rungs_for(params, stage + 1)
    return ClimbingStep(limb, res, vps, st0, st1, anchor, st0[anchor].pose.copy(), {n: (r0[n], r1[n]) for n in r0})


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
    err = max(float(np.max(np.abs(moving.error(robot, qk)))) for qk in q)
    lim = max(float(np.max(np.maximum(robot.lower - qk[7:], qk[7:] - robot.upper))) for qk in q)
    end = min(
        Equilibrium(robot, step.start_stance).check(q[0]).margin,
        Equilibrium(robot, step.end_stance).check(q[-1]).margin,
    )
    err = max(
        err,
        float(np.max(np.abs(step.start_stance.error(robot, q[0])))),
        float(np.max(np.abs(step.end_stance.error(robot, q[-1])))),
    )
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
