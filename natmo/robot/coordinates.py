"""Operational-space coordinates eta chosen per contact mode (paper eqs. 2-5).

Instead of all joint angles, a motion is described by the quantities that matter for it: the
centre of gravity ``p_c``, the body orientation ``phi_b``, hand and foot poses ``xi`` or chosen
joint angles ``q``. Each :class:`Coordinate` gives its value, its Jacobian ``J`` with respect to
Pinocchio's configuration tangent (``eta_dot = J v``) and its bias ``Jdot v`` (so that
``eta_ddot = J a + Jdot v``). A :class:`CoordinateSet` stacks them; together with the stance's
contact constraint it forms the transformation ``T`` of eq. 4, and :meth:`CoordinateSet.split`
separates the fixed part ``eta1`` from the optimized part ``eta2``.

Orientations are roll-pitch-yaw angles ``(a, b, c)`` as in the paper (``R = Rz(c) Ry(b) Rx(a)``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.errors import FrameError
from natmo.robot.config import GraspSpec

if TYPE_CHECKING:
    from natmo.robot.contacts import Stance
    from natmo.robot.model import Robot

__all__ = [
    "Coordinate",
    "CoM",
    "FramePosition",
    "FrameOrientation",
    "Joints",
    "CoordinateSet",
    "coordinates_for",
]

_AXES = {"x": 0, "y": 1, "z": 2}
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _axes(axes: str) -> np.ndarray:
    """The positions of the named axes, an index array (a list would be converted at every use)."""
    try:
        return np.array([_AXES[a] for a in axes], dtype=int)
    except KeyError:
        raise FrameError(f"axes must be letters of 'xyz', got {axes!r}") from None


class Coordinate:
    """One block of operational-space coordinates.

    Subclasses read the Pinocchio data that :class:`CoordinateSet` ran the kinematics they need in
    (``data``; ``robot.data``, the robot's scratch data, by default).

    Attributes:
        names: Names of the scalar coordinates (``com_z``, ``body_pitch``, ``RARM_JOINT3``...).
    """

    names: tuple[str, ...] = ()

    @property
    def dim(self) -> int:
        return len(self.names)

    def bind(self, robot: Robot) -> None:
        """Resolve names against the robot (called once by the set)."""

    def value(self, robot: Robot, q: np.ndarray, data=None) -> np.ndarray:
        """The block's value at q; ``data``: a Pinocchio data holding q's kinematics (default ``robot.data``)."""
        raise NotImplementedError

    def jacobian(self, robot: Robot, q: np.ndarray, data=None) -> np.ndarray:
        """The block's Jacobian at q; ``data`` as in :meth:`value`."""
        raise NotImplementedError

    def bias(self, robot: Robot, q: np.ndarray, v: np.ndarray, data=None) -> np.ndarray:
        """The block's ``Jdot v`` at (q, v); ``data``: a Pinocchio data holding the kinematics of
        (q, v, 0) (default ``robot.data``)."""
        raise NotImplementedError


class CoM(Coordinate):
    """Centre of gravity position ``p_c`` (world frame)."""

    def __init__(self, axes: str = "xyz"):
        self._idx = _axes(axes)
        self.names = tuple(f"com_{a}" for a in axes)

    def value(self, robot, q, data=None):
        return (robot.data if data is None else data).com[0][self._idx]

    def jacobian(self, robot, q, data=None):
        return (robot.data if data is None else data).Jcom[self._idx]

    def bias(self, robot, q, v, data=None):
        return (robot.data if data is None else data).acom[0][self._idx]


class FramePosition(Coordinate):
    """Position of a robot frame in the world frame (e.g. ``p_rh``).

    Args:
        frame: Frame name.
        label: Prefix of the coordinate names (``rh`` gives ``rh_x``...).
        axes: Subset of ``"xyz"``.
    """

    def __init__(self, frame: str, label: str, axes: str = "xyz"):
        self.frame, self._idx = frame, _axes(axes)
        self.names = tuple(f"{label}_{a}" for a in axes)

    def bind(self, robot):
        self._fid = robot.frame_id(self.frame)

    def value(self, robot, q, data=None):
        return (robot.data if data is None else data).oMf[self._fid].translation[self._idx]

    def jacobian(self, robot, q, data=None):
        data = robot.data if data is None else data
        return pin.getFrameJacobian(robot.model, data, self._fid, _LWA)[:3][self._idx]

    def bias(self, robot, q, v, data=None):
        data = robot.data if data is None else data
        return pin.getFrameClassicalAcceleration(robot.model, data, self._fid, _LWA).linear[self._idx]


class FrameOrientation(Coordinate):
    """Roll-pitch-yaw of a robot frame in the world frame (e.g. ``phi_b``, ``phi_rh``)."""

    def __init__(self, frame: str, label: str):
        self.frame = frame
        self.names = (f"{label}_roll", f"{label}_pitch", f"{label}_yaw")

    def bind(self, robot):
        self._fid = robot.frame_id(self.frame)

    def value(self, robot, q, data=None):
        return pin.rpy.matrixToRpy((robot.data if data is None else data).oMf[self._fid].rotation)

    def jacobian(self, robot, q, data=None, rpy=None):
        """The block's Jacobian at q; ``rpy``: its value there when already known (as :meth:`value` gives it)."""
        data = robot.data if data is None else data
        if rpy is None:
            rpy = self.value(robot, q, data)
        j_inv = pin.rpy.computeRpyJacobianInverse(rpy, _LWA)
        return j_inv @ pin.getFrameJacobian(robot.model, data, self._fid, _LWA)[3:]

    def bias(self, robot, q, v, data=None):
        data = robot.data if data is None else data
        rpy = self.value(robot, q, data)
        omega = pin.getFrameVelocity(robot.model, data, self._fid, _LWA).angular
        omega_dot = pin.getFrameAcceleration(robot.model, data, self._fid, _LWA).angular
        j_inv = pin.rpy.computeRpyJacobianInverse(rpy, _LWA)
        rpy_dot = j_inv @ omega
        j_dot = pin.rpy.computeRpyJacobianTimeDerivative(rpy, rpy_dot, _LWA)
        return j_inv @ (omega_dot - j_dot @ rpy_dot)


class Joints(Coordinate):
    """Chosen joint angles (``q_b``, ``q_rh``...), by joint or group names."""

    def __init__(self, joints):
        self._spec = [joints] if isinstance(joints, str) else list(joints)

    def bind(self, robot):
        idx = np.concatenate([robot.joint_indices(j) for j in self._spec])
        self._idx = idx
        self.names = tuple(robot.joint_names[i] for i in idx)
        self._sel = np.zeros((len(idx), robot.nv))
        self._sel[np.arange(len(idx)), 6 + idx] = 1.0

    def value(self, robot, q, data=None):
        return q[7 + self._idx]

    def jacobian(self, robot, q, data=None):
        return self._sel

    def bias(self, robot, q, v, data=None):
        return np.zeros(len(self._idx))


class CoordinateSet:
    """Stacked operational-space coordinates ``eta`` with a split into fixed ``eta1`` and optimized ``eta2``.

    Args:
        robot: The robot.
        items: The coordinate blocks.
        fixed: Names of the coordinates held fixed (``eta1``); the rest is ``eta2``.

    Raises:
        FrameError: Unknown frame, joint or coordinate name; a coordinate named twice.
    """

    def __init__(self, robot: Robot, items, *, fixed=()):
        self.robot = robot
        self.items = tuple(items)
        for it in self.items:
            it.bind(robot)
        self.names: tuple[str, ...] = tuple(n for it in self.items for n in it.names)
        if len(set(self.names)) != len(self.names):
            dup = sorted({n for n in self.names if self.names.count(n) > 1})
            raise FrameError(f"coordinates named twice: {dup}")
        self.dim = len(self.names)
        ends = np.cumsum([0] + [it.dim for it in self.items])
        self._slices = [slice(int(a), int(b)) for a, b in zip(ends[:-1], ends[1:], strict=True)]
        self._orientation_slices = [
            sl for it, sl in zip(self.items, self._slices, strict=True) if isinstance(it, FrameOrientation)
        ]
        self._rpy_at: tuple[np.ndarray | None, list[np.ndarray]] = (None, [])
        self.eta1 = self.indices(fixed)
        self.eta2 = np.array([i for i in range(self.dim) if i not in set(self.eta1.tolist())], dtype=int)

    def indices(self, names) -> np.ndarray:
        """Positions of the named coordinates in ``eta``.

        Raises:
            FrameError: A name not in the set.
        """
        pos = {n: i for i, n in enumerate(self.names)}
        out = []
        for n in names:
            if n not in pos:
                raise FrameError(f"unknown coordinate {n!r}; this set has {list(self.names)}")
            out.append(pos[n])
        return np.array(out, dtype=int)

    def value(self, q) -> np.ndarray:
        """``eta(q)`` (from the robot's work configuration's kinematics when it holds q: no recomputation)."""
        robot = self.robot
        config = robot.work_configuration_at(q)
        if config is not None:
            return self.value_at(config)
        q = robot.check_q(q)
        pin.forwardKinematics(robot.model, robot.data, q)
        pin.updateFramePlacements(robot.model, robot.data)
        pin.centerOfMass(robot.model, robot.data, q)
        return np.concatenate([it.value(robot, q) for it in self.items])

    def jacobian(self, q) -> np.ndarray:
        """``J(q)`` with ``eta_dot = J v``, shape ``(dim, nv)`` (from the work configuration as :meth:`value`)."""
        robot = self.robot
        config = robot.work_configuration_at(q)
        if config is not None:
            return self.jacobian_at(config)
        q = robot.check_q(q)
        pin.jacobianCenterOfMass(robot.model, robot.data, q)
        pin.computeJointJacobians(robot.model, robot.data, q)
        pin.updateFramePlacements(robot.model, robot.data)
        return np.vstack([it.jacobian(robot, q) for it in self.items])

    def value_at(self, config) -> np.ndarray:
        """``eta`` at a :class:`~natmo.robot.Configuration`, from its own kinematics (no recomputation)."""
        data, q = self._kinematics(config), config.q
        out = np.empty(self.dim)
        for it, sl in zip(self.items, self._slices, strict=True):
            out[sl] = it.value(self.robot, q, data)
        # The orientations' roll-pitch-yaw, for jacobian_at at the same state (a Configuration's q
        # is a new array at each update, so its identity names the state).
        self._rpy_at = (q, [out[sl].copy() for sl in self._orientation_slices])
        return out

    def jacobian_at(self, config, *, out: np.ndarray | None = None) -> np.ndarray:
        """``J`` at a :class:`~natmo.robot.Configuration`, from its own kinematics (no recomputation);
        written into ``out`` (dim, nv) when given."""
        data, q = self._kinematics(config), config.q
        if out is None:
            out = np.empty((self.dim, self.robot.nv))
        at, rpys = self._rpy_at
        rpys = iter(rpys if at is q else [None] * len(self._orientation_slices))
        for it, sl in zip(self.items, self._slices, strict=True):
            if isinstance(it, FrameOrientation):
                out[sl] = it.jacobian(self.robot, q, data, rpy=next(rpys))
            else:
                out[sl] = it.jacobian(self.robot, q, data)
        return out

    def _kinematics(self, config):
        """The configuration's data with the frame placements and the CoM (and its Jacobian) filled in."""
        if config.robot is not self.robot and config.model is not self.robot.model:
            raise FrameError("value_at/jacobian_at: a configuration of another robot")
        config.com_jacobian_ready()
        config.frames_ready()
        return config.data

    def bias(self, q, v, data=None) -> np.ndarray:
        """``Jdot(q, v) v``, so that ``eta_ddot = J a + Jdot v``.

        Args:
            q, v: The state.
            data: The Pinocchio data (of the robot's model) to compute in, left holding the
                kinematics of (q, v, 0) (the contacts' accelerations of a caller); default the
                robot's scratch data.
        """
        robot = self.robot
        q, v = robot.check_q(q), robot.check_v(v)
        data = robot.data if data is None else data
        zero = np.zeros(robot.nv)
        pin.centerOfMass(robot.model, data, q, v, zero)  # runs forward kinematics with (q, v, 0)
        pin.updateFramePlacements(robot.model, data)
        return np.concatenate([it.bias(robot, q, v, data) for it in self.items])

    def __repr__(self) -> str:
        return f"CoordinateSet(dim={self.dim}, eta2={[self.names[i] for i in self.eta2]})"


def coordinates_for(robot: Robot, stance: Stance, *, arms: str = "pose", fixed=()) -> CoordinateSet:
    """The paper's coordinate choice for a contact mode.

    ``eta = (p_c, phi_b, q_torso, q_head, q_grippers, ...)`` plus, for each hand not in the stance,
    its pose ``xi`` (``arms="pose"``) or its arm's joint angles (``arms="joints"``), and for each
    foot not in the stance its pose. Contacts in the stance are fixed by the constraint, so
    ``dim + 6 len(stance) = nv`` for the shipped HRP-2 description (eq. 4's T is square).

    Args:
        robot: The robot; its description must name the groups ``torso``, ``head``,
            ``*_gripper`` and ``*_arm`` and contacts ``*_hand``/``*_foot`` it uses.
        stance: The contacts held.
        arms: ``"pose"`` or ``"joints"`` for free hands.
        fixed: Names of the coordinates in ``eta1``.
    """
    if arms not in ("pose", "joints"):
        raise FrameError(f"arms must be 'pose' or 'joints', got {arms!r}")
    items: list[Coordinate] = [CoM(), FrameOrientation(_base_frame(robot), "body")]
    groups = robot.config.joint_groups
    joint_groups = [g for g in ("torso", "head", "right_gripper", "left_gripper") if g in groups]
    if joint_groups:
        items.append(Joints(joint_groups))
    for side, short in (("right", "r"), ("left", "l")):
        hand = f"{side}_hand"
        if hand in stance or hand not in robot.config.contacts:
            continue
        if arms == "pose":
            frame = robot.contact_spec(hand).frame
            items += [FramePosition(frame, f"{short}h"), FrameOrientation(frame, f"{short}h")]
        else:
            items.append(Joints(f"{side}_arm"))
    for side, short in (("right", "r"), ("left", "l")):
        foot = f"{side}_foot"
        if foot in stance or foot not in robot.config.contacts:
            continue
        spec = robot.contact_spec(foot)
        if isinstance(spec, GraspSpec):
            continue
        items += [FramePosition(spec.frame, f"{short}f"), FrameOrientation(spec.frame, f"{short}f")]
    return CoordinateSet(robot, items, fixed=fixed)


def _base_frame(robot: Robot) -> str:
    """The body frame of the free-flyer's child body (HRP-2: ``WAIST``)."""
    for f in robot.model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint == 1:
            return f.name
    raise FrameError("the model has no body frame on its free-flyer")
