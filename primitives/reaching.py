"""The reaching motion of the paper's Fig. 6, and its comparison of objectives.

Both feet fixed; ``eta1 = (x_g, y_g, xi_lh, phi_rh)`` fixed (the horizontal CoG at the centre of the
support polygon, the left hand's pose and the right hand's orientation held), plus the head and
gripper joints (the paper leaves them out); ``eta2 = (z_g, phi_b, q_b, p_rh)`` optimized (eqs.
12-13), the right hand ending at a far target. Each objective starts from the same input motion
(straight interpolation of eta2 toward a posture that reaches the target, Fig. 6a).

Measured on every result: the chest twist (peak |waist yaw| = |CHEST_JOINT0|), the hand path's
straightness (largest distance of the hand from the start-target segment, over the segment's
length), and the total joint travel (sum over the actuated joints of the path length in joint
space).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from natmo.errors import ConfigError
from natmo.primitives.primitive import Primitive, PrimitiveStats
from natmo.primitives.trajopt import OBJECTIVES, TrajectoryOptimizer, TrajectoryProblem, TrajectoryResult
from natmo.robot import (
    CoM,
    CoordinateSet,
    FrameOrientation,
    FramePosition,
    Joints,
    Robot,
    Stance,
    coordinates_for,
    project,
)
from natmo.robot.roles import resolve_roles, role_joint

__all__ = ["ReachingMetrics", "reaching_problem", "reaching_metrics", "compare_reaching", "DEFAULT_TARGET"]

#: Right-hand target [m] relative to its half-sitting position: far forward and up.
DEFAULT_TARGET = (0.40, -0.10, 0.35)

# joints by role (natmo.robot.roles)
_ETA2 = ("com_z", "body_roll", "body_pitch", "body_yaw", "waist_yaw", "waist_pitch", "rh_x", "rh_y", "rh_z")


@dataclass(frozen=True)
class ReachingMetrics:
    """What Fig. 6 shows, in numbers."""

    chest_twist: float  # peak |waist yaw| [rad]
    hand_deviation: float  # max distance of the hand from the straight segment / its length
    joint_travel: float  # sum of |dq| over the samples and actuated joints [rad]
    reached: float  # final distance of the hand from the target [m]


def reaching_problem(
    robot: Robot,
    *,
    target_offset=DEFAULT_TARGET,
    duration: float = 2.0,
    n_via: int = 5,
    samples: int = 25,
) -> tuple[TrajectoryProblem, np.ndarray, np.ndarray]:
    """The reaching problem, a final posture that reaches the target, and the target [m].

    Raises:
        ProjectionError: The target is out of reach with the feet and horizontal CoG fixed.
    """
    q0 = robot.posture("half_sitting")
    stance = Stance.from_configuration(robot, q0, ["left_foot", "right_foot"])
    coords0 = coordinates_for(robot, stance, arms="pose")
    eta2 = resolve_roles(robot, _ETA2)
    fixed = [n for n in coords0.names if n not in eta2]
    coords = CoordinateSet(robot, coords0.items, fixed=fixed)
    start = coords.value(q0)
    target = start[coords.indices(["rh_x", "rh_y", "rh_z"])] + np.asarray(target_offset, dtype=float)
    # A final posture: eta1 held, the hand at the target, the rest least-norm from the start (the
    # "input motion" of Fig. 6a goes straight toward it in eta2).
    hand, lhand = robot.contact_spec("right_hand").frame, robot.contact_spec("left_hand").frame
    reach = CoordinateSet(
        robot,
        [
            CoM("xy"),
            FramePosition(lhand, "lh"),
            FrameOrientation(lhand, "lh"),
            FrameOrientation(hand, "rh"),
            Joints(["head", "right_gripper", "left_gripper"]),
            FramePosition(hand, "rh"),
        ],
    )
    goal = reach.value(q0)
    goal[-3:] = target
    q_end = q0
    for s in np.linspace(0.1, 1.0, 10):  # in steps, so that the least-norm path stays smooth
        q_end = project(robot, q_end, stance, coordinates=reach, targets=(1 - s) * reach.value(q0) + s * goal).q
    end = {"rh_x": target[0], "rh_y": target[1], "rh_z": target[2]}
    problem = TrajectoryProblem(robot, stance, coords, q0, end, duration=duration, n_via=n_via, samples=samples)
    return problem, q_end, target


def reaching_metrics(result: TrajectoryResult, target: np.ndarray, problem: TrajectoryProblem) -> ReachingMetrics:
    """Chest twist, hand straightness, joint travel and reach error of a result."""
    robot = problem.robot
    yaw = result.q[:, 7 + robot.joint_index(role_joint(robot, "waist_yaw"))]
    frame = robot.contact_spec("right_hand").frame
    hand = np.array([robot.frame_placement(q, frame).translation for q in result.q])
    seg = hand[-1] - hand[0]
    length = float(np.linalg.norm(seg))
    rel = hand - hand[0]
    along = rel @ seg / length**2
    dev = np.linalg.norm(rel - along[:, None] * seg, axis=1).max() / length
    travel = float(np.abs(np.diff(result.q[:, 7:], axis=0)).sum())
    return ReachingMetrics(float(np.abs(yaw).max()), float(dev), travel, float(np.linalg.norm(hand[-1] - target)))


def compare_reaching(
    robot: Robot,
    *,
    objectives=("torque_gc", "os_accel", "joint_accel"),
    maxiter: int = 60,
    progress=None,
    **problem_kw,
) -> dict[str, tuple[TrajectoryResult, ReachingMetrics]]:
    """Optimize the reaching motion under each objective from the same input motion.

    Args:
        robot: The robot.
        objectives: Names from :data:`~natmo.primitives.trajopt.OBJECTIVES`.
        maxiter: SLSQP iteration limit per objective.
        progress: Optional callable ``progress(objective_name)`` called before each run.
        **problem_kw: Passed to :func:`reaching_problem`.
    """
    problem, q_end, target = reaching_problem(robot, **problem_kw)
    out = {}
    for name in objectives:
        if name not in OBJECTIVES:
            raise ConfigError(f"unknown objective {name!r}; choose from {list(OBJECTIVES)}")
        if progress is not None:
            progress(name)
        opt = TrajectoryOptimizer(problem, objective=name)
        res = opt.solve(opt.initial_guess(q_end), maxiter=maxiter)
        out[name] = (res, reaching_metrics(res, target, problem))
    return out


def build_reaching_primitive(robot: Robot, spec):
    """Library builder for ``kind: reaching`` specs (:func:`natmo.primitives.library.register_builder`).

    Spec parameters (all optional): ``target_offset`` [m] (right hand, from half-sitting),
    ``duration`` [s], ``via_points`` (including both ends), ``samples``, ``maxiter``, ``ftol``
    (SLSQP's tolerance on the objective, default 1e-6); objective key
    ``objective`` (one of :data:`~natmo.primitives.trajopt.OBJECTIVES`, default ``os_accel``: the
    paper's choice for reaching).
    """
    p = dict(spec.parameters)
    objective = (spec.objective or {}).get("objective", "os_accel")
    if objective not in OBJECTIVES:
        raise ConfigError(
            f"{spec.source}: objective.objective: unknown objective {objective!r}; choose from {list(OBJECTIVES)}"
        )
    problem, q_end, target = reaching_problem(
        robot,
        target_offset=tuple(p.get("target_offset", DEFAULT_TARGET)),
        duration=float(p.get("duration", 2.0)),
        n_via=int(p.get("via_points", 5)),
        samples=int(p.get("samples", 25)),
    )
    opt = TrajectoryOptimizer(problem, objective=objective)
    res = opt.solve(opt.initial_guess(q_end), maxiter=int(p.get("maxiter", 100)), ftol=float(p.get("ftol", 1e-6)))
    m = reaching_metrics(res, target, problem)
    anchor = problem.stance["left_foot"]
    return Primitive(
        name=spec.name,
        kind="reaching",
        path=res.q,
        times=res.times,
        anchor_contact="left_foot",
        anchor_pose=anchor.pose,
        moving_contact=None,
        robot_hash=robot.model_hash,
        schedule=[
            {"phase": "reach", "t_start": 0.0, "t_end": float(res.times[-1]), "contacts": list(problem.stance.names)}
        ],
        stances=[{c.name: [*c.pose.translation.tolist(), *pin_quat(c.pose)] for c in problem.stance.contacts}],
        coordinates={"all": list(problem.coords.names), "eta2": [problem.coords.names[i] for i in problem.coords.eta2]},
        objective={
            "objective": objective,
            "equation": {"torque": 7, "torque_gc": 7, "os_accel": 8, "joint_accel": 9}[objective],
        },
        parameters={
            "target": target.tolist(),
            "duration": problem.duration,
            "via_points": problem.n_via,
            "samples": problem.samples,
        },
        cost={
            **res.costs,
            "chest_twist": m.chest_twist,
            "hand_deviation": m.hand_deviation,
            "joint_travel": m.joint_travel,
            "reach_error": m.reached,
        },
        stats=PrimitiveStats(
            method="SLSQP over via points",
            evaluations=res.evaluations,
            iterations=res.iterations,
            wall_time_s=res.seconds,
            via_points=problem.n_via,
            message=res.message,
            balanced=res.balanced,
            min_joint_margin=res.min_joint_margin,
        ),
        success=bool(res.balanced and m.reached < 1e-6 and res.min_joint_margin > -1e-3),
    )


def pin_quat(m) -> list[float]:
    """Quaternion (x, y, z, w) of a placement's rotation."""
    import pinocchio as pin

    return pin.Quaternion(m.rotation).coeffs().tolist()
