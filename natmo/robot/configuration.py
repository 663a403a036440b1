"""Robot configurations: a :class:`Configuration` with its own kinematics, and the planner's ambient vectors.

A :class:`Configuration` is a robot at one configuration ``q`` with a Pinocchio data of its own
(as pink's and mink's configurations): its kinematics are computed once when ``q`` is set, and
frame placements, frame Jacobians and the centre of mass are read from it.

OMPL plans in R^n with ``x = (p, r, theta)``: base position ``p`` [m] (world frame), base
orientation as a rotation vector ``r`` [rad] (``R = exp(r)``) and the joint angles ``theta``
[rad]; Pinocchio's configuration holds the orientation as a quaternion ``(x, y, z, w)``.
"""

from __future__ import annotations

import operator
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.errors import FrameError

if TYPE_CHECKING:
    from natmo.robot.model import Robot

__all__ = ["Configuration", "base_rotation", "base_tilt", "x_from_q", "q_from_x", "tangent_map"]


def base_rotation(q: np.ndarray) -> np.ndarray:
    """The base's world orientation (3x3) of a Pinocchio configuration (quaternion ``xyzw``)."""
    return pin.Quaternion(q[6], q[3], q[4], q[5]).normalized().toRotationMatrix()


def base_tilt(q: np.ndarray) -> float:
    """Angle between the base's z axis and the world's vertical [rad] (roll and pitch together)."""
    return float(np.arccos(np.clip(base_rotation(q)[2, 2], -1.0, 1.0)))


def x_from_q(q: np.ndarray) -> np.ndarray:
    """Ambient vector ``(p, r, theta)`` of a Pinocchio configuration."""
    q = np.asarray(q, dtype=float)
    quat = pin.Quaternion(q[6], q[3], q[4], q[5]).normalized()
    return np.concatenate([q[:3], pin.log3(quat.toRotationMatrix()), q[7:]])


def q_from_x(x: np.ndarray) -> np.ndarray:
    """Pinocchio configuration (quaternion ``xyzw``) of an ambient vector."""
    x = np.asarray(x, dtype=float)
    quat = pin.Quaternion(pin.exp3(x[3:6]))
    return np.concatenate([x[:3], quat.coeffs(), x[6:]])


def tangent_map(x: np.ndarray) -> np.ndarray:
    """``dv/dx``: Pinocchio tangent per ambient coordinate, shape ``(n, n)`` (``nv == n``)."""
    n = len(x)
    d = np.eye(n)
    d[:3, :3] = pin.exp3(x[3:6]).T
    d[3:6, 3:6] = pin.Jexp3(x[3:6])
    return d


class Configuration:
    """A robot at one configuration, with its own Pinocchio data holding the kinematics of ``q``.

    Setting the configuration (at construction or with :meth:`update`) runs the kinematics once
    (joint placements and joint Jacobians); the queries read this object's data (a frame's
    placement is its joint's times the frame's fixed offset, composed when asked for). So two
    configurations of one robot never disturb each other, and nothing else (validity checks,
    dynamics) can overwrite what a query reads.

    Args:
        robot: The robot.
        q: Pinocchio configuration (nq,); the robot's neutral configuration if None.

    Attributes:
        robot: The robot.
        model: Its Pinocchio model.
        data: The Pinocchio data of this configuration: read it through the queries, run no other
            algorithm on it.

    Raises:
        ConfigurationError: q of the wrong size, with NaN or a zero quaternion.
    """

    def __init__(self, robot: Robot, q=None):
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.update(robot.neutral() if q is None else q)

    @property
    def q(self) -> np.ndarray:
        """The configuration (read-only; a unit quaternion)."""
        return self._q

    def update(self, q) -> Configuration:
        """Move to configuration ``q`` and run its kinematics; returns ``self``.

        Raises:
            ConfigurationError: q of the wrong size, with NaN or a zero quaternion.
        """
        q = self.robot.check_q(q).copy()
        q.setflags(write=False)
        pin.computeJointJacobians(self.model, self.data, q)  # runs forward kinematics too
        self._q = q
        self._com_ready = False
        self._frames_ready = False
        return self

    def _fid(self, frame: str | int) -> int:
        if isinstance(frame, str):
            return self.robot.frame_id(frame)
        try:
            fid = operator.index(frame)  # an integer, not a float that int() would round
        except TypeError:
            raise FrameError(f"frame: expected a frame name or an integer id, got {frame!r}") from None
        if not 0 <= fid < self.model.nframes:  # Pinocchio would read out of bounds
            raise FrameError(f"frame id {fid} out of range: the model has {self.model.nframes} frames")
        return fid

    def frame_placement(self, frame: str | int) -> pin.SE3:
        """World placement of a frame (name or Pinocchio frame id).

        Raises:
            FrameError: Unknown frame name.
        """
        return self.placement(self._fid(frame)).copy()

    def placement(self, frame_id: int) -> pin.SE3:
        """World placement of a frame by id, uncopied (valid until :meth:`update`; for hot loops).

        Raises:
            FrameError: Frame id out of range.
        """
        fid = self._fid(frame_id)
        return pin.updateFramePlacement(self.model, self.data, fid)  # joint placement x frame offset

    def frame_jacobian(self, frame: str | int, reference=pin.ReferenceFrame.LOCAL) -> np.ndarray:
        """Jacobian (6, nv) of a frame's twist (linear; angular) in ``reference`` (default LOCAL).

        Raises:
            FrameError: Unknown frame name.
        """
        return pin.getFrameJacobian(self.model, self.data, self._fid(frame), reference)

    def _com(self) -> None:
        if not self._com_ready:
            pin.jacobianCenterOfMass(self.model, self.data)  # from the joint Jacobians already computed
            self._com_ready = True

    def frames_ready(self) -> None:
        """Fill every frame placement of the data (``data.oMf``) once per configuration."""
        if not self._frames_ready:
            pin.updateFramePlacements(self.model, self.data)
            self._frames_ready = True

    def com_jacobian_ready(self) -> None:
        """Fill the data's centre of mass and its Jacobian (``data.com[0]``, ``data.Jcom``) once per configuration."""
        self._com()

    def com(self) -> np.ndarray:
        """Centre of mass [m], world frame."""
        self._com()
        return self.data.com[0].copy()

    def com_jacobian(self) -> np.ndarray:
        """Jacobian (3, nv) of the centre of mass, world axes."""
        self._com()
        return self.data.Jcom.copy()

    def integrate(self, dq) -> np.ndarray:
        """The configuration reached from ``q`` along tangent ``dq`` (nv,) (this one is unchanged)."""
        return pin.integrate(self.model, self._q, self.robot.check_v(dq, "dq"))
