"""Trajectory optimization over via points (paper section III-B-1, eqs. 7-9).

The optimized coordinates ``eta2(t)`` go through via points (:mod:`natmo.primitives.viapoints`);
the fixed ones ``eta1`` keep their initial values; together with the stance they determine the
configuration at every sample time by projection (whole-body IK on the square system of eq. 4),
the velocity by ``v = T^-1 [eta_dot; 0]`` and the acceleration by
``a = T^-1 ([eta_ddot; 0] - [Jdot_eta v; Jdot_c v])``. The objectives are

* ``"torque"``: ``integral tau^T tau dt`` (eq. 7), tau from inverse dynamics with the contact QP;
* ``"torque_gc"``: the gravity-compensated form, ``tau(q, v, a) - tau(q, 0, 0)``;
* ``"os_accel"``: ``integral eta2_ddot^T eta2_ddot dt`` (eq. 8), the operational-space accelerations;
* ``"joint_accel"``: ``integral (xi_b_ddot^T xi_b_ddot + q_ddot^T q_ddot) dt`` (eq. 9), i.e. the
  whole tangent acceleration ``a`` (base then joints),

subject to the stance (by construction), joint limits at every sample (smooth minimum of the
margins, one pair of inequalities per joint) and balance (the contact QP must be feasible at every
sample; checked on the result). The SQP method is scipy's SLSQP.

Gradients. ``eta2``, ``eta2_dot`` and ``eta2_ddot`` at a sample are linear in the via points
(exact spline basis), and a sample's residual depends only on those 3 x dim(eta2) local values.
Its derivatives along them are taken by forward differences *at the sample*: along
``eta2`` the configuration moves by ``dq = T^-1[:, eta2] d eta2`` (exact to first order on the
constraint, so no IK is re-solved), along the rates only v or a change. The gradient is then
chained through the basis. A gradient costs 3 dim(eta2) cheap sample evaluations per sample
instead of an IK-solved trajectory per variable; the tests compare it with whole-problem finite
differences.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize

from natmo.errors import ConfigError, InfeasibleError, ProjectionError
from natmo.primitives.viapoints import ViaPointTrajectory
from natmo.robot import ContactDynamics, project

if TYPE_CHECKING:
    from natmo.robot import CoordinateSet, Robot, Stance

__all__ = ["OBJECTIVES", "TrajectoryProblem", "TrajectoryResult", "TrajectoryOptimizer", "Evaluation"]

OBJECTIVES = ("torque", "torque_gc", "os_accel", "joint_accel")
_SOFTMIN = 200.0  # 1/rad: smoothing of the minimum joint-limit margin over the samples


@dataclass
class TrajectoryProblem:
    """A trajectory-optimization primitive.

    Attributes:
        robot: The robot.
        stance: Contacts held throughout.
        coords: Coordinates; ``coords.eta2`` are optimized, ``coords.eta1`` held at their initial values.
        q0: Initial configuration (on the stance).
        end: Given final values of some ``eta2`` coordinates (name -> value); the other final
            values are optimized too.
        duration: T [s].
        n_via: Via points including both ends.
        samples: Quadrature samples.
    """

    robot: Robot
    stance: Stance
    coords: CoordinateSet
    q0: np.ndarray
    end: dict[str, float]
    duration: float = 2.0
    n_via: int = 5
    samples: int = 25

    def __post_init__(self):
        unknown = [n for n in self.end if n not in self.coords.names]
        if unknown:
            raise ConfigError(f"end: unknown coordinate(s) {unknown}; the coordinates are {list(self.coords.names)}")
        in_eta1 = [n for n in self.end if self.coords.indices([n])[0] in set(self.coords.eta1.tolist())]
        if in_eta1:
            raise ConfigError(f"end: {in_eta1} are fixed coordinates (eta1); only eta2 coordinates take final values")
        if self.coords.dim + self.stance.dim != self.robot.nv:
            raise ConfigError(
                f"coordinates ({self.coords.dim}) and stance ({self.stance.dim}) must determine all {self.robot.nv} "
                "velocities (eq. 4 square)"
            )


@dataclass
class Evaluation:
    """One evaluation of a trajectory's variables (:meth:`TrajectoryOptimizer.evaluate`).

    Attributes:
        q, v, a: Configurations, velocities and accelerations of the samples, ``(samples, nq|nv)``.
        tau: Joint torques of the samples (NaN for the joint-acceleration objective, which skips
            inverse dynamics).
        eta: Operational coordinates of the samples; via: the via points of the optimized ones.
        cost: The objective's value; grad: its gradient over the variables (None if not asked).
        balanced: Every sample's contact forces were feasible.
        cons, cons_grad: Smooth joint-limit margins (>= 0 is feasible) and their Jacobian.
    """

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    eta: np.ndarray
    via: np.ndarray
    cost: float
    grad: np.ndarray | None
    balanced: bool
    cons: np.ndarray
    cons_grad: np.ndarray


@dataclass
class _Samples:
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    resid: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    gamma: np.ndarray
    dq2: np.ndarray
    balanced: bool = True


@dataclass
class TrajectoryResult:
    """An optimized trajectory, its costs under every objective, and solver statistics."""

    objective: str
    times: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    eta: np.ndarray
    via: np.ndarray
    costs: dict[str, float]
    success: bool
    message: str
    iterations: int
    evaluations: int
    seconds: float
    balanced: bool
    min_joint_margin: float = float("nan")


class TrajectoryOptimizer:
    """Evaluates and optimizes a :class:`TrajectoryProblem` under one of :data:`OBJECTIVES`.

    Raises:
        ConfigError: Unknown objective.
    """

    def __init__(self, problem: TrajectoryProblem, *, objective: str = "os_accel", solver: str = "osqp"):
        if objective not in OBJECTIVES:
            raise ConfigError(f"unknown objective {objective!r}; choose one of {list(OBJECTIVES)}")
        self.p = problem
        self.objective = objective
        self.robot = problem.robot
        self.traj = ViaPointTrajectory(problem.duration, problem.n_via, samples=problem.samples)
        self.dyn = ContactDynamics(problem.robot, problem.stance, solver=solver)
        self.data = problem.robot.model.createData()  # the samples' kinematics (eta's bias, contact accelerations)
        self.config = problem.robot.configuration()  # the contacts' Jacobians of T(q) (eq. 4)
        c = problem.coords
        self.eta_start = c.value(problem.q0)
        self.idx2 = c.eta2
        n2 = len(self.idx2)
        self.n2 = n2
        # Variable layout: interior via points (all eta2), then the free final values.
        names2 = [c.names[i] for i in self.idx2]
        self.end_fixed = np.array([n in problem.end for n in names2])
        self.end_values = np.array([problem.end.get(n, 0.0) for n in names2])
        self.n_vars = (problem.n_via - 2) * n2 + int((~self.end_fixed).sum())
        # Coordinates that are joint angles are bounded by the joint's range.
        lo2, hi2 = np.full(n2, -np.inf), np.full(n2, np.inf)
        for i, name in enumerate(names2):
            if name in problem.robot.joint_names:
                k = problem.robot.joint_index(name)
                lo2[i], hi2[i] = problem.robot.lower[k], problem.robot.upper[k]
        self._lo2, self._hi2 = lo2, hi2
        lo_v = np.concatenate([np.tile(lo2, problem.n_via - 2), lo2[~self.end_fixed]])
        hi_v = np.concatenate([np.tile(hi2, problem.n_via - 2), hi2[~self.end_fixed]])
        self.bounds = [
            (None if np.isinf(a) else a, None if np.isinf(b) else b) for a, b in zip(lo_v, hi_v, strict=True)
        ]
        self._q_cache = [problem.q0.copy() for _ in range(problem.samples)]
        self._memo: tuple[bytes, Evaluation] | None = None
        self.evaluations = 0

    # ---------------------------------------------------------------- variables
    def via_points(self, x: np.ndarray) -> np.ndarray:
        """Via points of eta2, shape ``(n_via, n2)``, from the variable vector."""
        m, n2 = self.p.n_via, self.n2
        via = np.empty((m, n2))
        via[0] = self.eta_start[self.idx2]
        k = (m - 2) * n2
        via[1:-1] = x[:k].reshape(m - 2, n2)
        via[-1] = self.end_values
        via[-1, ~self.end_fixed] = x[k:]
        return via

    def initial_guess(self, q_end: np.ndarray) -> np.ndarray:
        """Variables for the straight interpolation in eta2 from the start to the posture ``q_end``."""
        e_end = self.p.coords.value(q_end)[self.idx2]
        e_end[self.end_fixed] = self.end_values[self.end_fixed]
        s = np.linspace(0.0, 1.0, self.p.n_via)[:, None]
        via = (1 - s) * self.eta_start[self.idx2] + s * e_end
        return np.concatenate([via[1:-1].ravel(), via[-1, ~self.end_fixed]])

    def _grad_from_via(self, g_via: np.ndarray) -> np.ndarray:
        k = (self.p.n_via - 2) * self.n2
        out = np.empty(self.n_vars)
        out[:k] = g_via[1:-1].ravel()
        out[k:] = g_via[-1, ~self.end_fixed]
        return out

    # ---------------------------------------------------------------- evaluation
    def evaluate(self, x: np.ndarray, *, gradient: bool = True, dynamics: bool = True) -> Evaluation:
        """Sample the trajectory of variables x: q, v, a, tau, the objective, constraints, gradients.

        Args:
            x: The variables.
            gradient: Also compute the objective's gradient (:attr:`Evaluation.grad`); without it,
                only values.
            dynamics: Also the samples' velocities, accelerations and torques (``v``, ``a``, ``tau``,
                ``balanced``). Without them (the operational-space acceleration objective only: its
                cost, gradient and joint-limit constraints need the samples' q and ``T^-1``), they
                are NaN and ``balanced`` True until an evaluation of the same x that asks for them
                fills them in, from the same q.

        Raises:
            ProjectionError: A sample's coordinates are out of reach.
        """
        key = np.asarray(x, dtype=float).tobytes()
        light = not dynamics and self.objective == "os_accel"
        if self._memo is not None and self._memo[0] == key and (self._memo[1].grad is not None or not gradient):
            if not (light or self._memo[2]):
                self._memo = (key, _with_dynamics(self, self._memo[1]), True)
            return self._memo[1]
        self.evaluations += 1
        p, traj = self.p, self.traj
        via = self.via_points(np.asarray(x, dtype=float))
        e2, e2d, e2dd = traj.evaluate(via)
        eta = np.tile(self.eta_start, (p.samples, 1))
        eta[:, self.idx2] = np.clip(e2, self._lo2, self._hi2)  # the spline may overshoot a joint's range
        need_grad = gradient and self.objective != "os_accel"
        s = self._sample_all(eta, e2d, e2dd, need_grad, dynamics=not light)
        w = traj.weights
        if self.objective == "os_accel":
            cost = float(w @ np.sum(e2dd**2, axis=1))
            g_via = 2 * traj.basis_dd.T @ (w[:, None] * e2dd)
        else:
            cost = float(w @ np.sum(s.resid**2, axis=1))
            wa = 2 * w[:, None]
            g_via = traj.basis.T @ (wa * s.alpha) + traj.basis_d.T @ (wa * s.beta) + traj.basis_dd.T @ (wa * s.gamma)
        cons, cons_grad = _limit_margins(self.robot, self.traj.basis, self._grad_from_via, s.q, s.dq2)
        out = Evaluation(
            q=s.q,
            v=s.v,
            a=s.a,
            tau=s.tau,
            eta=eta,
            via=via,
            cost=cost,
            grad=self._grad_from_via(g_via) if (need_grad or self.objective == "os_accel") else None,
            balanced=s.balanced,
            cons=cons,
            cons_grad=cons_grad,
        )
        self._memo = (key, out, not light)
        return out

    def _sample_all(
        self, eta: np.ndarray, e2d: np.ndarray, e2dd: np.ndarray, need_grad: bool, *, dynamics: bool = True
    ) -> _Samples:
        """Every sample of the trajectory: projected q, v, a, tau, residuals and their derivatives
        (without ``dynamics``: q and ``T^-1``'s columns only, v, a and tau NaN)."""
        robot, n = self.robot, self.p.samples
        s = _Samples(
            q=np.empty((n, robot.nq)),
            v=np.empty((n, robot.nv)),
            a=np.empty((n, robot.nv)),
            tau=np.zeros((n, robot.n_joints)),
            resid=np.zeros((n, 0)),
            alpha=np.zeros((n, self.n2)),
            beta=np.zeros((n, self.n2)),
            gamma=np.zeros((n, self.n2)),
            dq2=np.empty((n, robot.nv, self.n2)),  # dq_j / d eta2_j (tangent)
        )
        resid = []
        for j in range(n):
            s.q[j] = self._project(j, eta[j], s.q[j - 1] if j else self.p.q0)
            self._q_cache[j] = s.q[j]
            if not dynamics:
                s.dq2[j] = _inverse_map(self.p, s.q[j], self.config)[:, self.idx2]
                s.v[j] = s.a[j] = s.tau[j] = np.nan
                continue
            sample = self._sample(s.q[j], e2d[j], e2dd[j])
            s.v[j], s.a[j], s.tau[j], s.dq2[j] = sample["v"], sample["a"], sample["tau"], sample["e2cols"]
            s.balanced &= sample["balanced"]
            if self.objective != "os_accel":
                resid.append(sample["r"])
            if need_grad:
                s.alpha[j], s.beta[j], s.gamma[j] = _residual_derivatives(
                    self._sample, self.robot.model, self.n2, s.q[j], e2d[j], e2dd[j], sample
                )
        if resid:
            s.resid = np.array(resid)
        return s

    def _project(self, j: int, target: np.ndarray, neighbour: np.ndarray) -> np.ndarray:
        """Configuration of sample j: IK warm-started from its last solution, else from its neighbour."""
        robot, p = self.robot, self.p
        try:
            return project(robot, self._q_cache[j], p.stance, coordinates=p.coords, targets=target, tol=1e-9).q
        except ProjectionError:
            return project(robot, neighbour, p.stance, coordinates=p.coords, targets=target, tol=1e-9).q

    def _sample(self, q: np.ndarray, e2d: np.ndarray, e2dd: np.ndarray, *, u: np.ndarray | None = None) -> dict:
        """One sample: velocity, acceleration, torque and the objective's residual at q.

        Args:
            q: Configuration (on the stance, at the sample's eta).
            e2d, e2dd: eta2's velocity and acceleration at the sample.
            u: ``T(q)^-1`` if already known for this q.
        """
        robot, model, data, p = self.robot, self.robot.model, self.data, self.p
        coords = p.coords
        if u is None:
            u = _inverse_map(p, q, self.config)
        ed = np.zeros(coords.dim)
        ed[self.idx2] = e2d
        v = u[:, : coords.dim] @ ed
        bias_eta = coords.bias(q, v, data)  # runs forward kinematics with (q, v, 0) in this optimizer's data
        local = pin.ReferenceFrame.LOCAL
        bias_c = np.concatenate(
            [pin.getFrameAcceleration(model, data, c.frame_id, local).vector for c in p.stance.contacts]
        )
        edd = np.zeros(coords.dim)
        edd[self.idx2] = e2dd
        a = u @ np.concatenate([edd - bias_eta, -bias_c])
        balanced = True
        if self.objective == "joint_accel":
            tau, r = np.full(robot.n_joints, np.nan), a
        else:
            try:
                tau = self.dyn.inverse_dynamics(q, v, a).tau
            except InfeasibleError:
                balanced, tau = False, np.full(robot.n_joints, np.nan)
            r = tau
            if self.objective == "torque_gc":
                z = np.zeros(robot.nv)
                r = tau - self.dyn.inverse_dynamics(q, z, z).tau
        return {"v": v, "a": a, "tau": tau, "r": r, "u": u, "e2cols": u[:, self.idx2], "balanced": balanced}

    # ---------------------------------------------------------------- optimization
    def solve(self, x0: np.ndarray, *, maxiter: int = 100, ftol: float = 1e-6, callback=None) -> TrajectoryResult:
        """Run SLSQP from x0 and return the optimized trajectory."""
        t0 = time.perf_counter()
        scale = max(self.evaluate(x0, gradient=False, dynamics=False).cost, 1e-12)
        last_good = {"x": np.asarray(x0, dtype=float)}

        def fun(x):
            try:
                ev = self.evaluate(x, gradient=False, dynamics=False)
            except ProjectionError:
                return 1e3  # out of reach: a barrier SLSQP's line search backs off from
            last_good["x"] = x
            return ev.cost / scale

        def jac(x):
            try:
                return self.evaluate(x, dynamics=False).grad / scale
            except ProjectionError:
                return np.zeros(self.n_vars)

        def cons(x):
            try:
                return self.evaluate(x, gradient=False, dynamics=False).cons
            except ProjectionError:
                return -np.ones(2 * self.robot.n_joints)

        def cons_jac(x):
            try:
                return self.evaluate(x, gradient=False, dynamics=False).cons_grad
            except ProjectionError:
                return np.zeros((2 * self.robot.n_joints, self.n_vars))

        res = minimize(
            fun,
            x0,
            jac=jac,
            method="SLSQP",
            bounds=self.bounds,
            constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
            options={"maxiter": maxiter, "ftol": ftol},
            callback=callback,
        )
        x = res.x
        try:
            ev = self.evaluate(x, gradient=False)
        except ProjectionError:
            x = last_good["x"]
            ev = self.evaluate(x, gradient=False)
        if np.isnan(ev.tau).any():  # the joint-acceleration objective skips inverse dynamics
            tau, balanced = _torques(self.dyn, self.robot.n_joints, ev)
            ev = replace(ev, tau=tau, balanced=balanced)
        return TrajectoryResult(
            objective=self.objective,
            times=self.traj.times,
            q=ev.q,
            v=ev.v,
            a=ev.a,
            tau=ev.tau,
            eta=ev.eta,
            via=ev.via,
            costs=self.costs(ev),
            success=bool(res.success),
            message=str(res.message),
            iterations=int(res.nit),
            evaluations=self.evaluations,
            seconds=time.perf_counter() - t0,
            balanced=ev.balanced,
            min_joint_margin=float(ev.cons.min()),
        )

    def costs(self, ev: Evaluation) -> dict[str, float]:
        """Every objective's value on an evaluated trajectory (to compare the optima)."""
        w = self.traj.weights
        z = np.zeros(self.robot.nv)
        if np.isnan(ev.tau).any():
            ev = replace(ev, tau=_torques(self.dyn, self.robot.n_joints, ev)[0])
        tau_static = np.array([self.dyn.inverse_dynamics(q, z, z).tau for q in ev.q])
        e2dd = self.traj.basis_dd @ ev.via
        return {
            "torque": float(w @ np.sum(ev.tau**2, axis=1)),
            "torque_gc": float(w @ np.sum((ev.tau - tau_static) ** 2, axis=1)),
            "os_accel": float(w @ np.sum(e2dd**2, axis=1)),
            "joint_accel": float(w @ np.sum(ev.a**2, axis=1)),
        }


# ---------------------------------------------------------------- the optimizer's helpers
def _inverse_map(p: TrajectoryProblem, q: np.ndarray, config) -> np.ndarray:
    """``T(q)^-1`` (eq. 4: the coordinates' and the contacts' Jacobians stacked), shape (nv, nv);
    the contacts' Jacobians from ``config`` (the optimizer's Configuration), moved to q."""
    t = np.vstack([p.coords.jacobian(q), p.stance.frame_jacobians(config.update(q))])
    return np.linalg.inv(t)


def _with_dynamics(opt: TrajectoryOptimizer, ev: Evaluation) -> Evaluation:
    """An evaluation made without dynamics, with its samples' v, a, tau and balance (from its q)."""
    _, e2d, e2dd = opt.traj.evaluate(ev.via)
    v, a, tau, balanced = np.empty_like(ev.v), np.empty_like(ev.a), np.empty_like(ev.tau), True
    for j, q in enumerate(ev.q):
        opt.robot.work_configuration(q)  # as after sample j's projection
        sample = opt._sample(q, e2d[j], e2dd[j])
        v[j], a[j], tau[j] = sample["v"], sample["a"], sample["tau"]
        balanced &= sample["balanced"]
    return replace(ev, v=v, a=a, tau=tau, balanced=balanced)


def _residual_derivatives(
    sample_at, model, n2: int, q, e2d, e2dd, sample: dict
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``r . dr/d(eta2, eta2_dot, eta2_ddot)`` of one sample's residual ``r`` (``sample_at``:
    :class:`TrajectoryOptimizer`'s sampling of ``(q, e2d, e2dd, u=...)``, ``model`` the robot's).

    Forward differences along the sample's own eta2, eta2_dot and eta2_ddot; the q direction
    moves along ``dq = T^-1[:, eta2] d eta2``, which stays on the constraint to first order, so
    no IK is needed.
    """
    h, r = 1e-6, sample["r"]
    alpha, beta, gamma = np.zeros(n2), np.zeros(n2), np.zeros(n2)
    for c in range(n2):
        rq = sample_at(pin.integrate(model, q, sample["e2cols"][:, c] * h), e2d, e2dd)["r"]
        ed = e2d.copy()
        ed[c] += h
        rv = sample_at(q, ed, e2dd, u=sample["u"])["r"]
        edd = e2dd.copy()
        edd[c] += h
        ra = sample_at(q, e2d, edd, u=sample["u"])["r"]
        alpha[c], beta[c], gamma[c] = r @ (rq - r) / h, r @ (rv - r) / h, r @ (ra - r) / h
    return alpha, beta, gamma


def _limit_margins(robot, basis, grad_from_via, q: np.ndarray, dq2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint-limit margins (smooth minimum over the samples, per joint and side) and their gradients
    (``basis``: the trajectory's sample basis; ``grad_from_via``: via-point gradient -> variables)."""
    cons, cons_grad = [], []
    for margins, sign in ((q[:, 7:] - robot.lower, 1.0), (robot.upper - q[:, 7:], -1.0)):
        shift = margins.min(axis=0)
        ex = np.exp(-_SOFTMIN * (margins - shift))
        cons.append(shift - np.log(ex.sum(axis=0)) / _SOFTMIN)
        pw = ex / ex.sum(axis=0)  # (n, nj) weights of each sample
        # d soft_i / d eta2_j = sign * pw[j, i] * dq2[j, 6 + i, :]; then chain through the basis.
        dj = sign * pw[:, :, None] * dq2[:, 6:, :]  # (n, nj, n2)
        cg = np.einsum("jk,jic->ikc", basis, dj)  # (nj, n_via, n2)
        cons_grad.append(np.array([grad_from_via(g) for g in cg]))
    return np.concatenate(cons), np.vstack(cons_grad)


def _torques(dyn: ContactDynamics, n_joints: int, ev: Evaluation) -> tuple[np.ndarray, bool]:
    """Joint torques of an evaluated trajectory by inverse dynamics with contacts (NaN where infeasible)."""
    tau, ok = np.empty((len(ev.q), n_joints)), True
    for j, (q, v, a) in enumerate(zip(ev.q, ev.v, ev.a, strict=True)):
        try:
            tau[j] = dyn.inverse_dynamics(q, v, a).tau
        except InfeasibleError:
            tau[j], ok = np.nan, False
    return tau, ok
