"""Static equilibrium of a configuration under a stance, with a margin.

A configuration q is in static equilibrium under a stance when some contact force inside the
friction pyramids and grasp bounds holds it still (``g(q) = [0; tau] + J_c^T G f``) with every
joint torque within its limit. :class:`Equilibrium` answers with a *margin*: the largest ``s``
such that every admissible-force row and every torque limit holds with slack ``s``, each row
measured in its own scale (friction rows in units of the robot's weight, grasp bounds and torque
limits as fractions of the bound). ``margin >= 0`` means in equilibrium; the more negative, the
farther from it. It is the LP ``max s`` (solved as a QP with a small regularization).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.robot.contacts import HandGrasp, Stance
from natmo.robot.qp import StructuredQP

if TYPE_CHECKING:
    from natmo.robot.model import Robot

__all__ = ["Equilibrium", "EquilibriumResult"]

_REG = 1e-5


@dataclass(frozen=True)
class EquilibriumResult:
    """Outcome of an equilibrium test.

    Attributes:
        feasible: ``margin >= 0``.
        margin: Largest uniform slack of the force and torque constraints (see the module doc).
        forces: Contact force variables at the max-margin solution [N].
        tau: Joint torques at that solution [N m].
        limiting: Description of the tightest constraint (``"friction left_foot corner 2"``...).
    """

    feasible: bool
    margin: float
    forces: np.ndarray
    tau: np.ndarray
    limiting: str

    def __bool__(self) -> bool:
        return self.feasible


class Equilibrium:
    """Static-equilibrium test for one stance (structure built once, numbers updated per call).

    Args:
        robot: The robot.
        stance: The stance.
        solver: ``"daqp"`` (default: exact active set, ~2x faster here than OSQP on this LP-like
            problem, whose tightest rows OSQP only meets to its tolerance), ``"osqp"`` or another
            qpsolvers name.
        torque_limits: Include joint torque limits (default True).
    """

    def __init__(self, robot: Robot, stance: Stance, *, solver: str = "daqp", torque_limits: bool = True):
        self.robot = robot
        self.stance = stance
        self.torque_limits = torque_limits
        self.weight = robot.mass * 9.81
        self._g = stance.wrench_map()
        c, lo, hi = self._force_rows = stance.force_rows()
        self._row_label = self._force_labels()
        self._row_scale = np.where(np.isfinite(lo) & np.isfinite(hi), (hi - lo) / 2.0, self.weight)
        # Each admissible-force row l <= c f <= u gives "(u - c f)/scale >= s" and/or
        # "(c f - l)/scale >= s"; with x = f / weight and y = (x, s) these are rows  A y >= lower.
        coefs, lower = [], []
        w = self.weight
        for ci, li, ui, si in zip(c, lo, hi, self._row_scale):
            if np.isfinite(ui):
                coefs.append(np.append(-ci * w / si, -1.0))
                lower.append(-ui / si)
            if np.isfinite(li):
                coefs.append(np.append(ci * w / si, -1.0))
                lower.append(li / si)
        n = stance.n_force
        n_torque = 2 * robot.n_joints if torque_limits else 0
        self._qp = StructuredQP(
            np.eye(n + 1) * _REG,
            np.array(coefs),
            np.array(lower),
            np.full(len(coefs), np.inf),
            n_dynamic=6 + n_torque,
            solver=solver,
        )
        self._n = n
        self._cost = np.zeros(n + 1)
        self._cost[-1] = -1.0

    def _force_labels(self) -> list[str]:
        labels = []
        for ct in self.stance.contacts:
            c, _, _ = ct.force_rows()
            for r in range(c.shape[0]):
                if isinstance(ct, HandGrasp):
                    labels.append(f"grasp bound {ct.name} {'fx fy fz mx my mz'.split()[r]}")
                else:
                    labels.append(f"friction {ct.name} corner {r // 4}")
        return labels

    def check(self, q) -> EquilibriumResult:
        """Test configuration q (at rest) for static equilibrium.

        Raises:
            ConfigurationError: q of the wrong size or with NaN.
        """
        robot = self.robot
        q = robot.check_q(q)
        pin.computeJointJacobians(robot.model, robot.data, q)
        jg = self.stance.frame_jacobians(robot).T @ self._g
        grav = pin.computeGeneralizedGravity(robot.model, robot.data, q)
        n, w = self._n, self.weight
        rows = [np.hstack([jg[:6], np.zeros((6, 1))])]
        lo = [grav[:6] / w]
        hi = [grav[:6] / w]
        if self.torque_limits:
            tl = robot.torque_limit
            b = jg[6:] * w / tl[:, None]  # tau/tl = grav/tl - b x
            g_rel = grav[6:] / tl
            ones = np.ones((robot.n_joints, 1))
            rows += [np.hstack([-b, ones]), np.hstack([b, ones])]  # +-tau/tl + s <= 1
            lo += [np.full(robot.n_joints, -np.inf)] * 2
            hi += [1.0 - g_rel, 1.0 + g_rel]
        y = self._qp.solve(np.vstack(rows), np.concatenate(lo), np.concatenate(hi), self._cost)
        x, s = y[:n], float(y[n])
        f = x * w
        tau = grav[6:] - jg[6:] @ f
        return EquilibriumResult(s >= 0.0, s, f, tau, self._limiting(f, tau))

    def _limiting(self, f: np.ndarray, tau: np.ndarray) -> str:
        c, lo, hi = self._force_rows
        cf = c @ f
        slack = np.minimum(np.where(np.isfinite(hi), hi - cf, np.inf), np.where(np.isfinite(lo), cf - lo, np.inf))
        slack = slack / self._row_scale
        best, label = float(np.min(slack)), self._row_label[int(np.argmin(slack))]
        if self.torque_limits:
            ts = 1.0 - np.abs(tau) / self.robot.torque_limit
            j = int(np.argmin(ts))
            if ts[j] < best:
                label = f"torque {self.robot.joint_names[j]}"
        return label
