"""Contacts and stances.

A :class:`Stance` is a set of contacts, each fixing one robot frame at a world placement:

* :class:`FootContact`: a sole on a surface, a rectangle (any convex polygon of corners) in the
  sole frame's z = 0 plane, normal +z. Its force is one point force per corner, each inside an
  inner-approximating friction pyramid (``|f_x|, |f_y| <= mu / sqrt(2) f_z``), so the centre of
  pressure stays inside the sole and the normal force is unilateral.
* :class:`HandGrasp`: a hand closed around a rung. It can push and pull: its wrench (in the grasp
  frame) lies in a box ``|f_i| <= force_limit_i``, ``|m_i| <= moment_limit_i``.

The stance's kinematic constraint is the stacked SE(3) error ``log6(T_target^-1 T_frame(q))`` of
its contacts (6 per contact, local frame), with its Jacobian from Pinocchio, both evaluated at a
:class:`~natmo.robot.Configuration` (``stance.error(robot.configuration(q))``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.errors import ContactError
from natmo.robot.config import FootSpec

if TYPE_CHECKING:
    from natmo.robot.configuration import Configuration
    from natmo.robot.model import Robot

__all__ = ["Contact", "FootContact", "HandGrasp", "Stance", "make_contact", "shrink_sole"]


@dataclass(frozen=True, eq=False)
class Contact:
    """A robot frame held at a world placement.

    Attributes:
        name: Contact name from the robot description (``left_foot``, ``right_hand``...).
        frame: Pinocchio frame name.
        frame_id: Pinocchio frame id.
        pose: Target world placement of the frame.
    """

    name: str
    frame: str
    frame_id: int
    pose: pin.SE3

    @property
    def n_force(self) -> int:
        """Number of contact force variables."""
        raise NotImplementedError

    def wrench_map(self) -> np.ndarray:
        """Matrix (6, n_force): force variables -> wrench at the frame origin, local frame."""
        raise NotImplementedError

    def force_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Admissible forces as ``(C, lower, upper)`` with ``lower <= C f <= upper``."""
        raise NotImplementedError

    def force_units(self, weight: float) -> np.ndarray:
        """The unit of each force variable [N, N m] in which contact loads are shared.

        The contact forces that carry the robot are the smallest in these units (the planner's
        inverse dynamics and the whole-body controller alike): a sole's corner forces in units of
        the robot's weight, a grasp's wrench components in units of the smaller of the weight and
        their bound (a 20 N m moment is a large one for a hand, a small one for a sole).
        """
        return np.full(self.n_force, float(weight))

    def at(self, pose: pin.SE3) -> Contact:
        """The same contact at another world placement."""
        return replace(self, pose=pose.copy())


@dataclass(frozen=True, eq=False)
class FootContact(Contact):
    """A sole on a surface.

    Attributes:
        corners: Corner positions in the sole frame's xy-plane [m], shape ``(k, 2)``.
        friction: Coulomb friction coefficient.
    """

    corners: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    friction: float = 0.8

    @property
    def n_force(self) -> int:
        return 3 * len(self.corners)

    def wrench_map(self) -> np.ndarray:
        g = np.zeros((6, self.n_force))
        for k, (x, y) in enumerate(self.corners):
            g[:3, 3 * k : 3 * k + 3] = np.eye(3)
            g[3:, 3 * k : 3 * k + 3] = pin.skew(np.array([x, y, 0.0]))
        return g

    def force_rows(self):
        mu = self.friction / np.sqrt(2.0)
        block = np.array([[-1.0, 0.0, mu], [1.0, 0.0, mu], [0.0, -1.0, mu], [0.0, 1.0, mu]])
        k = len(self.corners)
        c = np.zeros((4 * k, 3 * k))
        for i in range(k):
            c[4 * i : 4 * i + 4, 3 * i : 3 * i + 3] = block
        return c, np.zeros(4 * k), np.full(4 * k, np.inf)

    def normal_forces(self, f: np.ndarray) -> np.ndarray:
        """Per-corner normal forces [N] from this contact's force variables."""
        return np.asarray(f).reshape(-1, 3)[:, 2]


