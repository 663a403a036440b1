"""The robot model: one MJCF file loaded by Pinocchio and MuJoCo.

Pinocchio's configuration vector is canonical inside natmo; the conversions to and from MuJoCo's
vectors are :class:`natmo.robot.mujoco_map.MujocoConversions`, which :class:`Robot` inherits.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from natmo.errors import ConfigError, ConfigurationError, FrameError, ModelError
from natmo.robot.config import FootSpec, GraspSpec, RobotConfig, resolve_robot_config
from natmo.robot.configuration import Configuration
from natmo.robot.mujoco_map import MujocoConversions, numeric_vector
from natmo.schema import fail

__all__ = ["Robot", "RobotSummary"]


@dataclass(frozen=True)
class RobotSummary:
    """What :meth:`Robot.summary` reports."""

    name: str
    mass: float
    height: float
    nq: int
    nv: int
    n_joints: int
    contact_frames: dict[str, str]
    joint_groups: dict[str, int]
    model_hash: str

    def __str__(self) -> str:
        lines = [
            f"robot {self.name} (model hash {self.model_hash})",
            f"  mass {self.mass:.2f} kg, height {self.height:.3f} m (all joints at zero, soles to head)",
            f"  {self.n_joints} joints on a free-floating base: nq = {self.nq}, nv = {self.nv}",
            "  joint groups: " + ", ".join(f"{g} ({n})" for g, n in self.joint_groups.items()),
            "  contact frames: " + ", ".join(f"{c} -> {f}" for c, f in self.contact_frames.items()),
        ]
        return "\n".join(lines)


class Robot(MujocoConversions):
    """A humanoid on a free-floating base, loaded into Pinocchio and MuJoCo from one MJCF file.

    Attributes:
        config: The parsed robot description.
        model: Pinocchio model (free-flyer root; ``nq = 7 + n``, ``nv = 6 + n``).
        data: A Pinocchio data for ``model``: scratch space of the one-shot queries
            (:meth:`frame_placement`, :meth:`com`...), each of which runs its own kinematics. Code
            that reads kinematics after computing them uses a :class:`~natmo.robot.Configuration`
            (:meth:`configuration`) instead.
        mj_model: MuJoCo model of the robot alone (no scene).
        joint_names: Names of the actuated 1-DOF joints, in Pinocchio order.
        lower, upper: Joint position limits [rad], shape ``(n,)``.
        torque_limit: Joint torque limits [N m], shape ``(n,)``.
        velocity_limit: Joint velocity limits [rad/s], shape ``(n,)``.
        mass: Total mass [kg].
        model_hash: Hex digest identifying the model and its description; files natmo writes carry
            it and are refused for another robot.
    """

    def __init__(self, config: RobotConfig):
        self.config = config
        self._frame_cache: dict[str, int] = {}
        path = config.model_path
        try:
            self.model: pin.Model = pin.buildModelFromMJCF(str(path))
        except Exception as exc:  # Pinocchio raises bare ValueError/RuntimeError
            raise ModelError(f"{path}: Pinocchio cannot load this MJCF: {exc}") from exc
        try:
            self.mj_model = mujoco.MjModel.from_xml_path(str(path))
        except Exception as exc:
            raise ModelError(f"{path}: MuJoCo cannot load this MJCF: {exc}") from exc
        if self.model.nq < 7 or self.model.joints[1].shortname() != "JointModelFreeFlyer":
            raise ModelError(f"{path}: the root body must have a <freejoint/>")
        self.data = self.model.createData()
        #: The free-flyer's frame: its placement is the base's (``q[:7]``).
        self.base_frame: str = next(
            f.name for f in self.model.frames if f.parentJoint == 1 and f.type == pin.FrameType.JOINT
        )
        self._work: Configuration | None = None
        self.nq, self.nv = self.model.nq, self.model.nv
        self.joint_names: tuple[str, ...] = tuple(self.model.names[i] for i in range(2, self.model.njoints))
        for i in range(2, self.model.njoints):
            if self.model.nvs[i] != 1:
                raise ModelError(f"{path}: joint {self.model.names[i]!r} is not a 1-DOF joint")
        self.n_joints = len(self.joint_names)
        self._joint_index = {n: i for i, n in enumerate(self.joint_names)}
        self.lower = self.model.lowerPositionLimit[7:].copy()
        self.upper = self.model.upperPositionLimit[7:].copy()
        self.torque_limit = self.model.effortLimit[6:].copy()
        if not np.all(np.isfinite(self.torque_limit)):
            bad = [n for n, t in zip(self.joint_names, self.torque_limit, strict=True) if not np.isfinite(t)]
            raise ModelError(f"{path}: joints without actuatorfrcrange (torque limit): {bad}")
        self.mass = float(pin.computeTotalMass(self.model))
        self.index_mujoco_joints()
        self._check_groups()
        self.velocity_limit = self._velocity_limits()
        self.model_hash = self._hash()
        self._check_contact_frames()

    def _check_contact_frames(self) -> None:
        """Fail at load time on a contact frame or corner the model lacks, naming the YAML file and key."""

        where = str(self.config.path)
        for name, spec in self.config.contacts.items():
            keys = [(f"contacts.{name}.frame", spec.frame)]
            if isinstance(spec, FootSpec):
                keys += [(f"contacts.{name}.corners[{i}]", c) for i, c in enumerate(spec.corners)]
            for key, frame in keys:
                if not self.model.existFrame(frame):
                    sites = sorted(f.name for f in self.model.frames if f.type == pin.FrameType.OP_FRAME)
                    model = self.config.model_path.name
                    fail(where, key, f"no such site or body in {model}; its sites are {sites}", frame)
                self.frame_id(frame)

    # ------------------------------------------------------------------ loading
    @classmethod
    def load(cls, name_or_path: str | Path = "hrp2") -> Robot:
        """Load a shipped robot by name (``"hrp2"``) or a robot YAML file by path.

        Raises:
            ConfigError: Unknown robot or malformed description.
            ModelError: The MJCF cannot be loaded or is not a free-floating tree of 1-DOF joints.
        """
        return cls(RobotConfig.from_file(resolve_robot_config(name_or_path)))

    def _check_groups(self) -> None:
        for g, joints in self.config.joint_groups.items():
            for j in joints:
                if j not in self._joint_index:
                    raise ConfigError(
                        f"{self.config.path}: joint_groups.{g}: unknown joint {j!r}; "
                        f"the model has {list(self.joint_names)}"
                    )

    def _velocity_limits(self) -> np.ndarray:
        vel = np.full(self.n_joints, self.config.velocity_limits["default"])
        for g, limit in self.config.velocity_limits.items():
            if g != "default":
                vel[self.joint_indices(g)] = limit
        return vel

    def _hash(self) -> str:
        h = hashlib.sha256()
        h.update(self.config.model_path.read_bytes())
        h.update(self.config.path.read_bytes())
        return h.hexdigest()[:16]

    # ------------------------------------------------------------------ names and indices
    def frame_id(self, name: str) -> int:
        """Pinocchio frame id of a frame (an MJCF site or body).

        Raises:
            FrameError: No such frame; the message lists the sites that exist.
        """
        fid = self._frame_cache.get(name)
        if fid is not None:
            return fid
        if not self.model.existFrame(name):
            sites = sorted(f.name for f in self.model.frames if f.type == pin.FrameType.OP_FRAME)
            raise FrameError(f"unknown frame {name!r} in robot {self.config.name!r}; its sites are {sites}")
        fid = self.model.getFrameId(name)
        self._frame_cache[name] = fid
        return fid

    def joint_index(self, name: str) -> int:
        """Index of a joint among the actuated joints (0-based; add 7 for q, 6 for v).

        Raises:
            FrameError: No such joint.
        """
        try:
            return self._joint_index[name]
        except KeyError:
            raise FrameError(
                f"unknown joint {name!r} in robot {self.config.name!r}; joints are {list(self.joint_names)}"
            ) from None

    def joint_indices(self, group_or_joints: str | list[str] | tuple[str, ...]) -> np.ndarray:
        """Indices (among the actuated joints) of a joint group or a list of joint names.

        Raises:
            FrameError: Unknown group or joint.
        """
        if isinstance(group_or_joints, str):
            if group_or_joints in self.config.joint_groups:
                names = self.config.joint_groups[group_or_joints]
            elif group_or_joints in self._joint_index:
                names = (group_or_joints,)
            else:
                raise FrameError(
                    f"unknown joint group {group_or_joints!r}; groups are {sorted(self.config.joint_groups)}"
                )
        else:
            names = tuple(group_or_joints)
        return np.array([self.joint_index(n) for n in names], dtype=int)

    @property
    def contact_names(self) -> tuple[str, ...]:
        """Names of the contacts in the robot description (``left_foot``, ``right_hand``, ...)."""
        return tuple(self.config.contacts)

    def contact_spec(self, name: str) -> FootSpec | GraspSpec:
        """The description of a named contact.

        Raises:
            FrameError: No such contact.
        """
        try:
            return self.config.contacts[name]
        except KeyError:
            raise FrameError(
                f"unknown contact {name!r}; robot {self.config.name!r} has {list(self.config.contacts)}"
            ) from None

    # ------------------------------------------------------------------ checking vectors
    def check_q(self, q, name: str = "q") -> np.ndarray:
        """Validate a Pinocchio configuration and return it as a float array (normalized quaternion).

        Raises:
            ConfigurationError: Wrong size, non-finite entries or a zero quaternion.
        """
        if isinstance(q, np.ndarray) and q.dtype == np.float64 and q.shape == (self.nq,):  # fast path
            x, y, z, w = q[3:7].tolist()
            if math.isfinite(q.dot(q)) and abs(x * x + y * y + z * z + w * w - 1.0) <= 1e-12:
                return q
        q = numeric_vector(q, self.nq, name)
        quat = q[3:7]
        norm2 = float(quat @ quat)
        if norm2 < 1e-18:
            raise ConfigurationError(f"{name}: the base quaternion q[3:7] is zero")
        if abs(norm2 - 1.0) > 1e-12:
            q = q.copy()
            q[3:7] /= np.sqrt(norm2)
        return q

    def check_v(self, v, name: str = "v") -> np.ndarray:
        """Validate a velocity-like vector of size ``nv`` (v, a or a generalized force).

        Raises:
            ConfigurationError: Wrong size or non-finite entries.
        """
        return numeric_vector(v, self.nv, name)

    # ------------------------------------------------------------------ postures
    def neutral(self) -> np.ndarray:
        """All joints at zero, base at the origin."""
        return pin.neutral(self.model)

    def posture(self, name: str = "half_sitting") -> np.ndarray:
        """A named posture from the description, its stance's soles flat on z = 0 about the origin.

        Raises:
            FrameError: Unknown posture or joint.
        """
        try:
            spec = self.config.postures[name]
        except KeyError:
            raise FrameError(
                f"unknown posture {name!r}; robot {self.config.name!r} has {list(self.config.postures)}"
            ) from None
        q = self.neutral()
        for joint, angle in spec.joints.items():
            q[7 + self.joint_index(joint)] = angle
        if spec.stance:
            pin.framesForwardKinematics(self.model, self.data, q)
            soles = np.array(
                [self.data.oMf[self.frame_id(self.contact_spec(c).frame)].translation for c in spec.stance]
            )
            q[0] -= soles[:, 0].mean()
            q[1] -= soles[:, 1].mean()
            q[2] -= soles[:, 2].mean()
        return q

    def random_configuration(self, rng: np.random.Generator, *, base_range: float = 1.0) -> np.ndarray:
        """A configuration uniform within joint limits, base in a cube of half-size ``base_range`` [m]."""
        q = np.empty(self.nq)
        q[:3] = rng.uniform(-base_range, base_range, 3)
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        q[7:] = rng.uniform(self.lower, self.upper)
        return q

    # ------------------------------------------------------------------ kinematics
    def configuration(self, q=None) -> Configuration:
        """A :class:`~natmo.robot.Configuration` of this robot at ``q`` (neutral if None), own data.

        Raises:
            ConfigurationError: q of the wrong size, with NaN or a zero quaternion.
        """
        return Configuration(self, q)

    def work_configuration(self, q) -> Configuration:
        """This robot's reusable :class:`~natmo.robot.Configuration`, moved to ``q`` and returned.

        For one-shot algorithms that update and read it within one call (the projection): a new
        Pinocchio data costs more than a projection. The next call moves it; hold your own
        (:meth:`configuration`) for kinematics that must persist.
        """
        if self._work is None:
            self._work = Configuration(self, q)
        elif self.work_configuration_at(q) is None:  # when it holds q already, its kinematics are current
            self._work.update(q)
        return self._work

    def work_configuration_at(self, q) -> Configuration | None:
        """The work configuration if it holds exactly ``q`` (its kinematics current), else None."""
        w, q = self._work, np.asarray(q)
        return w if w is not None and (q is w.q or (q.shape == w.q.shape and np.array_equal(q, w.q))) else None

    def frame_placement(self, q, frame: str) -> pin.SE3:
        """World placement of a frame at configuration q (runs forward kinematics)."""
        q = self.check_q(q)
        fid = self.frame_id(frame)
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, fid).copy()

    def com(self, q) -> np.ndarray:
        """Centre of mass [m] in the world frame."""
        return pin.centerOfMass(self.model, self.data, self.check_q(q)).copy()

    def angular_momentum(self, q, v) -> np.ndarray:
        """Angular momentum about the centre of mass [kg m^2/s], world axes (Pinocchio's ``hg``)."""
        hg = pin.computeCentroidalMomentum(self.model, self.data, self.check_q(q), self.check_v(v))
        return hg.angular.copy()

    def summary(self) -> RobotSummary:
        """Mass, size, degrees of freedom and contact frames."""
        height = self.geom_height(self.neutral())
        return RobotSummary(
            name=self.config.name,
            mass=self.mass,
            height=height,
            nq=self.nq,
            nv=self.nv,
            n_joints=self.n_joints,
            contact_frames={c: s.frame for c, s in self.config.contacts.items()},
            joint_groups={g: len(j) for g, j in self.config.joint_groups.items()},
            model_hash=self.model_hash,
        )
