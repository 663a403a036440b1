"""Motion-quality figures of a planned motion.

Computed on the Plan's own trajectory (Pinocchio q at its time stamps): velocities and
accelerations by finite differences on the configuration manifold, joint torques by inverse
dynamics with contact forces under each step's stance (quasi-static steps: the QP finds forces
for the slow motion), and the angular momentum about the CoG from Pinocchio's centroidal
momentum.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.errors import InfeasibleError
from natmo.metrics import LIMB_GROUPS, RESULT_COLUMNS, angular_momentum_stats, limb_travel
from natmo.robot import ContactDynamics

if TYPE_CHECKING:
    from natmo.robot import Robot
    from natmo.world.plan import Plan

__all__ = ["MOTION_METRICS", "path_derivatives", "plan_metrics"]

#: Metric names a benchmark row may carry (suites may select among them).
MOTION_METRICS = tuple(c for c in RESULT_COLUMNS if c.startswith(("joint_travel", "torque", "ang_mom"))) + (
    "still_limb_travel",
    "nominal_distance",
)


def path_derivatives(robot: Robot, path: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Velocities and accelerations (nv each per sample) of a time-stamped configuration path.

    Central differences on the manifold (``pin.difference``); zero at the path's ends, where the
    Plan's steps start and stop at rest.
    """
    path, times = np.asarray(path), np.asarray(times)
    n = len(path)
    v = np.zeros((n, robot.nv))
    for k in range(1, n - 1):
        dt = times[k + 1] - times[k - 1]
        if dt > 0:
            v[k] = pin.difference(robot.model, path[k - 1], path[k + 1]) / dt
    a = np.zeros_like(v)
    for k in range(1, n - 1):
        dt = times[k + 1] - times[k - 1]
        if dt > 0:
            a[k] = (v[k + 1] - v[k - 1]) / dt
    return v, a


def plan_metrics(plan: Plan, robot: Robot, *, solver: str = "daqp") -> dict[str, float]:
    """Joint travel per group, integral tau^T tau [N^2 m^2 s], peak/mean |L| [kg m^2/s], nominal distance.

    ``still_limb_travel`` [rad] sums, over the steps, the joint travel of the arms and legs other
    than the one whose contact the step changes: the motion of the limbs that keep their contact
    (the needless motion a prior should reduce).

    Joint travel and the |L| statistics are :mod:`natmo.metrics`' (shared with the RL baseline); the
    mean of |L| is weighted by time. The torque integral uses the trapezoid rule on the Plan's stamps.

    ``nominal_distance`` is the mean, over the steps that report it, of the planner's
    ``nominal_distance`` statistic (RMS joint-space distance of the path from the adapted
    nominal path); NaN when no step reports it.
    """
    from natmo.planner.sequence import limb_travel as planner_limb_travel

    travel = {f"joint_travel_{k}": 0.0 for k in LIMB_GROUPS}
    still = 0.0
    torque_integral = 0.0
    momenta, weights, nominal = [], [], []
    terrain = plan.terrain_object()  # the contacts' friction (their torques are those of the planned stances)
    for step in plan.steps:
        path, times = np.asarray(step.path), np.asarray(step.times)
        if len(path) < 2:
            continue
        for k, value in limb_travel(path, robot).items():
            travel[k] += value
        still += planner_limb_travel(robot, path, step.change.name)["still_limbs"]
        v, a = path_derivatives(robot, path, times)
        dyn = ContactDynamics(robot, step.stance(robot, terrain), solver=solver)
        tau_sq = np.zeros(len(path))
        for k in range(len(path)):
            try:
                tau = dyn.inverse_dynamics(path[k], v[k], a[k]).tau
            except InfeasibleError:
                z = np.zeros(robot.nv)
                try:
                    tau = dyn.inverse_dynamics(path[k], z, z).tau
                except InfeasibleError:
                    tau = np.full(robot.n_joints, np.nan)
            tau_sq[k] = float(tau @ tau)
            momenta.append(robot.angular_momentum(path[k], v[k]))
        weights.append(np.gradient(times))
        ok = np.isfinite(tau_sq)
        if ok.sum() >= 2:
            torque_integral += float(np.trapezoid(tau_sq[ok], times[ok]))
        if np.isfinite(step.stats.nominal_distance):
            nominal.append(float(step.stats.nominal_distance))
    peak, mean = angular_momentum_stats(np.reshape(momenta, (-1, 3)), np.concatenate(weights) if weights else 1.0)
    return {
        **travel,
        "still_limb_travel": still,
        "torque_integral": torque_integral,
        "ang_mom_peak": peak,
        "ang_mom_mean": mean,
        "nominal_distance": float(np.mean(nominal)) if nominal else float("nan"),
    }
