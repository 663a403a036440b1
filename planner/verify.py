"""Independent check of a Plan: every configuration on its stance, within limits, collision-free, balanced.

:func:`verify_plan` rebuilds each step's stance from the Plan (not from the planner's internals)
and checks every configuration of every step's path: contact error ``<= tol`` [m, rad], joint
limits, collisions (the planner's :class:`~natmo.world.validity.CollisionChecker` with the
step's contact surfaces ignored), a swinging foot's clearance and static equilibrium under the step's stance (the last
configuration of a ``remove`` step also without the removed contact), and the base's tilt
within :data:`MAX_BASE_TILT_DEG` (walking or climbing) (a posture that drifts step after step
is refused, although each configuration may be valid).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from natmo import checks
from natmo.errors import ConfigError
from natmo.robot.config import FootSpec
from natmo.world.plan import Plan, plan_problems, step_surfaces
from natmo.world.types import ChangeKind
from natmo.world.validity import MAX_BASE_TILT_DEG, CollisionChecker, StepValidity, Swing
from natmo.world.validity import max_tilt_deg as tilt_of

if TYPE_CHECKING:
    from natmo.robot.model import Robot
    from natmo.world.plan import Plan

__all__ = ["MAX_BASE_TILT_DEG", "verify_plan", "step_surfaces", "step_swing"]


def verify_plan(plan: Plan, robot: Robot, *, tol: float = 1e-4, max_tilt_deg: float | None = None) -> list[str]:
    """Problems found in a plan (an empty list when every configuration is valid).

    ``max_tilt_deg`` bounds the base's tilt (default: per step, :func:`~natmo.world.validity.max_tilt_deg`
    of its contacts: climbing where a hand holds or moves); each configuration past it is named with its value.

    A structurally malformed plan (:func:`~natmo.world.plan.plan_problems`: ``times`` not as
    long as ``path``, unknown contact names...) returns those problems without checking further.

    Raises:
        ConfigError: ``plan`` is not a Plan, or ``tol`` is not a finite number > 0.
    """

    if not isinstance(plan, Plan):
        raise ConfigError(f"plan: expected a Plan (Plan.load), got {type(plan).__name__}")
    checks.positive_float("tol", tol)
    if max_tilt_deg is not None:
        checks.positive_float("max_tilt_deg", max_tilt_deg)
    structural = plan_problems(plan, robot)
    if structural:
        return structural
    terrain = plan.terrain_object()
    collision = CollisionChecker(robot, terrain)
    problems: list[str] = []
    surfaces = step_surfaces(plan, terrain)
    for i, step in enumerate(plan.steps):
        surf = surfaces[i]
        stance = step.stance(robot, terrain, surf)
        swing = step_swing(robot, step)
        tilt_limit = tilt_of(surf) if max_tilt_deg is None else max_tilt_deg
        check = StepValidity(robot, collision, stance, surfaces=surf, swing=swing, max_tilt_deg=tilt_limit)
        for k, q in enumerate(step.path):
            err = float(np.max(np.abs(stance.error(robot.work_configuration(q)))))
            if err > tol:
                problems.append(f"step {i} config {k}: stance error {err:.2e} > {tol:g}")
            r = check.check(q)
            if not r.ok:
                problems.append(f"step {i} config {k}: {r.reason}")
        if step.change.kind == ChangeKind.REMOVE:
            end = StepValidity(robot, collision, stance.without(step.change.name), surfaces=surf)
            r = end.check(step.path[-1])
            if not r.ok:
                problems.append(f"step {i} end: not balanced without {step.change.name}: {r.reason}")
        if np.any(np.diff(step.times) <= 0):
            problems.append(f"step {i}: times not increasing")
    return problems


def step_swing(robot: Robot, step) -> Swing | None:
    """The swinging foot of an ``add`` step of a foot (see :class:`~natmo.world.validity.Swing`)."""

    if step.change.kind != ChangeKind.ADD or not isinstance(robot.contact_spec(step.change.name), FootSpec):
        return None
    frame = robot.contact_spec(step.change.name).frame
    return Swing(step.change.name, robot.frame_placement(step.path[0], frame).translation, step.change.pose.translation)
