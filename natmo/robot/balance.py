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

from dataclasses import dataclass, field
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
    """

    feasible: bool
    margin: float
    forces: np.ndarray
    tau: np.ndarray
    test: Equilibrium = field(repr=False, compare=False)

    def __bool__(self) -> bool:
        return self.feasible

    @property
    def limiting(self) -> str:
        """The tightest constraint (``"friction left_foot corner 2"``, ``"torque RLEG_JOINT3"``...)."""
        return self.test._limiting(self.forces, self.tau)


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
        for ci, li, ui, si in zip(c, lo, hi, self._row_scale, strict=True):
            if np.isfinite(ui):
                coefs.append(np.append(-ci * w / si, -1.0))
                lower.append(-ui / si)
            if np.isfinite(li):
                coefs.append(np.append(ci * w / si, -1.0))
                lower.append(li / si)
        n = stance.n_force
        # Only joints on a chain from the base to a contact feel the contact forces; the others'
        # torque is their gravity torque alone, and they bound s through one row.
        chains = set()
        for ct in stance.contacts:
            chains.update(robot.model.supports[robot.model.frames[ct.frame_id].parentJoint])
        self._coupled = np.array(sorted(j - 2 for j in chains if j >= 2), dtype=int)
        self._uncoupled = np.setdiff1d(np.arange(robot.n_joints), self._coupled)
        n_torque = 2 * len(self._coupled) + 1 if torque_limits else 0
        self._qp = StructuredQP(
            np.eye(n + 1) * _REG,
            np.array(coefs),
            np.array(lower),
            np.full(len(coefs), np.inf),
            n_dynamic=6 + n_torque,
            n_equality=6,
            solver=solver,
        )
        self._n = n
        self._cost = np.zeros(n + 1)
        self._cost[-1] = -1.0
        # Dynamic rows, laid out once: 6 base-balance equalities, then +-tau/tl + s <= 1 for the
        # coupled joints, then s <= s_max for the uncoupled ones.
        self._rows = np.zeros((6 + n_torque, n + 1))
        self._lo_dyn = np.full(6 + n_torque, -np.inf)
        self._hi_dyn = np.zeros(6 + n_torque)
        if torque_limits:
            self._rows[6:, n] = 1.0
            self._tl = robot.torque_limit[self._coupled]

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
        jg = self.stance.frame_jacobians(robot.work_configuration(q)).T @ self._g
        grav = pin.computeGeneralizedGravity(robot.model, robot.data, q)
        n, w, k = self._n, self.weight, len(self._coupled)
        rows, lo, hi = self._rows, self._lo_dyn, self._hi_dyn
        rows[:6, :n] = jg[:6]
        lo[:6] = hi[:6] = grav[:6] / w
        if self.torque_limits:
            cj, tl = self._coupled, self._tl
            b = jg[6 + cj] * (w / tl[:, None])  # tau/tl = grav/tl - b x on the coupled joints
            rows[6 : 6 + k, :n] = -b
            rows[6 + k : 6 + 2 * k, :n] = b
            g_rel = grav[6 + cj] / tl
            hi[6 : 6 + k] = 1.0 - g_rel
            hi[6 + k : 6 + 2 * k] = 1.0 + g_rel
            g_unc = grav[6 + self._uncoupled] / robot.torque_limit[self._uncoupled]
            hi[-1] = 1.0 - np.abs(g_unc).max(initial=0.0)
        y = self._qp.solve(rows, lo, hi, self._cost)
        x, s = y[:n], float(y[n])
        f = x * w
        tau = grav[6:] - jg[6:] @ f
        return EquilibriumResult(s >= 0.0, s, f, tau, self)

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
