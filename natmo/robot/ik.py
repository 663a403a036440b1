"""Projection onto a stance: whole-body IK that puts the contact frames where the stance says.

A damped Gauss-Newton (Levenberg-Marquardt) iteration on the stance's SE(3) errors
``log6(T_target^-1 T(q))`` with Pinocchio Jacobians. Each step is the least-norm correction, so
the result stays close to the starting configuration. Joint limits are kept by clamping; a joint
held at its limit is frozen (its column dropped) while the step pushes it outward. Failure is a
:class:`~natmo.errors.ProjectionError`: an unprojected configuration is never returned silently.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.errors import ConfigurationError, ProjectionError

if TYPE_CHECKING:
    from natmo.robot.configuration import Configuration
    from natmo.robot.contacts import Stance
    from natmo.robot.coordinates import CoordinateSet
    from natmo.robot.model import Robot

__all__ = ["ProjectionResult", "project"]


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

    Raises:
        ConfigurationError: q0 of the wrong size or with NaN.
        ProjectionError: Not converged (the stance is out of reach from q0 or unreachable).
    """
    q = robot.check_q(q0, "q0").copy()
    lo, hi = robot.lower + limit_margin, robot.upper - limit_margin
    q[7:] = np.clip(q[7:], lo, hi)
    targets = _check_targets(coordinates, targets)
    best, stall = np.inf, 0
    for it in range(max_iter + 1):
        config = robot.work_configuration(q)
        e = _residual(config, stance, coordinates, targets)
        err = float(np.max(np.abs(e)))
        if err < tol:
            return ProjectionResult(q, it, err)
        if it == max_iter:
            break
        if err < best * 0.999:
            best, stall = err, 0
        else:
            stall += 1
            if stall >= 8:
                break
        jac = stance.jacobian(config)
        if coordinates is not None:
            jac = np.vstack([jac, coordinates.jacobian(q)])
        dq = _step(jac, e, q, lo, hi, damping)
        n = np.linalg.norm(dq)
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


def _step(jac: np.ndarray, e: np.ndarray, q: np.ndarray, lo: np.ndarray, hi: np.ndarray, damping: float) -> np.ndarray:
    """Damped least-norm correction ``dq`` (nv,); joints at a limit that it pushes outward are frozen."""
    nv = jac.shape[1]
    damp = (damping + 1e-3 * float(e @ e)) * np.eye(len(e))
    free = np.ones(nv, dtype=bool)
    for _ in range(3):  # second pass with the joints blocked at their limits removed
        jf = jac * free  # columns of blocked joints zeroed
        dq = -jf.T @ np.linalg.solve(jf @ jf.T + damp, e)
        pushing_out = np.zeros(nv, dtype=bool)
        pushing_out[6:] = ((q[7:] <= lo + 1e-12) & (dq[6:] < 0)) | ((q[7:] >= hi - 1e-12) & (dq[6:] > 0))
        if not pushing_out.any():
            break
        free &= ~pushing_out
    return dq
