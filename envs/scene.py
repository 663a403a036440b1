"""MuJoCo scenes built with ``MjSpec`` around the robot's one MJCF model.

The robot's bodies come first in every scene (so its ``qpos``/``qvel`` occupy the first ``nq``/
``nv`` entries, as :meth:`natmo.robot.Robot.to_mujoco` expects), followed by the terrain.
Joints are driven by position actuators, a PD at the physics rate:
``tau = kp (q_target - q) - kd q_dot``, clipped to the joint's torque limit, with
``kp = torque_limit / stiffness_angle`` (the joint reaches its torque limit at that error) and
``kd = 2 zeta sqrt(kp (armature + 0.5))`` (about critically damped for a 0.5 kg m^2 link).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

if TYPE_CHECKING:
    from natmo.robot.model import Robot

__all__ = ["PDGains", "robot_spec", "flat_ground_scene"]


@dataclass(frozen=True)
class PDGains:
    """Gains of the joint position actuators.

    Attributes:
        stiffness_angle: Position error [rad] at which a joint's PD reaches its torque limit.
        damping_ratio: Damping ratio zeta of the PD.
    """

    stiffness_angle: float = 0.1
    damping_ratio: float = 1.0

    def gains(self, robot: Robot, armature: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-joint ``(kp [N m/rad], kd [N m s/rad])``."""
        kp = robot.torque_limit / self.stiffness_angle
        kd = 2.0 * self.damping_ratio * np.sqrt(kp * (armature + 0.5))
        return kp, kd


def robot_spec(robot: Robot, *, gains: PDGains = PDGains()) -> mujoco.MjSpec:
    """An ``MjSpec`` of the robot with one position actuator per joint (named as the joint)."""
    spec = mujoco.MjSpec.from_file(str(robot.config.model_path))
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    armature = robot.mj_model.dof_armature[robot._mj_vadr]
    kp, kd = gains.gains(robot, armature)
    for i, name in enumerate(robot.joint_names):
        act = spec.add_actuator()
        act.name = name
        act.target = name
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=float(kp[i]), kv=float(kd[i]))
        act.ctrlrange = [float(robot.lower[i]), float(robot.upper[i])]
        act.ctrllimited = 1
        act.forcerange = [-float(robot.torque_limit[i]), float(robot.torque_limit[i])]
        act.forcelimited = 1
    return spec


def flat_ground_scene(robot: Robot, *, friction: float = 0.8, gains: PDGains = PDGains()) -> mujoco.MjModel:
    """The robot on an infinite flat floor at z = 0 (floor friction ``friction``)."""
    spec = robot_spec(robot, gains=gains)
    floor = spec.worldbody.add_geom()
    floor.name = "floor"
    floor.type = mujoco.mjtGeom.mjGEOM_PLANE
    floor.size = [0.0, 0.0, 0.05]
    floor.contype = 1
    floor.conaffinity = 1
    floor.friction = [friction, 0.02, 0.001]
    light = spec.worldbody.add_light()
    light.pos = [0.0, 0.0, 4.0]
    light.dir = [0.0, 0.0, -1.0]
    return spec.compile()
