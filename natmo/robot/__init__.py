"""The robot model (Pinocchio + MuJoCo from one MJCF), contacts and the dynamics core.

Typical use::

    from natmo.robot import Robot, Stance, ContactDynamics, Equilibrium, project

    robot = Robot.load("hrp2")
    q = robot.posture("half_sitting")
    stance = Stance.from_configuration(robot, q, ["left_foot", "right_foot"])
    error = stance.error(robot.configuration(q))  # kinematics in the configuration's own data
    result = ContactDynamics(robot, stance).inverse_dynamics(q, v, a)
    margin = Equilibrium(robot, stance).check(q).margin
"""

from natmo.robot.balance import Equilibrium, EquilibriumResult, Limit
from natmo.robot.config import RobotConfig
from natmo.robot.configuration import Configuration
from natmo.robot.contacts import Contact, FootContact, HandGrasp, Stance, make_contact
from natmo.robot.coordinates import (
    CoM,
    Coordinate,
    CoordinateSet,
    FrameOrientation,
    FramePosition,
    Joints,
    coordinates_for,
)
from natmo.robot.dynamics import ContactDynamics, InverseDynamicsResult, torque_from_eta
from natmo.robot.ik import Posture, ProjectionResult, project
from natmo.robot.model import Robot, RobotSummary
from natmo.robot.qp import available_solvers

__all__ = [
    "Robot",
    "RobotConfig",
    "RobotSummary",
    "Configuration",
    "Contact",
    "FootContact",
    "HandGrasp",
    "Stance",
    "make_contact",
    "Coordinate",
    "CoM",
    "FramePosition",
    "FrameOrientation",
    "Joints",
    "CoordinateSet",
    "coordinates_for",
    "ContactDynamics",
    "InverseDynamicsResult",
    "torque_from_eta",
    "Equilibrium",
    "EquilibriumResult",
    "Posture",
    "Limit",
    "ProjectionResult",
    "project",
    "available_solvers",
]
