"""A stance as an OMPL constrained state space.

The ambient space is R^n with ``x = (p, r, theta)``: base position ``p`` [m] (world frame), base
orientation as a rotation vector ``r`` [rad] (``R = exp(r)``) and the joint angles ``theta``
[rad], ``n = 6 + n_joints``. The stance's constraint is :meth:`natmo.robot.Stance.error` (stacked
``log6`` contact errors) as a Python :class:`ompl.base.Constraint`; its Jacobian is
:meth:`natmo.robot.Stance.jacobian` (with respect to Pinocchio's tangent ``v``) times the chain
rule ``dv/dx = blockdiag(R^T, Jr(r), I)``: Pinocchio's free-flyer tangent is ``(R^T p_dot,
omega_local)`` and ``omega_local = Jr(r) r_dot`` with ``Jr`` the right Jacobian of SO(3)
(``pin.Jexp3``).

:class:`StanceSpace` wraps the :class:`ompl.base.ProjectedStateSpace` and its
:class:`ompl.base.ConstrainedSpaceInformation` and converts between OMPL states, ambient vectors
and Pinocchio configurations.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import ompl.base as ob

if TYPE_CHECKING:
    from natmo.robot.contacts import Stance
    from natmo.robot.model import Robot

from natmo.errors import ConfigurationError
from natmo.robot.configuration import Configuration, q_from_x, tangent_map

__all__ = ["StanceConstraint", "StanceSpace"]


class StanceConstraint(ob.Constraint):
    """The stance's contact constraint on the ambient space (OMPL callback).

    Args:
        robot: The robot.
        stance: The stance to hold.
        tolerance: Projection tolerance on the constraint's norm [m, rad].
        max_iterations: Newton iterations per projection.
    """

    def __init__(self, robot: Robot, stance: Stance, *, tolerance: float = 1e-6, max_iterations: int = 50):
        super().__init__(robot.nv, stance.dim, tolerance)
        self.setMaxIterations(max_iterations)
        self.robot = robot
        self.stance = stance
        self._config = Configuration(robot)  # own Pinocchio data: validity checks may run in between
        self._key: bytes | None = None
        self.calls = 0

    def _configuration(self, x) -> Configuration | None:
        """The configuration of ambient point ``x`` (kinematics rerun only for a new ``x``); None if not finite."""
        key = np.asarray(x).tobytes()
        if key != self._key:
            try:
                self._config.update(q_from_x(x))
            except ConfigurationError:  # OMPL's Newton iteration diverged
                self._key = None
                return None
            self._key = key
        return self._config

    def function(self, x, out) -> None:
        """Stacked contact errors at ambient point ``x`` written into ``out`` (NaN at a non-finite ``x``)."""
        self.calls += 1
        config = self._configuration(x)
        out[:] = np.nan if config is None else self.stance.error(config)

    def jacobian(self, x, out) -> None:
        """Jacobian of :meth:`function` with respect to ``x`` written into ``out`` (NaN at a non-finite ``x``)."""
        config = self._configuration(x)
        out[:, :] = np.nan if config is None else self.stance.jacobian(config) @ tangent_map(np.asarray(x))

    def error(self, q: np.ndarray) -> float:
        """Largest contact error component of a Pinocchio configuration [m or rad]."""
        self._key = None  # the configuration moves to q
        return float(np.max(np.abs(self.stance.error(self._config.update(q)))))


class StanceSpace:
    """The OMPL constrained space of one stance.

    Args:
        robot: The robot.
        stance: The stance.
        base_box: ``(low, high)`` world-frame bounds of the base position [m], shape ``(3,)`` each.
        tolerance: Constraint tolerance [m, rad].
        delta: Step of OMPL's geodesic walks on the manifold (ambient units).

    Attributes:
        constraint: The :class:`StanceConstraint`.
        ambient: The ambient :class:`ompl.base.RealVectorStateSpace`.
        space: The :class:`ompl.base.ProjectedStateSpace`.
        si: The :class:`ompl.base.ConstrainedSpaceInformation`.
        low, high: Ambient bounds.
    """

    def __init__(
        self,
        robot: Robot,
        stance: Stance,
        *,
        base_box: tuple[np.ndarray, np.ndarray],
        tolerance: float = 1e-6,
        delta: float = 0.05,
    ):
        n = robot.nv
        self.robot = robot
        self.stance = stance
        self.low = np.concatenate([base_box[0], np.full(3, -np.pi), robot.lower])
        self.high = np.concatenate([base_box[1], np.full(3, np.pi), robot.upper])
        self.ambient = ob.RealVectorStateSpace(n)
        bounds = ob.RealVectorBounds(n)
        for i in range(n):
            bounds.setLow(i, float(self.low[i]))
            bounds.setHigh(i, float(self.high[i]))
        self.ambient.setBounds(bounds)
        self._bounds = bounds
        self.constraint = StanceConstraint(robot, stance, tolerance=tolerance)
        self.space = ob.ProjectedStateSpace(self.ambient, self.constraint)
        self.space.setDelta(delta)
        self.si = ob.ConstrainedSpaceInformation(self.space)
        self._n = n
        self._scratch = np.empty(n)

    def state(self, x: np.ndarray):
        """A new OMPL state holding ambient vector ``x``."""
        s = self.space.allocState()
        s.copy([float(v) for v in x])
        return s

    def x(self, state) -> np.ndarray:
        """Ambient vector of an OMPL state."""
        return np.array([state[i] for i in range(self._n)])

    def q(self, state) -> np.ndarray:
        """Pinocchio configuration of an OMPL state."""
        return q_from_x(self.x(state))

    def project(self, x: np.ndarray) -> np.ndarray | None:
        """Project an ambient vector onto the stance with OMPL's Newton projection (None if it fails).

        The result lies within the ambient bounds (joint limits): a projection that leaves them is
        clipped and projected again, up to three times.
        """
        y = np.ascontiguousarray(np.clip(x, self.low, self.high), dtype=float)
        for _ in range(3):  # a projection that leaves the bounds is clipped and projected again
            ok = self.constraint.project(y)
            if not ok or not np.all(np.isfinite(y)):
                return None
            if np.all(y >= self.low - 1e-9) and np.all(y <= self.high + 1e-9):
                return y
            y = np.ascontiguousarray(np.clip(y, self.low, self.high))
        return None

    def interpolate(self, a, b, t: float):
        """OMPL's geodesic interpolation on the manifold between states ``a`` and ``b`` (new state)."""
        out = self.space.allocState()
        self.space.interpolate(a, b, float(t), out)
        return out

    def clear(self) -> None:
        """Release OMPL objects held by this space."""
        self.space.clear()
