"""Inverse dynamics with contact forces (paper section III-A, eqs. 1 and 6).

The equation of motion (eq. 1) with the stance's contact wrenches ``w = G f``,

    M(q) a + h(q, v) + g(q) = [0; tau] + J_c(q)^T G f,

has six rows (the floating base) without actuation. :class:`ContactDynamics` finds the contact
forces by a constraint-based method -- a QP: the base rows balanced exactly, each foot's corner
forces inside their friction pyramids (unilateral, CoP inside the sole), each grasp's wrench
inside its bounds, and the smallest forces in the least-squares sense, each force variable in the
units the controller shares loads in (:meth:`~natmo.robot.contacts.Contact.force_units`: a grasp's
moment in units of its bound, not of the robot's weight) -- then reads the joint torques off the
actuated rows. :func:`torque_from_eta` is eq. 6: the torque as a function of the
operational-space accelerations ``eta_ddot`` of a coordinate set.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.errors import ConfigurationError, ContactError
from natmo.robot.contacts import Stance
from natmo.robot.qp import StructuredQP

if TYPE_CHECKING:
    from natmo.robot.coordinates import CoordinateSet
    from natmo.robot.model import Robot

__all__ = ["ContactDynamics", "InverseDynamicsResult", "torque_from_eta"]


@dataclass(frozen=True)
class InverseDynamicsResult:
    """Joint torques and the contact forces that go with them.

    Attributes:
        tau: Joint torques [N m], shape ``(n_joints,)``.
        forces: Contact force variables [N] (per foot corner 3, per grasp a 6-D wrench), local frames.
        stance: The stance the forces belong to.
        base_residual: Norm of the base wrench left unbalanced [N, N m] (solver accuracy).
    """

    tau: np.ndarray
    forces: np.ndarray
    stance: Stance
    base_residual: float

    @property
    def wrenches(self) -> dict[str, np.ndarray]:
        """Contact name -> wrench ``(f, m)`` at the contact frame's origin, local frame [N, N m]."""
        sl = self.stance.force_slices()
        return {c.name: c.wrench_map() @ self.forces[sl[c.name]] for c in self.stance.contacts}

    def world_forces(self, robot: Robot, q) -> dict[str, np.ndarray]:
        """Contact name -> contact force in world axes [N] at configuration q."""
        return {n: robot.frame_placement(q, self.stance[n].frame).rotation @ w[:3] for n, w in self.wrenches.items()}


class ContactDynamics:
    """Inverse dynamics of a robot under a stance.

    The QP's structure is built once here; each call updates its numbers.

    Args:
        robot: The robot.
        stance: The contacts that carry the robot.
        solver: ``"osqp"`` (default, cached set-up) or a qpsolvers solver name (``"daqp"``...).

    Raises:
        ConfigError: Unknown solver.
    """

    def __init__(self, robot: Robot, stance: Stance, *, solver: str = "osqp"):
        if not isinstance(stance, Stance):
            raise ContactError(f"expected a Stance, got {type(stance).__name__}")
        self.robot = robot
        self.stance = stance
        self.weight = robot.mass * 9.81  # force scale: variables are forces / weight
        self._g = stance.wrench_map()
        c, lo, hi = stance.force_rows()
        scale = self.weight
        self._c, self._lo, self._hi = c, lo / scale - 1e-12, hi / scale + 1e-12
        # cost sum_i (f_i / unit_i)^2 in the variables f / W: weights (W / unit_i)^2
        self._cost = (self.weight / stance.force_units(self.weight)) ** 2
        self._cost_inv = 1.0 / self._cost
        self._qp = StructuredQP(
            np.diag(self._cost),
            c,
            lo / scale,
            hi / scale,
            n_dynamic=6,
            n_equality=6,
            solver=solver,
        )

    def _contact_terms(self, q) -> np.ndarray:
        """``(J_c^T G)`` (nv, n_force) at q."""
        return self.stance.frame_jacobians(self.robot.work_configuration(q)).T @ self._g

    def inverse_dynamics(self, q, v, a) -> InverseDynamicsResult:
        """Joint torques and contact forces for the motion (q, v, a) under the stance.

        Args:
            q: Configuration (nq,).
            v: Velocity (nv,).
            a: Acceleration (nv,).

        Raises:
            ConfigurationError: A vector of the wrong size or with NaN.
            InfeasibleError: No admissible contact force balances the base.
        """
        robot = self.robot
        q, v, a = robot.check_q(q), robot.check_v(v), robot.check_v(a, "a")
        jg = self._contact_terms(q)
        rhs = pin.rnea(robot.model, robot.data, q, v, a)
        return self._solve(jg, rhs)

    def _solve(self, jg: np.ndarray, rhs: np.ndarray) -> InverseDynamicsResult:
        a6 = jg[:6]
        b = rhs[:6] / self.weight
        # The QP's cost is strictly convex: when the (weighted) least-norm balancing force is
        # admissible it is the QP's minimizer, and the QP need not run.
        w_inv = self._cost_inv
        try:
            x = w_inv * (a6.T @ np.linalg.solve((a6 * w_inv) @ a6.T, b))
            cx = self._c @ x
            admissible = (cx >= self._lo).all() and (cx <= self._hi).all()
        except np.linalg.LinAlgError:  # contacts that cannot balance every base wrench
            admissible = False
        if not admissible:
            x = self._qp.solve(a6, b, b, np.zeros(self.stance.n_force))
        f = x * self.weight
        gen = jg @ f
        return InverseDynamicsResult(rhs[6:] - gen[6:], f, self.stance, float(np.linalg.norm(rhs[:6] - gen[:6])))


def torque_from_eta(
    dyn: ContactDynamics, coords: CoordinateSet, q, v, eta_ddot
) -> tuple[np.ndarray, InverseDynamicsResult]:
    """Eq. 6: joint torques as a function of the operational-space accelerations.

    The coordinate transformation of eq. 4 stacks the coordinates' Jacobian ``J_eta`` over the
    stance's contact Jacobian ``J_c`` (whose frames must not accelerate). The generalized
    acceleration follows from ``T a = [eta_ddot - Jdot_eta v; -Jdot_c v]`` (pseudo-inverse when
    ``T`` is not square, as in the paper), and the torques from inverse dynamics with contacts.

    Args:
        dyn: Contact dynamics of the stance.
        coords: Operational-space coordinates.
        q, v: State.
        eta_ddot: Accelerations of the coordinates, shape ``(coords.dim,)``.

    Returns:
        The generalized acceleration ``a`` (nv,) and the inverse-dynamics result.
    """
    robot = dyn.robot
    q, v = robot.check_q(q), robot.check_v(v)
    eta_ddot = np.asarray(eta_ddot, dtype=float)
    if eta_ddot.shape != (coords.dim,):
        raise ConfigurationError(f"eta_ddot: expected shape ({coords.dim},), got {eta_ddot.shape}")
    j_eta = coords.jacobian(q)
    bias_eta = coords.bias(q, v)
    model, data = robot.model, robot.data
    pin.forwardKinematics(model, data, q, v, np.zeros(robot.nv))
    j_c = dyn.stance.frame_jacobians(robot.work_configuration(q))
    bias_c = np.concatenate(
        [
            pin.getFrameAcceleration(model, data, c.frame_id, pin.ReferenceFrame.LOCAL).vector
            for c in dyn.stance.contacts
        ]
    )
    t = np.vstack([j_eta, j_c])
    rhs = np.concatenate([eta_ddot - bias_eta, -bias_c])
    a = np.linalg.lstsq(t, rhs, rcond=None)[0]
    return a, dyn.inverse_dynamics(q, v, a)
