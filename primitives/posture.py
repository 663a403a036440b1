"""Instantaneous posture optimization (paper eqs. 10-11, section IV-B).

A primitive computed this way is a sequence of *via points* ``t_0 .. t_m``. At each via point the
robot holds a :class:`~natmo.robot.Stance` and is described by the operational-space coordinates
``eta`` of that contact mode (:func:`natmo.robot.coordinates_for`); ``eta`` together with the
stance determines the configuration ``q`` (found with :func:`natmo.robot.project`). Every
coordinate is prescribed by the schedule (:class:`ViaPoint.targets`: the CoM's horizontal path,
the swing foot's or free hand's path, the body yaw...) except two *variable sets* chosen by the
caller:

* ``torque_vars`` (the paper: ``z_c``) minimize ``tau^T tau`` (eq. 10). ``tau`` is the **static**
  joint torque, ``ContactDynamics(robot, stance).inverse_dynamics(q, 0, 0).tau`` (gravity held by
  the least-norm admissible contact forces): the torque a posture costs to hold, which is what
  the paper's ``z_c`` choice acts on (Table I), and which does not depend on the neighbours.
* ``momentum_vars`` (the paper: body roll and pitch, waist yaw, shoulder pitch and elbow of both
  arms) minimize ``L^T L`` (eq. 11), ``L = robot.angular_momentum(q_k, v_k)`` the angular
  momentum about the CoG with the **backward** finite difference
  ``v_k = log(q_{k-1}^{-1} q_k) / (t_k - t_{k-1})`` (``pin.difference``) with the previous via
  point; ``L_0`` is zero (the primitive starts at rest). With ``joint_velocity_weight`` ``w_v``,
  ``L^T L + w_v |v_joints|^2``: L alone is blind to a straight holding arm turning about its own
  axis (shoulder and wrist yaw counter-rotating), between two such postures at every via point.

The exact procedure (one **sequential pass** over ``k = 0 .. m``, no further passes): at via point
``k`` the variables start from the previous via point's optimized offsets from their nominal values
(warm start; via point 0 starts at nominal), then

1. ``torque_vars`` are optimized with the momentum variables held: one variable by bounded Brent
   (``scipy.optimize.minimize_scalar(method="bounded")``), several by L-BFGS-B; a target the
   projection cannot reach costs a large penalty, so the optimum stays reachable;
2. ``momentum_vars`` are optimized with the torque variables held: without a balance constraint by
   bounded nonlinear least squares (``scipy.optimize.least_squares``, trust-region reflective) on
   the residual ``(L, sqrt(w_v) v_joints, sqrt(reg) (x - x_nominal))`` with its Gauss-Newton Jacobian
   ``A_g(q) / dt * dq/dx`` (``A_g`` Pinocchio's centroidal momentum matrix, ``dq/dx`` the columns of
   ``T^-1`` of eq. 4, the coordinates' Jacobian stacked over the stance's); with
   ``equilibrium=True`` (climbing) the same least-squares solve first, kept when its result is
   balanced (then it is also the constrained optimum), else SLSQP with the same gradient and the
   constraint ``Equilibrium(robot, stance).check(q).margin >= 0`` (friction pyramids, grasp
   bounds, torque limits), whose gradient SLSQP estimates by forward differences; the best
   balanced point among SLSQP's result, the least-squares result and the warm start is kept.

Optionally (``max_change``) the optimized coordinates may move at most a given amount from one via
point to the next (a trust region that keeps the path on one IK branch; the climbing primitives
use 0.03). Each projection starts from the previous via point's configuration.

Because each via point's problem involves only itself and the already-final previous via point,
one sequential pass solves the chain of problems exactly; a second pass would change nothing.
A via point whose projection or solve fails marks the result failed with the reason
(:attr:`PostureResult.failures`); nothing is silently dropped.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from scipy.optimize import least_squares, minimize, minimize_scalar

from natmo.errors import ConfigError, ProjectionError
from natmo.robot import ContactDynamics, CoordinateSet, Equilibrium, Stance, project

if TYPE_CHECKING:
    from natmo.robot import Robot

__all__ = ["ViaPoint", "ViaPointStats", "PostureResult", "optimize_postures", "finite_difference_velocities"]

_PENALTY = 1e12


@dataclass(frozen=True)
class ViaPoint:
    """One via point of an instantaneous posture optimization.

    Attributes:
        time: Time of the via point [s].
        stance: Contacts held at this instant.
        coords: Coordinates ``eta`` of the contact mode (with the stance, they determine ``q``).
        targets: Values of every coordinate [m, rad], shape ``(coords.dim,)``: prescribed values,
            and the nominal (initial) values of the optimized ones.
        phase: Label of the phase (``"double_support_1"``, ``"single_support"``...).
        bounds_scale: Factor on the optimized coordinates' bounds at this via point, in [0, 1]
            (0: the via point is held at its targets, e.g. the two ends of a weight shift that
            must start and end where the neighbouring primitives do).
    """

    time: float
    stance: Stance
    coords: CoordinateSet
    targets: np.ndarray
    phase: str = ""
    bounds_scale: float = 1.0


@dataclass(frozen=True)
class ViaPointStats:
    """Solver statistics of one via point.

    Attributes:
        nfev: Objective evaluations (each one projection onto the stance).
        torque_status: ``"ok"``, ``"skipped"`` or the solver's message on failure.
        momentum_status: Same for the momentum solve.
    """

    nfev: int
    torque_status: str
    momentum_status: str


@dataclass
class PostureResult:
    """Outcome of :func:`optimize_postures`.

    Attributes:
        q: Configurations at the via points, shape ``(K, nq)`` (Pinocchio convention).
        times: Via-point times [s], shape ``(K,)``.
        eta: Coordinate values reached, one array per via point.
        tau_sq: ``tau^T tau`` (static torque) per via point [N^2 m^2].
        momentum: ``L`` per via point [kg m^2/s], shape ``(K, 3)`` (backward differences).
        margin: Equilibrium margin per via point (NaN where not computed).
        stats: Per-via-point solver statistics.
        failures: ``(via point index, reason)`` for every via point whose solve failed.
        wall_time: Seconds spent.
    """

    q: np.ndarray
    times: np.ndarray
    eta: list[np.ndarray]
    tau_sq: np.ndarray
    momentum: np.ndarray
    margin: np.ndarray
    stats: list[ViaPointStats]
    failures: list[tuple[int, str]] = field(default_factory=list)
    wall_time: float = 0.0

    @property
    def success(self) -> bool:
        return not self.failures

    @property
    def nfev(self) -> int:
        return sum(s.nfev for s in self.stats)

    @property
    def torque_integral(self) -> float:
        """``integral of tau^T tau dt`` by the trapezoid rule [N^2 m^2 s]."""
        return float(np.trapezoid(self.tau_sq, self.times))


def finite_difference_velocities(robot: Robot, q: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Backward-difference velocities ``v_k = log(q_{k-1}^-1 q_k) / dt`` (``v_0 = 0``), shape ``(K, nv)``."""
    v = np.zeros((len(q), robot.nv))
    for k in range(1, len(q)):
        v[k] = pin.difference(robot.model, q[k - 1], q[k]) / (times[k] - times[k - 1])
    return v