@dataclass(frozen=True, eq=False)
class HandGrasp(Contact):
    """A hand grasping a rung; the grasp frame's y axis lies along the rung.

    Attributes:
        force_limit: Bounds on the grasp force along the grasp frame's axes [N].
        moment_limit: Bounds on the grasp moment about the grasp frame's axes [N m].
    """

    force_limit: np.ndarray = field(default_factory=lambda: np.full(3, 400.0))
    moment_limit: np.ndarray = field(default_factory=lambda: np.full(3, 20.0))

    @property
    def n_force(self) -> int:
        return 6

    def wrench_map(self) -> np.ndarray:
        return np.eye(6)

    def force_rows(self):
        lim = np.concatenate([self.force_limit, self.moment_limit])
        return np.eye(6), -lim, lim

    def force_units(self, weight: float) -> np.ndarray:
        return np.minimum(float(weight), np.concatenate([self.force_limit, self.moment_limit]))


def make_contact(robot: Robot, name: str, pose: pin.SE3 | None = None, *, q=None) -> Contact:
    """A contact of the robot description at a world placement.

    Args:
        robot: The robot.
        name: Contact name from the robot description.
        pose: World placement of the contact frame; if None, taken from configuration ``q``.
        q: Configuration giving the pose when ``pose`` is None.

    Raises:
        FrameError: Unknown contact name.
        ContactError: Neither ``pose`` nor ``q`` given, or a foot whose corners are off the sole plane.
    """
    spec = robot.contact_spec(name)
    fid = robot.frame_id(spec.frame)
    if pose is None:
        if q is None:
            raise ContactError(f"contact {name!r}: give a pose or a configuration q")
        pose = robot.frame_placement(q, spec.frame)
    if isinstance(spec, FootSpec):
        return FootContact(
            name, spec.frame, fid, pose.copy(), corners=_foot_corners(robot, spec), friction=spec.friction
        )
    return HandGrasp(
        name,
        spec.frame,
        fid,
        pose.copy(),
        force_limit=np.array(spec.force_limit),
        moment_limit=np.array(spec.moment_limit),
    )


def _foot_corners(robot: Robot, spec: FootSpec) -> np.ndarray:
    q0 = robot.neutral()
    sole = robot.frame_placement(q0, spec.frame)
    pts = np.array([sole.actInv(robot.frame_placement(q0, c).translation) for c in spec.corners])
    if np.max(np.abs(pts[:, 2])) > 1e-6:
        raise ContactError(
            f"{robot.config.path}: contacts.{spec.name}: corners {list(spec.corners)} are not in the z = 0 plane of "
            f"frame {spec.frame!r} (offsets {np.round(pts[:, 2], 6).tolist()} m)"
        )
    return pts[:, :2].copy()


