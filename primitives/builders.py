"""The library builders of the walking and climbing kinds (``builder(robot, spec) -> Primitive``), and
the even ladder a climbing spec names (:func:`climbing_terrain`, which the weight shifts' builder
shares). :mod:`natmo.primitives.library` maps each kind to its builder (:data:`~natmo.primitives.library.BUILDERS`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from natmo.errors import ConfigError
from natmo.primitives.climbing import check_feasibility, climbing_step
from natmo.primitives.primitive import Primitive, primitive_stats, recorded_bounds, recorded_joints, stance_poses
from natmo.primitives.walking import walking_metrics, walking_step
from natmo.world.terrain import load_terrain

if TYPE_CHECKING:
    from natmo.primitives.spec import PrimitiveSpec
    from natmo.robot import Robot

__all__ = ["build_walking_primitive", "build_climbing_primitive", "climbing_terrain"]


def _unique_stances(via_points) -> list:
    """The stances of the via points, in order, each once."""
    out = []
    for vp in via_points:
        if not out or out[-1] is not vp.stance:
            out.append(vp.stance)
    return out


def build_walking_primitive(robot: Robot, spec: PrimitiveSpec) -> Primitive:
    """Library builder for ``kind: walking`` specs: one step (:func:`~natmo.primitives.walking.walking_step`)."""
    params = spec.walking_params()
    side = spec.parameters.get("side", "left")
    step = walking_step(robot, side=side, params=params)
    res = step.result
    ok = res.success and len(res.q) == params.via_points
    if not ok and not res.failures:
        res.failures.append((len(res.q), "stopped early"))
    cost = walking_metrics(robot, step) if len(res.q) else {}
    return Primitive(
        name=spec.name,
        kind="walking",
        path=res.q if len(res.q) else np.zeros((1, robot.nq)),
        times=res.times if len(res.q) else np.zeros(1),
        anchor_contact=step.stance_foot,
        anchor_pose=step.anchor_pose,
        moving_contact=step.swing_foot,
        robot_hash=robot.model_hash,
        schedule=step.phases(),
        stances=stance_poses(_unique_stances(step.via_points)),
        coordinates={
            "all": list(step.via_points[0].coords.names),
            "single_support": list(next(vp.coords.names for vp in step.via_points if vp.phase == "single_support")),
            "torque_vars": recorded_joints(robot, params.torque_vars),
            "momentum_vars": recorded_joints(robot, params.momentum_vars),
        },
        objective={
            "torque": "static tau^T tau per via point (eq. 10) over torque_vars",
            "momentum": "L^T L per via point (eq. 11, backward differences) over momentum_vars",
            "bounds": recorded_bounds(robot, params.bounds),
            "regularization": params.regularization,
        },
        parameters={
            "side": side,
            **{
                k: getattr(params, k)
                for k in (
                    "stride",
                    "step_height",
                    "double_support",
                    "single_support",
                    "via_points",
                    "com_shift",
                    "foot_y",
                    "max_change",
                    "min_knee_deg",
                    "rise",
                    "start_rise",
                    "turn",
                    "crouch",
                    "com_reach",
                )
            },
        },
        cost=cost,
        stats=primitive_stats(res, "instantaneous posture optimization: bounded Brent (tau) + TRF least squares (L)"),
        success=ok,
    )


def climbing_terrain(spec: PrimitiveSpec):
    """``(terrain, name)``: the ladder a climbing spec names (``parameters.terrain``, default the shipped
    ``ladder``) with its rungs made even.

    Raises:
        ConfigError: The terrain is not a ladder.
    """
    terrain_name = spec.parameters.get("terrain", "ladder")
    try:
        terrain = load_terrain(terrain_name, offsets=None)
        n = len(terrain.ladder.rungs)
        return load_terrain(terrain_name, offsets=np.zeros(n)), terrain_name
    except (AttributeError, TypeError):
        raise ConfigError(f"{spec.source}: parameters.terrain {terrain_name!r} is not a ladder") from None


def build_climbing_primitive(robot: Robot, spec: PrimitiveSpec) -> Primitive:
    """Library builder for ``kind: climbing`` specs: one move of the climb on the even ladder the spec
    names (:func:`~natmo.primitives.climbing.climbing_step`, checked by
    :func:`~natmo.primitives.climbing.check_feasibility`)."""
    params = spec.climbing_params()
    terrain, terrain_name = climbing_terrain(spec)
    step = climbing_step(robot, terrain.ladder, limb=spec.parameters["limb"], params=params, terrain=terrain)
    res = step.result
    ok = res.success and len(res.q) == params.via_points
    if not ok and not res.failures:
        res.failures.append((len(res.q), "stopped early"))
    cost: dict[str, float] = {}
    if len(res.q):
        lnorm = np.linalg.norm(res.momentum, axis=1)
        cost = {
            "L_peak": float(lnorm.max()),
            "L_mean": float(lnorm.mean()),
            "torque_integral": res.torque_integral,
            **check_feasibility(robot, step),
            "clearance_factor": step.clearance.get("factor", 1.0),
            "via_points_refused_by_planner": step.clearance.get("failing_via_points", 0),
        }
        if cost["min_margin"] < 0 or cost["end_margin"] < 0 or cost["max_contact_error"] > 1e-6:
            ok = False
            res.failures.append((-1, f"feasibility check failed: {cost}"))
        if step.clearance.get("failing_via_points"):
            ok = False
            res.failures.append((-1, f"clearance constraint: {step.clearance['first_failure']}"))
    ladder, momentum = terrain.ladder, recorded_joints(robot, params.momentum_vars)
    return Primitive(
        name=spec.name,
        kind="climbing",
        path=res.q if len(res.q) else np.zeros((1, robot.nq)),
        times=res.times if len(res.q) else np.zeros(1),
        anchor_contact=step.anchor_contact,
        anchor_pose=step.anchor_pose,
        moving_contact=step.limb,
        robot_hash=robot.model_hash,
        schedule=step.phases(),
        stances=stance_poses([step.start_stance, step.via_points[0].stance, step.end_stance]),
        coordinates={"all": list(step.via_points[0].coords.names), "momentum_vars": momentum},
        objective={
            "momentum": "L^T L + joint_velocity_weight |v_joints|^2 per via point (eq. 11, backward "
            "differences) over momentum_vars, subject to static equilibrium with friction (margin >= 0)",
            "bounds": recorded_bounds(robot, params.bounds),
            "regularization": params.regularization,
            "joint_velocity_weight": params.joint_velocity_weight,
        },
        parameters={
            "limb": step.limb,
            "terrain": str(terrain_name),
            "rung_spacing": float(ladder.spacing),
            "rungs": {k: list(v) for k, v in step.rungs.items()},
            "start": dict(params.start) if params.start is not None else None,
            "to": params.to,
            **{
                k: getattr(params, k)
                for k in (
                    "foot_rung",
                    "hand_offset",
                    "grasp_pitch",
                    "hand_width",
                    "foot_width",
                    "duration",
                    "via_points",
                )
            },
        },
        cost=cost,
        stats=primitive_stats(res, "instantaneous posture optimization: TRF least squares, SLSQP under equilibrium"),
        success=ok,
    )
