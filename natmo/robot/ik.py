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
    for it in range(max_iter + 1):
        config = robot.work_configuration(q)
        e = _residual(config, stance, coordinates, targets)
        err = float(np.max(np.abs(e)))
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
        jac = stance.jacobian(config)
        if coordinates is not None:
            jac = np.vstack([jac, coordinates.jacobian(q)])
        d = posture.error(q) if regularize else None
        dq = _step(jac, e, q, lo, hi, damping, metric=metric if regularize else None, d=d)
        n = np.linalg.norm(dq)
        if regularize and err < tol and n < posture.tol:
            return ProjectionResult(q, it, err)
        if regularize and it >= max_iter // 2:  # the posture has had its iterations: meet the stance
            regularize, best, stall = False, np.inf, 0
        if n > max_step:
            dq *= max_step / n
        q = pin.integrate(robot.model, q, dq)
        q[7:] = np.clip(q[7:], lo, hi)
    raise ProjectionError(
        f"projection onto {stance} did not converge: contact error {err:.3g} after {it} iterations "
        f"(tolerance {tol:g}); the stance may be out of reach",
        q=q,
        error=err,
    )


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


def _residual(config: Configuration, stance: Stance, coordinates: CoordinateSet | None, targets) -> np.ndarray:
    """Stacked stance errors and coordinate errors at a configuration."""
    e = stance.error(config)
    if coordinates is None:
        return e
    return np.concatenate([e, coordinates.value(config.q) - targets])


def _step(
    jac: np.ndarray,
    e: np.ndarray,
    q: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    damping: float,
    *,
    metric: np.ndarray | None = None,
    d: np.ndarray | None = None,
) -> np.ndarray:
    """Damped least-norm correction ``dq`` (nv,); joints at a limit that it pushes outward are frozen.

    With ``metric`` (the diagonal W) and ``d`` (a desired step), the step nearest ``d`` in W that
    meets the linearized constraints: ``d + W^-1 J^T (J W^-1 J^T)^-1 (-e - J d)``.
    """
    nv = jac.shape[1]
    damp = (damping + 1e-3 * float(e @ e)) * np.eye(len(e))
    inv_w = np.ones(nv) if metric is None else 1.0 / metric
    want = np.zeros(nv) if d is None else d
    free = np.ones(nv, dtype=bool)
    for _ in range(3):  # second pass with the joints blocked at their limits removed
        wf = inv_w * free  # blocked joints cannot move
        df = want * free
        jw = jac * wf
        dq = df + jw.T @ np.linalg.solve(jw @ jac.T + damp, -e - jac @ df)
        pushing_out = np.zeros(nv, dtype=bool)
        pushing_out[6:] = ((q[7:] <= lo + 1e-12) & (dq[6:] < 0)) | ((q[7:] >= hi - 1e-12) & (dq[6:] > 0))
        if not pushing_out.any():
            break
        free &= ~pushing_out
    return dq
