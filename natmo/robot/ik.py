"""Projection onto a stance: whole-body IK that puts the contact frames where the stance says.

A damped Gauss-Newton (Levenberg-Marquardt) iteration on the stance's SE(3) errors
``log6(T_target^-1 T(q))`` with Pinocchio Jacobians. Each step is the least-norm correction, so
the result stays close to the starting configuration. Joint limits are kept by clamping; a joint
held at its limit is frozen (its column dropped) while the step pushes it outward. Failure is a
:class:`~natmo.errors.ProjectionError`: an unprojected configuration is never returned silently.

With a :class:`Posture`, the projection is regularized: among the configurations on the stance it
converges to the one nearest a nominal posture (an upright base, e.g. half sitting for the joints)
in a weighted metric, instead of the one nearest the start. Each step is then the weighted
least-norm step ``dq = d + W^-1 J^T (J W^-1 J^T)^-1 (-e - J d)`` with ``d`` the posture error, so a
chain of projections (a Plan's transitions, step after step) keeps its posture instead of
accumulating each step's displacement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.errors import ConfigurationError, ProjectionError
from natmo.robot.configuration import base_rotation
from natmo.robot.contacts import FootContact

if TYPE_CHECKING:
    from natmo.robot.configuration import Configuration
    from natmo.robot.contacts import Stance
    from natmo.robot.coordinates import CoordinateSet
    from natmo.robot.model import Robot

__all__ = ["Posture", "ProjectionResult", "project"]


@dataclass(frozen=True)
class ProjectionResult:
    """A configuration on the stance.

    Attributes:
        q: The projected configuration (within joint limits).
        iterations: Gauss-Newton iterations used.
        error: Largest remaining contact error component [m or rad].
    """

    q: np.ndarray
    iterations: int
    error: float


@dataclass(frozen=True)
class Posture:
    """A nominal posture that regularizes :func:`project` (a posture task in the stance's null space).

    Attributes:
        joints: Reference joint angles (n_joints,) [rad].
        joint_weight: Weight of each joint's deviation (scalar or (n_joints,)); 0 leaves it free.
        upright_weight: Weight of the base's orientation error: toward ``rotation``, or when that is
            None toward level (roll and pitch; yaw is free).
        rotation: Reference base orientation (3x3), or None for level.
        base_weight: Weight of the base position (no reference: a small weight makes it cheap to move).
        tol: Converged (with the stance met) when the step is below this norm [rad, m].
    """

    joints: np.ndarray
    joint_weight: np.ndarray | float = 1.0
    upright_weight: float = 10.0
    rotation: np.ndarray | None = None
    base_weight: float = 0.05
    tol: float = 1e-3

    def weights(self, n_joints: int) -> np.ndarray:
        """The metric's diagonal (nv,): base position, base rotation, joints."""
        w = np.empty(6 + n_joints)
        w[:3] = self.base_weight
        w[3:6] = self.upright_weight
        w[6:] = self.joint_weight
        return np.maximum(w, 1e-6)

    def error(self, q: np.ndarray) -> np.ndarray:
        """The tangent step (nv,) from q toward the posture (base: roll and pitch only, in the base frame)."""
        rot = base_rotation(q)
        ref = self.rotation
        if ref is None:
            ref = pin.utils.rotate("z", float(np.arctan2(rot[1, 0], rot[0, 0])))
        d = np.zeros(len(q) - 1)
        d[3:6] = pin.log3(rot.T @ ref)
        d[6:] = self.joints - q[7:]
        return d


#: A regularized step below this norm [rad, m] has reached its fixed point (the posture has had its
#: iterations): with the damping, the posture's pull leaves a stance error ``-damping * multiplier``
#: (~1e-7, above ``tol``) and further regularized iterations move q by less than this, so the
#: projection goes on to meet the stance.
_POSTURE_STILL = 1e-10


def project(
    robot: Robot,
    q0,
    stance: Stance,
    *,
    tol: float = 1e-8,
    max_iter: int = 60,
    damping: float = 1e-8,
    max_step: float = 0.5,
    coordinates: CoordinateSet | None = None,
    targets=None,
    limit_margin: float = 0.0,
    posture: Posture | None = None,
) -> ProjectionResult:
    """Project a configuration onto a stance.

    Args:
        robot: The robot.
        q0: Starting configuration (nq,).
        stance: The stance to satisfy.
        tol: Convergence threshold on every error component [m, rad].
        max_iter: Iteration limit.
        damping: Levenberg-Marquardt damping added to ``J J^T`` (scaled by the squared error).
        max_step: Largest step norm per iteration (trust region) [rad or m].
        coordinates: Optional operational-space coordinates to bring to ``targets`` as well
            (e.g. ``CoordinateSet(robot, [CoM("xy")])`` with the CoM's target); solved together
            with the stance.
        targets: Target values of ``coordinates`` (its ``dim`` entries).
        limit_margin: Keep the joints this far inside their limits [rad] (the planner keeps
            0.01 so that OMPL's projections near a configuration stay within its bounds).
        posture: Regularize toward this nominal posture (see the module doc); None: the
            least-norm projection from q0.

    Raises:
        ConfigurationError: q0 of the wrong size or with NaN.
        ProjectionError: Not converged (the stance is out of reach from q0 or unreachable).
    """
    q = robot.check_q(q0, "q0").copy()
    lo, hi = robot.lower + limit_margin, robot.upper - limit_margin
    q[7:] = np.clip(q[7:], lo, hi)
    targets = _check_targets(coordinates, targets)
    best, stall = np.inf, 0
    posture = _fixed_target(posture, q, stance)
    metric = None if posture is None else posture.weights(robot.n_joints)
    regularize = posture is not None
    system = _System(robot, stance, coordinates, targets, lo, hi, damping, metric)
    config = robot.work_configuration(q)
    for it in range(max_iter + 1):
        if it:
            config.update(q)  # the work configuration, moved: one kinematics pass per iteration
        e = system.residual(config)
        err = float(np.abs(e).max())
        if err < tol and not regularize:
            return ProjectionResult(q, it, err)
        if it == max_iter:
            break
        if err < best * 0.999:
            best, stall = err, 0
        elif not regularize:
            stall += 1
            if stall >= 8:
                break
        jac = system.jacobian(config)
        dq = system.step(jac, e, q, posture.error(q) if regularize else None)
        n = math.sqrt(dq @ dq)
        if regularize and err < tol and n < posture.tol:
            return ProjectionResult(q, it, err)
        if regularize and (it >= max_iter // 2 or n < _POSTURE_STILL):  # the posture is done: meet the stance
            regularize, best, stall = False, np.inf, 0
        if n > max_step:
            dq *= max_step / n
        q = pin.integrate(robot.model, q, dq)
        np.minimum(np.maximum(q[7:], lo, out=q[7:]), hi, out=q[7:])  # np.clip's values, cheaper
    raise ProjectionError(
        f"projection onto {stance} did not converge: contact error {err:.3g} after {it} iterations "
        f"(tolerance {tol:g}); the stance may be out of reach",
        q=q,
        error=err,
    )


class _System:
    """The stacked constraints of one projection (the stance's SE(3) errors, then the coordinates'
    errors), their Jacobian and the damped least-norm step, with the contact frame ids, the
    buffers and the metric resolved once per projection instead of once per iteration."""

    def __init__(self, robot, stance, coordinates, targets, lo, hi, damping, metric):
        self.model = robot.model
        self.contacts = [(c.pose, c.frame_id) for c in stance.contacts]
        self.coordinates, self.targets = coordinates, targets
        self.n_stance = stance.dim
        self.dim = stance.dim + (0 if coordinates is None else coordinates.dim)
        self.nv = robot.nv
        self.lo_limit, self.hi_limit = lo + 1e-12, hi - 1e-12  # a joint this near its limit is at it
        self.damping = damping
        self.metric = metric
        self.inv_w = None if metric is None else 1.0 / metric
        self.relative: list[pin.SE3] = []  # each contact frame's placement in its target's frame

    def residual(self, config: Configuration) -> np.ndarray:
        """Stacked stance errors ``log6(T_target^-1 T(q))`` and coordinate errors at ``config``."""
        model, data = self.model, config.data
        e = np.empty(self.dim)
        rel = self.relative = []
        for i, (pose, fid) in enumerate(self.contacts):
            m = pose.actInv(pin.updateFramePlacement(model, data, fid))
            rel.append(m)
            e[6 * i : 6 * i + 6] = pin.log6(m).vector
        if self.coordinates is not None:
            e[self.n_stance :] = self.coordinates.value_at(config) - self.targets
        return e

    def jacobian(self, config: Configuration) -> np.ndarray:
        """The residual's Jacobian (dim, nv) at the configuration of the last :meth:`residual`."""
        model, data = self.model, config.data
        jac = np.empty((self.dim, self.nv))
        local = pin.ReferenceFrame.LOCAL
        for i, ((_, fid), m) in enumerate(zip(self.contacts, self.relative, strict=True)):
            np.matmul(pin.Jlog6(m), pin.getFrameJacobian(model, data, fid, local), out=jac[6 * i : 6 * i + 6])
        if self.coordinates is not None:
            self.coordinates.jacobian_at(config, out=jac[self.n_stance :])
        return jac

    def step(self, jac: np.ndarray, e: np.ndarray, q: np.ndarray, d: np.ndarray | None) -> np.ndarray:
        """Damped least-norm correction ``dq`` (nv,); joints at a limit that it pushes outward are frozen.

        With the metric (the diagonal W) and ``d`` (a desired step), the step nearest ``d`` in W that
        meets the linearized constraints: ``d + W^-1 J^T (J W^-1 J^T)^-1 (-e - J d)``.
        """
        damp = self.damping + 1e-3 * float(e @ e)
        regularized = d is not None
        inv_w = self.inv_w if regularized else None
        joints = q[7:]
        at_lo, at_hi = joints <= self.lo_limit, joints >= self.hi_limit
        free = None
        for _ in range(3):  # second pass with the joints blocked at their limits removed
            if free is None:  # every joint free: the weights and the desired step as they are
                jw = jac.copy() if inv_w is None else jac * inv_w
                df = d
            else:  # blocked joints cannot move
                jw = jac * (free if inv_w is None else inv_w * free)
                df = None if d is None else d * free
            a = jw @ jac.T
            a.flat[:: len(e) + 1] += damp
            if df is None:
                dq = jw.T @ np.linalg.solve(a, -e)
            else:
                dq = df + jw.T @ np.linalg.solve(a, -e - jac @ df)
            if not (at_lo.any() or at_hi.any()):
                break
            pushing_out = (at_lo & (dq[6:] < 0)) | (at_hi & (dq[6:] > 0))
            if not pushing_out.any():
                break
            if free is None:
                free = np.ones(self.nv)
            free[6:][pushing_out] = 0.0
        return dq


def _fixed_target(posture: Posture | None, q: np.ndarray, stance: Stance) -> Posture | None:
    """The posture with its level base target at a fixed heading (a fixed target converges fast):
    the feet's mean heading in the stance, else the start's."""
    if posture is None or posture.rotation is not None:
        return posture
    feet = [c.pose.rotation for c in stance.contacts if isinstance(c, FootContact)]
    heading = np.sum([r[:2, 0] for r in feet], axis=0) if feet else base_rotation(q)[:2, 0]
    return replace(posture, rotation=pin.utils.rotate("z", float(np.arctan2(heading[1], heading[0]))))


def _check_targets(coordinates: CoordinateSet | None, targets) -> np.ndarray | None:
    if coordinates is None:
        return None
    targets = np.asarray(targets, dtype=float)
    if targets.shape != (coordinates.dim,):
        raise ConfigurationError(f"targets: expected shape ({coordinates.dim},), got {targets.shape}")
    return targets
