"""Joints named by their role, as the robot's YAML declares them (``joint_roles``).

Code that needs a particular joint -- the waist yaw for a figure, the shoulder for a grasp's
approach direction, the knee for a walking metric -- names its role (``waist_yaw``,
``left_shoulder_pitch``, ``right_knee``...) and this module maps it to the robot's joint name, so
another humanoid is its two files in ``configs/robot/`` and no code. The roles code uses:

``waist_yaw``, ``waist_pitch``, ``head_yaw``, ``head_pitch``, ``{right,left}_shoulder_pitch``,
``{right,left}_elbow``, ``{right,left}_knee``.

Limbs are ``joint_groups`` (``right_arm``, ``left_leg``, ``right_gripper``...), contacts are
``contacts`` (``left_foot``, ``right_hand``...), both from the same file.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING

from natmo.errors import ConfigError

if TYPE_CHECKING:
    from natmo.robot.model import Robot

__all__ = ["role_joint", "resolve_roles", "joint_body_frame", "side_of", "table1_columns"]


def role_joint(robot: Robot, role: str) -> str:
    """The robot's joint that plays ``role`` (``"waist_yaw"`` -> HRP-2's ``"CHEST_JOINT0"``).

    Raises:
        ConfigError: The robot's YAML declares no such role; the message names the file and the roles it has.
    """
    roles = robot.config.joint_roles
    if role not in roles:
        raise ConfigError(
            f"{robot.config.path}: joint_roles: no joint has the role {role!r}; declared roles: {sorted(roles)}"
        )
    return roles[role]


def resolve_roles(robot: Robot, names: Iterable[str]) -> tuple[str, ...]:
    """Coordinate names with every role name replaced by its joint (other names unchanged)."""
    roles = robot.config.joint_roles
    return tuple(roles.get(n, n) for n in names)


def joint_body_frame(robot: Robot, joint: str) -> str:
    """The name of the body frame a joint moves (its origin is the joint's: HRP-2's ``RARM_JOINT0_link``)."""
    import pinocchio as pin

    jid = robot.model.getJointId(joint)
    if jid >= robot.model.njoints:
        raise ConfigError(f"robot {robot.config.name!r} has no joint {joint!r}")
    for frame in robot.model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint == jid and frame.placement.isIdentity():
            return frame.name
    raise ConfigError(f"robot {robot.config.name!r}: joint {joint!r} has no body frame at its origin")


def side_of(contact: str) -> str:
    """``"left"`` or ``"right"`` for a contact or limb name (``"left_hand"`` -> ``"left"``)."""
    side = contact.split("_", 1)[0]
    if side not in ("left", "right"):
        raise ConfigError(f"{contact!r}: expected a name starting with left_ or right_")
    return side


def table1_columns(robot: Robot, arm: tuple[str, ...] | None = None) -> tuple[list[str], set[str]]:
    """Table I's columns (body, waist yaw and pitch, then ``arm``: default the right shoulder pitch
    and elbow) and the coordinates it holds prescribed (horizontal CoM, head, grippers)."""
    arm = ("right_shoulder_pitch", "right_elbow") if arm is None else arm
    cols = ["com_z", "body_roll", "body_pitch", "body_yaw", *resolve_roles(robot, ("waist_yaw", "waist_pitch", *arm))]
    groups = robot.config.joint_groups
    held = [j for g in ("head", "right_gripper", "left_gripper") for j in groups.get(g, ())]
    return cols, {"com_x", "com_y", *held}
