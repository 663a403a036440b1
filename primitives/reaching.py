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
from natmo.primitives.trajopt import OBJECTIVES, TrajectoryOptimizer, TrajectoryProblem, TrajectoryResult

from natmo.errors import ConfigError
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

__all__ = ["ReachingMetrics", "reaching_problem", "reaching_metrics", "compare_reaching", "DEFAULT_TARGET"]

#: Right-hand target [m] relative to its half-sitting position: far forward and up.
DEFAULT_TARGET = (0.40, -0.10, 0.35)

_ETA2 = ("com_z", "body_roll", "body_pitch", "body_yaw", "CHEST_JOINT0", "CHEST_JOINT1", "rh_x", "rh_y", "rh_z")


@dataclass(frozen=True)
class ReachingMetrics:
    """What Fig. 6 shows, in numbers."""

    chest_twist: float  # peak |CHEST_JOINT0| [rad]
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
    fixed = [n for n in coords0.names if n not in _ETA2]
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
    yaw = result.q[:, 7 + robot.joint_index("CHEST_JOINT0")]
    hand = np.array([robot.frame_placement(q, "r_grasp").translation for q in result.q])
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
