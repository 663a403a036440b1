"""The paper's 1-DOF examples (Figs. 3-5): torque minimization with and without gravity.

A rigid rod on one hinge, ``theta = 0`` hanging straight down, moves from ``theta0`` to ``theta1``
(by default from horizontal, 90 deg, to 45 deg) in ``T`` seconds (1 s), starting and ending at
rest. Its path ``theta(t)`` goes through via points (a
clamped cubic spline, :class:`~natmo.primitives.viapoints.ViaPointTrajectory`) and the interior
via points minimize ``integral tau^2 dt`` (eq. 7), with the exact gradient from Pinocchio's RNEA
derivatives. Without gravity the optimum moves straight toward the goal (``theta`` stays between
the two angles); under gravity it does not: the torque is smallest with the arm hanging down, so
the optimal motion first sags toward it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize

from natmo.errors import ConfigError
from natmo.primitives.viapoints import ViaPointTrajectory

__all__ = ["ArmResult", "arm_model", "optimize_arm"]


@dataclass(frozen=True)
class ArmResult:
    """An optimized 1-DOF motion.

    Attributes:
        times: Sample times [s].
        theta: Joint angle at the samples [rad] (0 = hanging down).
        tau: Joint torque at the samples [N m].
        cost: ``integral tau^2 dt`` [N^2 m^2 s].
        overshoot: How far theta leaves the interval between start and goal [rad] (0 = it moves
            straight toward the goal).
        lowest: Smallest |theta| reached [rad] (how close it sags to hanging down).
        iterations: Optimizer iterations.
    """

    times: np.ndarray
    theta: np.ndarray
    tau: np.ndarray
    cost: float
    overshoot: float
    lowest: float
    iterations: int


def arm_model(*, mass: float = 2.0, length: float = 1.0, gravity: bool = True) -> pin.Model:
    """A uniform rod of ``mass`` [kg] and ``length`` [m] on a hinge about y, hanging along -z."""
    model = pin.Model()
    jid = model.addJoint(0, pin.JointModelRY(), pin.SE3.Identity(), "shoulder")
    inertia = pin.Inertia(mass, np.array([0.0, 0.0, -length / 2]), np.diag([mass * length**2 / 12] * 2 + [1e-6]))
    model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
    model.gravity.linear = np.array([0.0, 0.0, -9.81 if gravity else 0.0])
    return model


def optimize_arm(
    *,
    gravity: bool,
    theta0: float = np.pi / 2,
    theta1: float = np.pi / 4,
    duration: float = 1.0,
    n_via: int = 8,
    samples: int = 121,
    mass: float = 2.0,
    length: float = 1.0,
) -> ArmResult:
    """Minimize ``integral tau^2 dt`` over the interior via points of the path theta0 -> theta1.

    Args:
        gravity: Whether gravity acts (Fig. 5) or not (Fig. 4).
        theta0, theta1: Start and goal angles [rad] from hanging down.
        duration: Motion time [s].
        n_via: Via points including both ends.
        samples: Quadrature samples.
        mass, length: The rod [kg, m].
    """
    if n_via < 3:
        raise ConfigError(f"n_via must be >= 3 (at least one interior via point), got {n_via}")
    model = arm_model(mass=mass, length=length, gravity=gravity)
    data = model.createData()
    traj = ViaPointTrajectory(duration, n_via, samples=samples)
    b, bdd = traj.basis, traj.basis_dd
    w = traj.weights
    fixed = np.zeros(n_via)
    fixed[0], fixed[-1] = theta0, theta1
    inner = slice(1, n_via - 1)

    def torque(theta, dtheta, ddtheta):
        tau = np.empty(len(theta))
        dq = np.empty(len(theta))
        da = np.empty(len(theta))
        for j in range(len(theta)):
            args = (model, data, theta[j : j + 1], dtheta[j : j + 1], ddtheta[j : j + 1])
            tau[j] = pin.rnea(*args)[0]
            d_q, _, d_a = pin.computeRNEADerivatives(*args)
            dq[j], da[j] = d_q[0, 0], d_a[0, 0]
        return tau, dq, da

    def cost(x):
        via = fixed.copy()
        via[inner] = x
        theta, dtheta, ddtheta = b @ via, traj.basis_d @ via, bdd @ via
        tau, dq, da = torque(theta, dtheta, ddtheta)
        # d tau_j / d via = dtau/dq B_j + dtau/dv Bd_j + dtau/da Bdd_j; the velocity term is zero
        # for a single hinge (no Coriolis), which computeRNEADerivatives confirms.
        grad = 2 * ((w * tau * dq) @ b + (w * tau * da) @ bdd)
        return float(w @ tau**2), grad[inner]

    x0 = np.linspace(theta0, theta1, n_via)[inner]
    res = minimize(cost, x0, jac=True, method="BFGS", options={"gtol": 1e-8, "maxiter": 500})
    via = fixed.copy()
    via[inner] = res.x
    theta = b @ via
    tau, _, _ = torque(theta, traj.basis_d @ via, bdd @ via)
    lo, hi = min(theta0, theta1), max(theta0, theta1)
    overshoot = float(max(lo - theta.min(), theta.max() - hi, 0.0))
    return ArmResult(traj.times, theta, tau, float(w @ tau**2), overshoot, float(np.abs(theta).min()), int(res.nit))