class _ViaSolver:
    """Evaluations at one via point: projection from eta, torque, momentum, their gradients."""

    def __init__(self, opt: _Optimizer, vp: ViaPoint, q_prev: np.ndarray | None, dt: float, q_start: np.ndarray):
        self.opt, self.vp, self.q_prev, self.dt = opt, vp, q_prev, dt
        self.q_start = q_start.copy()
        self.q_last = q_start.copy()
        self.q_fallback = opt.q_init
        self.nfev = 0
        self.eta = vp.targets.copy()
        self._cache: tuple[bytes, np.ndarray | None] | None = None
        self._solved: dict[bytes, np.ndarray | None] = {}  # every eta projected at this via point

    def q_of(self, eta: np.ndarray) -> np.ndarray | None:
        """The posture at ``eta`` (None: out of reach): a pure function of ``eta`` (the projection always
        starts from the same configurations), so each eta is projected once; ``nfev`` counts the
        evaluations as if only the last one were remembered."""
        key = eta.tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1]
        self.nfev += 1
        if key in self._solved:
            self._cache = (key, self._solved[key])
            return self._cache[1]
        q = None
        # Start from the previous via point's posture (continuity: the same IK branch), then from the
        # primitive's initial configuration.
        for start in (self.q_start, self.q_fallback):
            try:
                q = project(
                    self.opt.robot, start, self.vp.stance, coordinates=self.vp.coords, targets=eta, max_iter=20
                ).q
                self.q_last = q
                break
            except ProjectionError:
                continue
        self._cache = (key, q)
        self._solved[key] = q
        return q

    def with_vars(self, idx: np.ndarray, x: np.ndarray) -> np.ndarray:
        eta = self.eta.copy()
        eta[idx] = x
        return eta

    def tau_sq(self, q: np.ndarray) -> float:
        tau = self.opt.dynamics(self.vp.stance).inverse_dynamics(q, self.opt.zero, self.opt.zero).tau
        return float(tau @ tau)

    def momentum(self, q: np.ndarray) -> np.ndarray:
        if self.q_prev is None:
            return np.zeros(3)
        v = pin.difference(self.opt.robot.model, self.q_prev, q) / self.dt
        return self.opt.robot.angular_momentum(q, v)

    def dq_dx(self, q: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """Columns of T^-1 (eq. 4) for the coordinates ``idx``: tangent directions of q, shape (nv, len(idx))."""
        robot, vp = self.opt.robot, self.vp
        t = np.vstack([vp.coords.jacobian(q), vp.stance.jacobian(self.opt.config.update(q))])
        rhs = np.zeros((robot.nv, len(idx)))
        rhs[idx, np.arange(len(idx))] = 1.0
        return np.linalg.lstsq(t, rhs, rcond=None)[0]

    def objective_residual(self, q: np.ndarray, joint_weight: float) -> np.ndarray:
        """``(L, sqrt(joint_weight) v_joints)``: the residual whose square is eq. 11's objective (with
        the joint-velocity term; ``joint_weight`` 0: L alone)."""
        if joint_weight <= 0.0:
            return self.momentum(q)
        v = np.zeros(q.size - 1) if self.q_prev is None else pin.difference(self.opt.robot.model, self.q_prev, q)
        return np.concatenate([self.momentum(q), np.sqrt(joint_weight) * v[6:] / self.dt])

    def objective_jacobian(self, q: np.ndarray, idx: np.ndarray, joint_weight: float) -> np.ndarray:
        """Gauss-Newton Jacobian of :meth:`objective_residual` with respect to the coordinates ``idx``
        (L's: ``A_g(q)/dt dq/dx``)."""
        robot = self.opt.robot
        ag = pin.computeCentroidalMap(robot.model, self.opt.data, q)
        dq = self.dq_dx(q, idx) / self.dt
        if joint_weight <= 0.0:
            return ag[3:] @ dq
        return np.vstack([ag[3:] @ dq, np.sqrt(joint_weight) * dq[6:]])


class _Optimizer:
    def __init__(self, robot: Robot):
        self.robot = robot
        self.data = robot.model.createData()  # the centroidal map's (eq. 11's Jacobian)
        self.config = robot.configuration()  # the contacts' Jacobians (eq. 4's T)
        self.zero = np.zeros(robot.nv)
        self._dyn: dict[int, ContactDynamics] = {}
        self._eq: dict[int, Equilibrium] = {}
        self.admissible = None

    def dynamics(self, stance: Stance) -> ContactDynamics:
        if id(stance) not in self._dyn:
            self._dyn[id(stance)] = ContactDynamics(self.robot, stance)
        return self._dyn[id(stance)]

    def equilibrium(self, stance: Stance) -> Equilibrium:
        if id(stance) not in self._eq:
            self._eq[id(stance)] = Equilibrium(self.robot, stance)
        return self._eq[id(stance)]


def _resolve(robot: Robot, vp: ViaPoint, names, bounds, what: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Indices of the named coordinates and absolute bounds at this via point (joint limits included)."""
    missing = [n for n in names if n not in vp.coords.names]
    if missing:
        raise ConfigError(f"{what}: unknown coordinate(s) {missing}; the via point's set has {list(vp.coords.names)}")
    idx = vp.coords.indices(names)
    lo = np.empty(len(idx))
    hi = np.empty(len(idx))
    for j, n in enumerate(names):
        b = np.asarray(bounds.get(n, (-np.inf, np.inf)), dtype=float) * vp.bounds_scale if vp.bounds_scale else (0, 0)
        lo[j] = vp.targets[idx[j]] + b[0]
        hi[j] = vp.targets[idx[j]] + b[1]
        if n in robot.joint_names:
            i = robot.joint_index(n)
            lo[j], hi[j] = max(lo[j], robot.lower[i]), min(hi[j], robot.upper[i])
    return idx, lo, hi


def optimize_postures(
    robot: Robot,
    via_points: list[ViaPoint],
    *,
    q_init: np.ndarray,
    torque_vars=(),
    momentum_vars=(),
    bounds: dict[str, tuple[float, float]] | None = None,
    equilibrium: bool = False,
    regularization: float = 1e-3,
    max_change: float | None = None,
    max_iter: int = 30,
    admissible=None,
    joint_velocity_weight: float = 0.0,
) -> PostureResult:
    """Instantaneous posture optimization over a sequence of via points (see the module doc).

    Args:
        robot: The robot.
        via_points: The via points, in time order (at least one).
        q_init: A configuration near the first via point's posture (projection starts there).
        torque_vars: Coordinate names whose values minimize ``tau^T tau`` (eq. 10).
        momentum_vars: Coordinate names whose values minimize ``L^T L`` (eq. 11).
        bounds: Coordinate name -> ``(low, high)`` offsets from the nominal value [m or rad] for
            the optimized coordinates (default unbounded; joint limits are kept by projection).
        equilibrium: Constrain the momentum solve to static equilibrium (margin >= 0) and record
            the margin at every via point.
        max_change: Largest change of an optimized coordinate from one via point to the next
            [m or rad] (a trust region that keeps the path continuous); None: no limit.
        regularization: Weight of ``|x - x_nominal|^2`` beside ``L^T L`` (keeps the
            under-determined least-squares problem well posed) [(kg m^2/s)^2 per unit^2].
        max_iter: Iteration limit of each solver call.
        admissible: With ``equilibrium``, a further constraint ``admissible(q) -> bool`` on the
            momentum solve's result (the climbing primitives pass the step planner's collision
            and swing-clearance test): a posture that fails it counts as unbalanced.
        joint_velocity_weight: ``w_v`` of ``|v_joints|^2`` beside ``L^T L`` [(kg m^2/s)^2 / (rad/s)^2].

    Returns:
        The optimized via-point configurations with costs and statistics; ``success`` is False
        (and ``failures`` says why) where a via point could not be solved.

    Raises:
        ConfigError: No via points, a name not among a via point's coordinates, or non-increasing times.
    """
    times = _via_point_times(via_points, torque_vars, momentum_vars)
    variables = list(torque_vars), list(momentum_vars), dict(bounds or {})
    cfg = _Settings(*variables, max_change, equilibrium, regularization, max_iter, float(joint_velocity_weight))
    opt = _Optimizer(robot)
    opt.q_init, opt.admissible = robot.check_q(q_init, "q_init").copy(), admissible
    t0 = time.perf_counter()
    qs, etas, stats, failures, tau_sq, mom, margin = [], [], [], [], [], [], []
    q_prev, q_start = None, opt.q_init.copy()
    offset: dict[str, float] = {}
    for k, vp in enumerate(via_points):
        s = _ViaSolver(opt, vp, q_prev, times[k] - times[k - 1] if k else 1.0, q_start)
        q, statuses, offset, problems = _solve_via_point(s, k, cfg, offset)
        failures.extend((k, f"via point {k} ({vp.phase}): {why}") for why in problems)
        if q is None:
            break
        mg = opt.equilibrium(vp.stance).check(q).margin if equilibrium else np.nan
        if equilibrium and mg < 0:
            failures.append((k, f"via point {k} ({vp.phase}): not in static equilibrium (margin {mg:.3g})"))
        qs.append(q.copy())
        etas.append(vp.coords.value(q))
        tau_sq.append(s.tau_sq(q))
        mom.append(s.momentum(q))
        margin.append(mg)
        stats.append(ViaPointStats(s.nfev, *statuses))
        q_prev, q_start = q, q
    return PostureResult(
        np.array(qs) if qs else np.zeros((0, robot.nq)),
        times[: len(qs)],
        etas,
        np.array(tau_sq),
        np.array(mom).reshape(-1, 3),
        np.array(margin),
        stats,
        failures,
        time.perf_counter() - t0,
    )


def _via_point_times(via_points: list[ViaPoint], torque_vars, momentum_vars) -> np.ndarray:
    """The via points' times, checked (at least one, strictly increasing; disjoint variable sets)."""
    if len(via_points) < 1:
        raise ConfigError("via_points: at least one via point is needed")
    times = np.array([vp.time for vp in via_points], dtype=float)
    if np.any(np.diff(times) <= 0):
        raise ConfigError("via_points: times must increase strictly")
    both = set(torque_vars) & set(momentum_vars)
    if both:
        raise ConfigError(f"coordinates in both variable sets: {sorted(both)}")
    return times


@dataclass(frozen=True)
class _Settings:
    """:func:`optimize_postures`' options, as its via-point solves use them."""

    torque_vars: list[str]
    momentum_vars: list[str]
    bounds: dict[str, tuple[float, float]]
    max_change: float | None
    equilibrium: bool
    regularization: float
    max_iter: int
    joint_velocity_weight: float = 0.0


def _solve_via_point(s: _ViaSolver, k: int, cfg: _Settings, offset: dict[str, float]):
    """Solve via point ``k``: warm start from the previous point's ``offset`` from nominal, eq. 10
    over the torque variables, then eq. 11 over the momentum variables.

    Returns ``(q or None, (torque status, momentum status), offsets, problems)``: ``q`` None when
    the via point is out of reach (then the optimization stops there).
    """
    vp, robot = s.vp, s.opt.robot
    it_idx, it_lo, it_hi = _resolve(robot, vp, cfg.torque_vars, cfg.bounds, "torque_vars")
    im_idx, im_lo, im_hi = _resolve(robot, vp, cfg.momentum_vars, cfg.bounds, "momentum_vars")
    names = cfg.torque_vars + cfg.momentum_vars
    for n, i in zip(names, np.concatenate([it_idx, im_idx]).astype(int), strict=True):
        s.eta[i] = vp.targets[i] + offset.get(n, 0.0)
    if cfg.max_change is not None and k > 0:
        it_lo, it_hi = _trust(s.eta[it_idx], it_lo, it_hi, cfg.max_change)
        im_lo, im_hi = _trust(s.eta[im_idx], im_lo, im_hi, cfg.max_change)
    s.eta[it_idx] = np.clip(s.eta[it_idx], it_lo, it_hi)
    s.eta[im_idx] = np.clip(s.eta[im_idx], im_lo, im_hi)
    if s.q_of(s.eta) is None:  # the warm start is out of reach: fall back to nominal
        s.eta = vp.targets.copy()
        if s.q_of(s.eta) is None:
            return None, ("skipped", "skipped"), offset, ["its prescribed coordinates are out of reach"]
    held = not vp.bounds_scale
    t_status = _solve_torque(s, it_idx, it_lo, it_hi, cfg.max_iter) if len(it_idx) and not held else "skipped"
    if k == 0 or not len(im_idx) or held:
        m_status = "skipped"
    elif cfg.equilibrium:
        m_status = _solve_momentum_balanced(s, im_idx, im_lo, im_hi, cfg)
    else:
        m_status = _solve_momentum(s, im_idx, im_lo, im_hi, cfg)
    q = s.q_of(s.eta)
    if q is None:
        return None, (t_status, m_status), offset, ["final posture out of reach"]
    problems = [
        f"{what} solve failed: {status}"
        for status, what in ((t_status, "torque"), (m_status, "momentum"))
        if not status.startswith(("ok", "skipped"))
    ]
    idx = np.concatenate([it_idx, im_idx]).astype(int)
    offsets = {n: float(s.eta[i] - vp.targets[i]) for n, i in zip(names, idx, strict=True)}
    return q, (t_status, m_status), offsets, problems


def _trust(x: np.ndarray, lo: np.ndarray, hi: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Bounds intersected with ``[x - step, x + step]`` (kept non-empty)."""
    lo2, hi2 = np.maximum(lo, x - step), np.minimum(hi, x + step)
    bad = lo2 > hi2
    lo2[bad], hi2[bad] = lo[bad], hi[bad]
    return lo2, hi2


def _solve_torque(s: _ViaSolver, idx, lo, hi, max_iter: int) -> str:
    admissible = s.opt.admissible

    def f(x) -> float:
        q = s.q_of(s.with_vars(idx, np.atleast_1d(x)))
        if q is None:
            return _PENALTY
        if admissible is not None and not admissible(q):  # refused by the constraint: costly, still reachable
            return 0.5 * _PENALTY
        return s.tau_sq(q)

    if len(idx) == 1:
        a, b = float(lo[0]), float(hi[0])
        if not (np.isfinite(a) and np.isfinite(b)):
            raise ConfigError("torque_vars: a single torque variable needs finite bounds")
        res = minimize_scalar(f, bounds=(a, b), method="bounded", options={"xatol": 5e-4, "maxiter": max_iter})
        x = np.array([res.x])
        ok = bool(res.success) or res.status == 1  # status 1: iteration limit, still a bracketed point
    else:
        res = minimize(
            f, s.eta[idx], method="L-BFGS-B", bounds=list(zip(lo, hi, strict=True)), options={"maxiter": max_iter}
        )
        x, ok = res.x, bool(res.success) or res.nit >= max_iter
    if f(x) >= 0.5 * _PENALTY and f(s.eta[idx]) >= 0.5 * _PENALTY:
        # the warm start refused too: the nominal value, first with the other variables where they
        # are, then with them at their nominal values as well (their warm start may be what is refused)
        x, warm = np.clip(s.vp.targets[idx], lo, hi), s.eta
        if f(x) >= 0.5 * _PENALTY:
            s.eta = s.vp.targets.copy()
            if f(x) >= 0.5 * _PENALTY:
                s.eta = warm
                return f"no reachable, admissible value of {list(s.vp.coords.names[i] for i in idx)} ({res.message})"
        s.eta[idx] = x
        return "ok (the nominal value: the optimum and the warm start refused)"
    if f(x) <= f(s.eta[idx]):
        s.eta[idx] = x
    return "ok" if ok else str(res.message)


def _solve_momentum(s: _ViaSolver, idx, lo, hi, cfg: _Settings) -> str:
    reg, max_iter, wv = cfg.regularization, cfg.max_iter, cfg.joint_velocity_weight
    x_nom = s.vp.targets[idx]
    w = np.sqrt(reg)
    n_res = 3 + (s.opt.robot.nv - 6 if wv > 0.0 else 0) + len(idx)
    fallback = np.full(n_res, 1e6)

    def residual(x):
        q = s.q_of(s.with_vars(idx, x))
        if q is None:
            return fallback
        return np.concatenate([s.objective_residual(q, wv), w * (x - x_nom)])

    def jac(x):
        q = s.q_of(s.with_vars(idx, x))
        if q is None:
            return np.zeros((n_res, len(idx)))
        return np.vstack([s.objective_jacobian(q, idx, wv), w * np.eye(len(idx))])

    x0 = np.clip(s.eta[idx], lo + 1e-12, hi - 1e-12) if np.all(np.isfinite(lo)) else s.eta[idx]
    res = least_squares(residual, x0, jac=jac, bounds=(lo, hi), method="trf", max_nfev=max_iter, ftol=1e-4, xtol=1e-5)
    if s.q_of(s.with_vars(idx, res.x)) is None:
        return f"least_squares ended out of reach ({res.message})"
    s.eta[idx] = res.x
    return "ok" if res.status >= 0 else str(res.message)


def _solve_momentum_balanced(s: _ViaSolver, idx, lo, hi, cfg: _Settings) -> str:
    reg, max_iter, wv = cfg.regularization, cfg.max_iter, cfg.joint_velocity_weight
    eq = s.opt.equilibrium(s.vp.stance)
    admissible = s.opt.admissible

    margins: dict[bytes, float] = {}  # x -> its margin (a pure function of x, asked for again and again)

    def margin(x):
        key = np.asarray(x, dtype=float).tobytes()
        if key not in margins:
            q = s.q_of(s.with_vars(idx, x))
            margins[key] = -1.0 if q is None else eq.check(q).margin
        return margins[key]

    def good(x):
        if margin(x) < 0:
            return False
        return admissible is None or bool(admissible(s.q_of(s.with_vars(idx, x))))

    x0 = s.eta[idx].copy()
    x_nom = np.clip(s.vp.targets[idx], lo, hi)
    # The unconstrained least-squares optimum, when balanced (and admissible), is also the constrained one.
    status = _solve_momentum(s, idx, lo, hi, cfg)
    x_ls = s.eta[idx].copy()
    if status == "ok" and good(x_ls):
        return "ok"

    def cost(x):
        q = s.q_of(s.with_vars(idx, x))
        if q is None:
            return _PENALTY
        r = s.objective_residual(q, wv)
        d = x - s.vp.targets[idx]
        return float(r @ r + reg * d @ d)

    def grad(x):
        q = s.q_of(s.with_vars(idx, x))
        if q is None:
            return np.zeros(len(idx))
        r = s.objective_residual(q, wv)
        return 2.0 * r @ s.objective_jacobian(q, idx, wv) + 2.0 * reg * (x - s.vp.targets[idx])

    candidates = [x_ls, x0, x_nom]
    message = "least squares"
    if margin(x_ls) < 0:  # balance binds: SLSQP with the margin as a smooth constraint
        res = minimize(
            cost,
            x0 if margin(x0) >= 0 else x_ls,
            jac=grad,
            method="SLSQP",
            bounds=list(zip(lo, hi, strict=True)),
            constraints=[{"type": "ineq", "fun": margin}],
            options={"maxiter": max_iter, "ftol": 1e-8},
        )
        candidates.insert(0, res.x)
        message = f"SLSQP: {res.message}"
    kept = [x for x in candidates if good(x)]
    if admissible is not None:  # a balanced optimum that collides: back off toward an admissible point
        kept += _back_off(candidates, [a for a in (x0, x_nom) if good(a)], margin, good)
        for frac in (0.2, 0.5, 1.0):  # nothing admissible yet: step each variable toward its bounds
            if kept:
                break
            for i in range(len(idx)):
                for bound in (lo, hi):
                    x = x0.copy()
                    x[i] += frac * (bound[i] - x0[i])
                    if good(x):
                        kept.append(x)
    if kept:
        best = min(kept, key=cost)
        s.eta[idx] = best
        return "ok" if best is candidates[0] else f"ok ({message}; kept the best admissible point)"
    # None admissible: keep the least unbalanced and report it.
    best = max(candidates, key=margin)
    s.eta[idx] = best
    return f"no balanced, admissible posture ({message}; margin {margin(best):.3g})"


def _back_off(candidates, anchors, margin, good, halvings: int = 5) -> list[np.ndarray]:
    """For each balanced candidate that is not admissible, the admissible point nearest to it on
    the segment from an admissible anchor (bisection)."""
    out = []
    for anchor in anchors:
        for x in candidates:
            if margin(x) < 0 or good(x):
                continue
            lo_t, hi_t = 0.0, 1.0
            for _ in range(halvings):
                mid = 0.5 * (lo_t + hi_t)
                lo_t, hi_t = (mid, hi_t) if good(anchor + mid * (x - anchor)) else (lo_t, mid)
            out.append(anchor + lo_t * (x - anchor))
    return out