class Stance:
    """A set of contacts, each fixing a robot frame at a world placement.

    Args:
        contacts: The contacts; names must be unique, at least one.

    Raises:
        ContactError: No contact, or two contacts with the same name or frame.
    """

    def __init__(self, contacts):
        contacts = tuple(contacts)
        if not contacts:
            raise ContactError("a stance needs at least one contact")
        names = [c.name for c in contacts]
        frames = [c.frame for c in contacts]
        if len(set(names)) != len(names) or len(set(frames)) != len(frames):
            raise ContactError(f"a stance's contacts must have distinct names and frames, got {names}")
        self.contacts: tuple[Contact, ...] = contacts
        self.names: tuple[str, ...] = tuple(names)
        self.n_force = sum(c.n_force for c in contacts)
        self.dim = 6 * len(contacts)

    @classmethod
    def from_configuration(cls, robot: Robot, q, names) -> Stance:
        """The stance of the named contacts where configuration ``q`` puts them."""
        return cls(make_contact(robot, n, q=q) for n in names)

    def __getitem__(self, name: str) -> Contact:
        for c in self.contacts:
            if c.name == name:
                return c
        raise ContactError(f"contact {name!r} is not in the stance {list(self.names)}")

    def __contains__(self, name: str) -> bool:
        return name in self.names

    def __len__(self) -> int:
        return len(self.contacts)

    def __repr__(self) -> str:
        return f"Stance({', '.join(self.names)})"

    def with_contact(self, contact: Contact) -> Stance:
        """A new stance with ``contact`` added (or replacing the one of the same name)."""
        return Stance([c for c in self.contacts if c.name != contact.name] + [contact])

    def without(self, name: str) -> Stance:
        """A new stance without the named contact."""
        self[name]
        return Stance([c for c in self.contacts if c.name != name])

    def wrench_map(self) -> np.ndarray:
        """Block-diagonal (dim, n_force) map from all force variables to the local contact wrenches."""
        g = np.zeros((self.dim, self.n_force))
        col = 0
        for i, c in enumerate(self.contacts):
            g[6 * i : 6 * i + 6, col : col + c.n_force] = c.wrench_map()
            col += c.n_force
        return g

    def force_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Admissible forces of all contacts as ``(C, lower, upper)``."""
        blocks = [c.force_rows() for c in self.contacts]
        rows = sum(b[0].shape[0] for b in blocks)
        mat = np.zeros((rows, self.n_force))
        r = col = 0
        for (cm, _, _), c in zip(blocks, self.contacts, strict=True):
            mat[r : r + cm.shape[0], col : col + c.n_force] = cm
            r += cm.shape[0]
            col += c.n_force
        return mat, np.concatenate([b[1] for b in blocks]), np.concatenate([b[2] for b in blocks])

    def force_units(self, weight: float) -> np.ndarray:
        """Every contact's :meth:`Contact.force_units`, stacked (n_force,)."""
        return np.concatenate([c.force_units(weight) for c in self.contacts])

    def force_slices(self) -> dict[str, slice]:
        """Contact name -> slice of its force variables."""
        out, col = {}, 0
        for c in self.contacts:
            out[c.name] = slice(col, col + c.n_force)
            col += c.n_force
        return out

    # -------------------------------------------------------------- kinematic constraint
    def error(self, config: Configuration) -> np.ndarray:
        """Stacked SE(3) errors ``log6(T_target^-1 T(q))`` [m, rad] at a configuration, shape ``(dim,)``."""
        e = np.empty(self.dim)
        for i, c in enumerate(self.contacts):
            e[6 * i : 6 * i + 6] = pin.log6(c.pose.actInv(config.placement(c.frame_id))).vector
        return e

    def jacobian(self, config: Configuration) -> np.ndarray:
        """Jacobian of :meth:`error` with respect to the configuration tangent, shape ``(dim, nv)``."""
        model, data = config.model, config.data
        jac = np.empty((self.dim, model.nv))
        for i, c in enumerate(self.contacts):
            j_local = pin.getFrameJacobian(model, data, c.frame_id, pin.ReferenceFrame.LOCAL)
            jac[6 * i : 6 * i + 6] = pin.Jlog6(c.pose.actInv(config.placement(c.frame_id))) @ j_local
        return jac

    def frame_jacobians(self, config: Configuration) -> np.ndarray:
        """Local frame Jacobians of the contact frames at a configuration, shape ``(dim, nv)``."""
        model, data = config.model, config.data
        jac = np.empty((self.dim, model.nv))
        for i, c in enumerate(self.contacts):
            jac[6 * i : 6 * i + 6] = pin.getFrameJacobian(model, data, c.frame_id, pin.ReferenceFrame.LOCAL)
        return jac


def shrink_sole(contact, margin: float):
    """A sole whose corners are ``margin`` [m] closer to its centre (a line contact keeps its zero width)."""
    if not isinstance(contact, FootContact) or margin <= 0:
        return contact
    corners = np.asarray(contact.corners, float)
    centre = 0.5 * (corners.max(axis=0) + corners.min(axis=0))
    half = 0.5 * (corners.max(axis=0) - corners.min(axis=0))
    shrink = np.where(half > 2 * margin, margin, 0.0)
    d = corners - centre
    return replace(contact, corners=centre + np.sign(d) * np.maximum(np.abs(d) - shrink, 0.0))
