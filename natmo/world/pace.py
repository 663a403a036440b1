"""Time-optimal parameterization of a step's path (TOPP-RA) under joint velocity, joint torque and
contact wrench limits, and the quasi-static law it replaces.

A step's path ``q(s)`` (its configurations, as the tangent displacements ``x(s) = q(s) ⊖ q_0`` of
a cubic spline through them over their chord length ``s``) is traversed at a path speed ``ṡ(t)``.
With ``x' = dx/ds`` and ``x'' = d²x/ds²`` the motion is ``v = x' ṡ``, ``a = x' s̈ + x'' ṡ²``, and
the equation of motion under the step's stance (eq. 1 of the paper, the contact forces ``f`` as
variables) is linear in ``(u, x) = (s̈, ṡ²)``::

    M x' u + (M x'' + C(q, x') x') x + g  =  [0; τ] + J_cᵀ G f

The set of ``(u, x)`` for which some contact force makes the base rows balance, with every force
inside its friction pyramid (the centre of pressure inside the sole, or on a rung's line), every
grasp wrench inside its bounds and every joint torque inside its limit, is the projection of a
polytope onto the plane: a convex polygon per path point, computed exactly to a tolerance by
support LPs (Bretl and Lall's incremental projection, with DAQP). TOPP-RA (``toppra`` 0.6.10:
its reachability passes over those polygons as a canonical linear constraint, beside its
:class:`~toppra.constraint.JointVelocityConstraint`) then gives the time-optimal ``ṡ(s)``.

What binds at each instant of the result is named from the LP's multipliers at the profile's
point (DAQP's duals): the torque of a joint, the velocity of a joint, friction or the centre of
pressure at a sole, a grasp's bound. A path that no timing makes feasible (a path point whose
polygon is empty, or a profile that cannot come to rest) raises :class:`~natmo.errors.InfeasibleError`
naming the path point, its time in the path's current stamps and the binding limit (from the
smallest uniform relaxation of the limits that makes it feasible).

The comfort knob is one number ``c`` in (0, 1]: the time-optimal stamps are divided by it
(every velocity times ``c``, every acceleration and velocity-product term times ``c²``). With the
static forces admissible at every path point this stays feasible: the scaled ``(u, x, f)`` is a
convex combination of the time-optimal point and the static one.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.errors import ConfigError, InfeasibleError
from natmo.robot.configuration import x_from_q
from natmo.robot.contacts import FootContact, HandGrasp, Stance

if TYPE_CHECKING:
    from natmo.robot.model import Robot

__all__ = [
    "PaceLimits",
    "PathTiming",
    "check_comfort",
    "time_optimal",
    "quasi_static_times",
    "shrink_sole",
]

_INF = 1e30
_COMPONENTS = ("force x", "force y", "force z", "moment x", "moment y", "moment z")


def check_comfort(comfort, where: str = "comfort") -> float:
    """``comfort`` as a float in (0, 1], the fraction of the time-optimal speed (ConfigError otherwise)."""
    ok = isinstance(comfort, int | float) and not isinstance(comfort, bool) and math.isfinite(comfort)
    if not (ok and 0.0 < comfort <= 1.0):
        raise ConfigError(f"{where} must be a fraction of the time-optimal speed in (0, 1], got {comfort!r}")
    return float(comfort)


@dataclass(frozen=True)
class PaceLimits:
    """The limits a time-optimal step respects.

    Attributes:
        velocity_scale: Joints move within this fraction of their velocity limits (0, 1].
        torque_scale: Joint torques stay within this fraction of their limits (0, 1] (the planner's
            ``load_safety``: room for what the controller's feedback adds).
        grasp_scale: Grasp wrenches stay within this fraction of their bounds (0, 1] (the
            planner's ``load_safety``).
        cop_margin: Soles shrunk by this much on every side [m] (the controller's own CoP margin),
            at every path point where the shrunk soles still hold the robot at rest; elsewhere the
            soles as they are (the planner's model).
        accel_cap: Largest acceleration of any path coordinate [rad/s², m/s²]: bounds the polygons
            where nothing physical does (a coordinate that barely moves).
        grid_step: Largest spacing of the path points TOPP-RA checks [ambient units: m, rad].
        tolerance: Relative tolerance of the polygons' projection [-].
    """

    velocity_scale: float = 1.0
    torque_scale: float = 0.8
    grasp_scale: float = 0.8
    cop_margin: float = 0.015
    accel_cap: float = 40.0
    grid_step: float = 0.025
    tolerance: float = 1e-3

    def __post_init__(self):
        for name in ("velocity_scale", "torque_scale", "grasp_scale"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and 0 < v <= 1):
                raise ConfigError(f"PaceLimits.{name} must be in (0, 1], got {v!r}")
        for name in ("accel_cap", "grid_step", "tolerance"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ConfigError(f"PaceLimits.{name} must be a number > 0, got {v!r}")
        if not (isinstance(self.cop_margin, int | float) and 0 <= self.cop_margin < 0.1):
            raise ConfigError(f"PaceLimits.cop_margin must be in [0, 0.1) m, got {self.cop_margin!r}")


@dataclass(frozen=True)
class PathTiming:
    """The time-optimal timing of one path.

    Attributes:
        times: Time stamps of the path's configurations [s], from 0 (at ``comfort``).
        optimal_duration: The time-optimal duration (comfort 1) [s].
        comfort: The fraction of the time-optimal speed the stamps are at.
        binding: ``(limit, share)`` pairs: what binds, as text (``"torque of RLEG_JOINT3"``), and
            the share of the time-optimal duration it binds, largest first (shares sum to <= 1).
    """

    times: np.ndarray
    optimal_duration: float
    comfort: float
    binding: tuple[tuple[str, float], ...] = ()

    @property
    def duration(self) -> float:
        return float(self.times[-1]) if len(self.times) else 0.0

    def summary(self, top: int = 3) -> str:
        """``"torque of RLEG_JOINT3 52 %, CoP at left_foot 31 %"`` (the ``top`` largest shares)."""
        return ", ".join(f"{name} {100 * share:.0f} %" for name, share in self.binding[:top])


def shrink_sole(contact, margin: float):
    """A sole whose corners are ``margin`` [m] closer to its centre (a line contact keeps its zero width)."""
    if not isinstance(contact, FootContact) or margin <= 0:
        return contact
    corners = np.asarray(contact.corners, float)
    centre = 0.5 * (corners.max(axis=0) + corners.min(axis=0))
    half = 0.5 * (corners.max(axis=0) - corners.min(axis=0))
    shrink = np.where(half > 2 * margin, margin, 0.0)
    d = corners - centre
    return replace(contact, corners=centre + np.sign(d) * np.maximum(np.abs(d) - shrink, 0.0))


# ---------------------------------------------------------------------------------------- the LPs
class _StanceRows:
    """The constant rows of a stance's contact forces (in units of the robot's weight) and their names."""

    def __init__(self, robot: Robot, stance: Stance, limits: PaceLimits, margin: float):
        self.stance = Stance([shrink_sole(c, margin) for c in stance.contacts])
        w = robot.mass * 9.81
        self.g = self.stance.wrench_map()
        c, lo, hi = self.stance.force_rows()
        bounded = np.isfinite(lo) & np.isfinite(hi)
        self.c = c
        self.lo = np.where(bounded, lo * limits.grasp_scale, lo) / w
        self.hi = np.where(bounded, hi * limits.grasp_scale, np.minimum(hi, _INF)) / w
        self.lo = np.maximum(self.lo, -_INF)
        self.names: list[tuple[str, str, int]] = []  # (kind, contact, corner or component) per row
        self.normal_col: list[int] = []  # a foot row's corner normal-force column (-1: a grasp)
        col = 0
        for ct in self.stance.contacts:
            if isinstance(ct, HandGrasp):
                self.names += [("grasp", ct.name, k) for k in range(6)]
                self.normal_col += [-1] * 6
            else:
                for k in range(len(ct.corners)):
                    self.names += [("foot", ct.name, k)] * 4
                    self.normal_col += [col + 3 * k + 2] * 4
            col += ct.n_force


class _PointLP:
    """The LP rows of one path point: variables ``(û, x̂, φ)`` with ``u = û u_cap``, ``x = x̂ x_cap`` and
    ``φ`` the contact forces in units of the robot's weight."""

    def __init__(self, robot: Robot, rows: _StanceRows, q, dx, ddx, caps, tau_max):
        self._joint_names = tuple(robot.joint_names)
        model, data = robot.model, robot.data
        nv = robot.nv
        z = np.zeros(nv)
        gq = pin.rnea(model, data, q, z, z).copy()
        a = pin.rnea(model, data, q, z, dx) - gq  # M x'
        b = pin.rnea(model, data, q, dx, ddx) - gq  # M x'' + C(q, x') x'
        jg = rows.stance.frame_jacobians(robot.work_configuration(q)).T @ rows.g  # (nv, n_force)
        w = robot.mass * 9.81
        u_cap, x_cap = caps
        nf = rows.stance.n_force
        nj = robot.n_joints
        n = 2 + nf
        self.u_cap, self.x_cap = u_cap, x_cap
        self.n_eq = 6
        A = np.zeros((6 + nj + len(rows.c) + 2, n))
        lo, hi = np.empty(A.shape[0]), np.empty(A.shape[0])
        A[:6, 0], A[:6, 1], A[:6, 2:] = a[:6] * u_cap / w, b[:6] * x_cap / w, -jg[:6]
        lo[:6] = hi[:6] = -gq[:6] / w
        r = slice(6, 6 + nj)
        A[r, 0] = a[6:] * u_cap / tau_max
        A[r, 1] = b[6:] * x_cap / tau_max
        A[r, 2:] = -jg[6:] * w / tau_max[:, None]
        lo[r] = (-tau_max - gq[6:]) / tau_max
        hi[r] = (tau_max - gq[6:]) / tau_max
        r0 = 6 + nj
        A[r0 : r0 + len(rows.c), 2:] = rows.c
        lo[r0 : r0 + len(rows.c)], hi[r0 : r0 + len(rows.c)] = rows.lo, rows.hi
        r1 = r0 + len(rows.c)
        A[r1, 0], lo[r1], hi[r1] = 1.0, -1.0, 1.0
        A[r1 + 1, 1], lo[r1 + 1], hi[r1 + 1] = 1.0, 0.0, 1.0
        self.A, self.lo, self.hi = A, lo, hi
        self.rows, self.nj, self.r0, self.r1 = rows, nj, r0, r1
        self.sense = np.zeros(A.shape[0], dtype=np.int32)
        self.sense[:6] = 5

    def support(self, d) -> np.ndarray | None:
        """The point ``(û, x̂)`` of the polygon farthest along ``d`` (None: the polygon is empty)."""
        import daqp

        f = np.zeros(self.A.shape[1])
        f[:2] = -np.asarray(d, float)
        x, _, flag, _ = daqp.solve(np.zeros((len(f), len(f))), f, self.A, self.hi, self.lo, self.sense)
        if flag < 1 or not np.all(np.isfinite(x)):
            return None
        return np.asarray(x[:2], float)

    def blocking(self, p, d) -> list[tuple[float, tuple[str, str]]]:
        """The limits that block a move from ``p = (û, x̂)`` along ``d``: ``(dual, (kind, where))``, largest first."""
        import daqp

        A = np.hstack([self.A, np.zeros((self.A.shape[0], 1))])
        extra = np.zeros((2, A.shape[1]))
        extra[0, 0], extra[1, 1] = 1.0, 1.0
        extra[:, -1] = -np.asarray(d, float)
        A = np.vstack([A, extra])
        lo = np.concatenate([self.lo, p])
        hi = np.concatenate([self.hi, p])
        sense = np.concatenate([self.sense, [5, 5]]).astype(np.int32)
        A = np.vstack([A, np.eye(1, A.shape[1], A.shape[1] - 1)])  # t in [-1, 1]: bounded
        lo, hi = np.append(lo, -1.0), np.append(hi, 1.0)
        sense = np.append(sense, 0).astype(np.int32)
        f = np.zeros(A.shape[1])
        f[-1] = -1.0
        x, _, flag, info = daqp.solve(np.zeros((len(f), len(f))), f, A, hi, lo, sense)
        if flag < 1:
            return []
        return self._named(np.abs(info["lam"][: self.A.shape[0]]), x)

    def relaxation(self, *, at_rest: bool = False) -> list[tuple[float, tuple[str, str]]]:
        """The limits a uniform relaxation of every inequality must lift to make the point feasible
        (``at_rest``: held at rest, path speed and acceleration 0)."""
        import daqp

        m, n = self.A.shape
        A = np.hstack([self.A, np.zeros((m, 1))])
        lo, hi = self.lo.copy(), self.hi.copy()
        if at_rest:
            lo[self.r1 : self.r1 + 2] = hi[self.r1 : self.r1 + 2] = 0.0
        ineq = np.arange(self.n_eq, self.r1)
        scale = np.maximum(1.0, np.abs(self.A[ineq]).max(axis=1))
        # l - s <= a z and a z - s <= h: two one-sided rows per bounded side
        rows_a, rows_lo, rows_hi, origin = [A[: self.n_eq]], [lo[: self.n_eq]], [hi[: self.n_eq]], []
        for k, r in enumerate(ineq):
            for side in (1.0, -1.0):
                bound = hi[r] if side > 0 else -lo[r]
                if bound >= _INF / 2:
                    continue
                row = np.zeros(n + 1)
                row[:n] = side * self.A[r]
                row[-1] = -scale[k]
                rows_a.append(row[None])
                rows_lo.append([-_INF])
                rows_hi.append([bound])
                origin.append(r)
        for r in (self.r1, self.r1 + 1):
            rows_a.append(A[r][None])
            rows_lo.append([lo[r]])
            rows_hi.append([hi[r]])
        box = np.zeros((1, n + 1))
        box[0, -1] = 1.0
        rows_a.append(box)
        rows_lo.append([0.0])
        rows_hi.append([1e6])
        A2, lo2, hi2 = np.vstack(rows_a), np.concatenate(rows_lo), np.concatenate(rows_hi)
        sense = np.zeros(len(A2), dtype=np.int32)
        sense[: self.n_eq] = 5
        f = np.zeros(n + 1)
        f[-1] = 1.0
        x, _, flag, info = daqp.solve(np.zeros((n + 1, n + 1)), f, A2, hi2, lo2, sense)
        if flag < 1:
            return []
        lam = np.abs(info["lam"][self.n_eq : self.n_eq + len(origin)])
        dual = np.zeros(m)
        for value, r in zip(lam, origin, strict=True):
            dual[r] += value
        return self._named(dual, x)

    def _named(self, dual: np.ndarray, x: np.ndarray) -> list[tuple[float, tuple[str, str]]]:
        """Per (kind, where): the summed multipliers of its rows, largest first (rows with none left out)."""
        out: dict[tuple[str, str], float] = defaultdict(float)
        names = self._joint_names
        for r in np.flatnonzero(dual > 1e-9):
            if r < self.n_eq:
                continue
            if r < self.r0:
                out[("torque", names[r - self.n_eq])] += dual[r]
            elif r < self.r1:
                kind, contact, k = self.rows.names[r - self.r0]
                if kind == "grasp":
                    out[("grasp", f"{contact} ({_COMPONENTS[k]})")] += dual[r]
                else:
                    col = self.rows.normal_col[r - self.r0]
                    unloaded = x[2 + col] < 1e-6
                    out[("CoP" if unloaded else "friction", contact)] += dual[r]
            elif r == self.r1:
                out[("acceleration", "cap")] += dual[r]
            else:
                out[("velocity", "cap")] += dual[r]
        return sorted(((v, k) for k, v in out.items()), reverse=True)



def _hull(points: list[np.ndarray], tol: float) -> np.ndarray:
    """The 2-D convex hull of points, counter-clockwise (Andrew's monotone chain), near-duplicates merged."""
    snapped = []
    for p in points:  # the LP's points are exact to its tolerance: rest is x = 0, the speed cap x = 1
        p = np.array(p, float)
        p[1] = 0.0 if p[1] < 1e-7 else 1.0 if p[1] > 1 - 1e-7 else p[1]
        snapped.append(p)
    pts = sorted({(round(p[0] / tol), round(p[1] / tol)): p for p in snapped}.values(), key=tuple)
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-7:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-7:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _polygon(lp: _PointLP, tol: float) -> np.ndarray | None:
    """The vertices (CCW, ``(û, x̂)``) of the point's feasible polygon, to ``tol`` (None: empty)."""
    angles = np.linspace(0.0, 2 * np.pi, 8, endpoint=False)
    pts = []
    for a in angles:
        p = lp.support((math.cos(a), math.sin(a)))
        if p is None:
            return None
        pts.append(p)
    hull = _hull(pts, 1e-7)
    for _ in range(6):
        if len(hull) < 3:
            break
        new = []
        for k in range(len(hull)):
            p, q = hull[k], hull[(k + 1) % len(hull)]
            e = q - p
            length = float(np.hypot(*e))
            if length < tol:
                continue
            n = np.array([e[1], -e[0]]) / length
            h = lp.support(n)
            if h is not None and float(n @ (h - p)) > tol:
                new.append(h)
        if not new:
            break
        hull = _hull(list(hull) + new, 1e-7)
    return hull


def _holds_rest(hull: np.ndarray) -> bool:
    """Whether the polygon holds ``(0, 0)``: the robot at rest, neither moving nor accelerating."""
    if len(hull) < 3:
        return bool(np.any(np.linalg.norm(hull, axis=1) < 1e-6))
    f, g = _halfplanes(hull)
    return bool(np.all(g >= -1e-6))


def _halfplanes(hull: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``F p <= g`` of a CCW polygon (a point or a segment as a degenerate one)."""
    if len(hull) == 1:
        p = hull[0]
        f = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
        return f, f @ p
    if len(hull) == 2:
        p, q = hull
        e = (q - p) / max(float(np.hypot(*(q - p))), 1e-12)
        n = np.array([e[1], -e[0]])
        f = np.array([n, -n, e, -e])
        return f, np.array([n @ p, -n @ p, e @ q, -e @ p])
    f, g = [], []
    for k in range(len(hull)):
        p, q = hull[k], hull[(k + 1) % len(hull)]
        e = q - p
        length = float(np.hypot(*e))
        if length < 1e-12:
            continue
        n = np.array([e[1], -e[0]]) / length
        f.append(n)
        g.append(n @ p)
    return np.array(f), np.array(g)


_POLYGONS: list = []


def _polygons(F: np.ndarray, g: np.ndarray):
    """The polygons as toppra's canonical linear constraint ``F_i (u, x) <= g_i`` (toppra imported on use)."""
    if not _POLYGONS:
        from toppra.constraint import LinearConstraint

        class Polygons(LinearConstraint):
            def __init__(self, F, g):
                super().__init__()
                self.F, self.g = F, g
                self._format_string = "    contact wrench and joint torque polygons\n"

            def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
                n = len(gridpoints)
                a = np.tile([1.0, 0.0], (n, 1))
                b = np.tile([0.0, 1.0], (n, 1))
                return a, b, np.zeros((n, 2)), self.F, self.g, None, None

        _POLYGONS.append(Polygons)
    return _POLYGONS[0](F, g)


def _labels(names: list[tuple[float, tuple[str, str]]], velocity_joint: str) -> str | None:
    """The text of the largest blocking limit (``"torque of RLEG_JOINT3"``), None without one."""
    if not names:
        return None
    kind, where = names[0][1]
    if kind == "velocity":
        return f"velocity of {velocity_joint}"
    if kind == "acceleration":
        return "acceleration cap"
    if kind == "torque":
        return f"torque of {where}"
    if kind == "grasp":
        return f"grasp bound of {where}"
    return f"{kind} at {where}"


def _chord(xs: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xs, axis=0), axis=1))])


def time_optimal(
    robot: Robot,
    path,
    stance: Stance,
    *,
    comfort: float = 1.0,
    limits: PaceLimits | None = None,
    stances=None,
    times=None,
    where: str = "path",
) -> PathTiming:
    """The time-optimal stamps of a path under the stance (see the module docstring), at ``comfort``.

    Args:
        robot: The robot.
        path: Configurations ``(N, nq)`` (Pinocchio), the stance's contacts fixed along them.
        stance: The contacts held (with their friction and, for soles on rungs, line corners).
        comfort: Fraction of the time-optimal speed in (0, 1].
        limits: The limits (default :class:`PaceLimits`).
        stances: Optionally a stance per configuration (``N``), each held from its configuration to
            the next (a contact being loaded or unloaded over part of the path).
        times: The path's current stamps [s] (only to name an instant in an error).
        where: What the path is, for errors (``"step 3 (add right_foot)"``).

    Returns:
        The :class:`PathTiming`: a stamp per configuration, rest at both ends.

    Raises:
        ConfigError: A comfort outside (0, 1], a malformed path.
        InfeasibleError: No timing makes the path feasible: names the path point, its time in
            ``times`` and the limit that cannot be met.
    """
    import toppra

    comfort = check_comfort(comfort)
    limits = limits if limits is not None else PaceLimits()
    path = np.asarray(path, float)
    if path.ndim != 2 or path.shape[1] != robot.nq or len(path) < 1 or not np.all(np.isfinite(path)):
        raise ConfigError(f"{where}: path must be a finite (N, {robot.nq}) array, got shape {path.shape}")
    n_pts = len(path)
    if stances is not None and len(stances) != n_pts:
        raise ConfigError(f"{where}: {len(stances)} stances for {n_pts} configurations")
    q0 = path[0]
    xs = np.array([pin.difference(robot.model, q0, q) for q in path])
    s_way = _chord(xs)
    if n_pts < 2 or s_way[-1] < 1e-9:
        return PathTiming(np.arange(n_pts) * 1e-3, 0.0, comfort)
    keep = np.concatenate([[True], np.diff(s_way) > 1e-9])  # coincident configurations share a stamp
    ss, xk = s_way[keep], xs[keep]
    spline = toppra.SplineInterpolator(ss, xk)
    grid = [ss[0]]
    for a, b in zip(ss[:-1], ss[1:], strict=True):
        m = max(1, int(math.ceil((b - a) / limits.grid_step)))
        grid += list(a + (b - a) * np.arange(1, m + 1) / m)
    grid = np.array(grid)
    grid[-1] = ss[-1]
    dx, ddx = spline(grid, 1), spline(grid, 2)
    vmax = np.full(robot.nv, np.inf)
    vmax[6:] = robot.velocity_limit * limits.velocity_scale
    tau_max = robot.torque_limit * limits.torque_scale
    way_index = np.searchsorted(s_way, grid, side="right") - 1  # the configuration each point follows
    way_index = np.clip(way_index, 0, n_pts - 1)
    cache: dict = {}

    def rows_of(k: int, margin: float) -> _StanceRows:
        st = stance if stances is None else stances[k]
        key = (id(st), margin)
        if key not in cache:
            cache[key] = (_StanceRows(robot, st, limits, margin), st)
        return cache[key][0]

    lps, F, G, x_vel, vel_joint = [], [], [], [], []
    for i, s in enumerate(grid):
        q = pin.integrate(robot.model, q0, spline(np.array([s]))[0])
        speed = np.abs(dx[i, 6:]) / vmax[6:]
        j = int(np.argmax(speed))
        x_cap = min(1e4, 1.0 / max(float(speed[j]), 1e-12) ** 2)
        u_cap = limits.accel_cap / max(float(np.max(np.abs(dx[i]))), 1e-9)
        k = int(way_index[i])
        hull, lp = None, None
        for margin in dict.fromkeys((limits.cop_margin, 0.0)):
            lp = _PointLP(robot, rows_of(k, margin), q, dx[i], ddx[i], (u_cap, x_cap), tau_max)
            hull = _polygon(lp, limits.tolerance)
            if hull is not None and _holds_rest(hull):
                break
        if hull is None:
            raise InfeasibleError(_no_timing(where, i, grid, s_way, times, lp.relaxation(), "at any speed"))
        f, g = _halfplanes(hull)
        F.append(f / np.array([u_cap, x_cap]))
        G.append(g)
        lps.append(lp)
        x_vel.append(x_cap)
        vel_joint.append(robot.joint_names[j])
    width = max(len(g) for g in G)
    Fp = np.zeros((len(grid), width, 2))
    Gp = np.ones((len(grid), width))
    for i, (f, g) in enumerate(zip(F, G, strict=True)):
        Fp[i, : len(g)], Gp[i, : len(g)] = f, g
    vlim = np.stack([-vmax, vmax], axis=1)
    vlim[:6] = [-1e6, 1e6]
    constraints = [toppra.constraint.JointVelocityConstraint(vlim), _polygons(Fp, Gp)]
    import logging

    logging.getLogger("toppra").setLevel(logging.ERROR)
    algo = toppra.algorithm.TOPPRA(constraints, spline, gridpoints=grid, solver_wrapper="seidel")
    sdd, sd, _, K = algo.compute_parameterization(0.0, 0.0, return_data=True)
    if sd is None or not np.all(np.isfinite(sd)):
        bad = _first_uncontrollable(K, lps)
        raise InfeasibleError(
            _no_timing(where, bad, grid, s_way, times, lps[bad].relaxation(at_rest=True), "and come to rest")
        )
    sd = np.maximum(sd, 0.0)
    dt = 2.0 * np.diff(grid) / np.maximum(sd[:-1] + sd[1:], 1e-12)
    t_grid = np.concatenate([[0.0], np.cumsum(dt)])
    binding = _binding(lps, grid, sdd, sd, Fp, Gp, x_vel, vel_joint, dt)
    t_way = np.interp(s_way, grid, t_grid)
    for k in range(1, n_pts):  # coincident configurations: strictly increasing stamps
        t_way[k] = max(t_way[k], t_way[k - 1] + 1e-4)
    return PathTiming(t_way / comfort, float(t_way[-1]), comfort, binding)


def _first_uncontrollable(K, lps) -> int:
    """The path point that no timing brings to rest from: the first whose controllable set is empty,
    or the last point whose polygon excludes rest."""
    if K is not None:
        bad = np.flatnonzero(~np.isfinite(np.asarray(K)).all(axis=1))
        if bad.size:
            return int(min(bad.max(), len(lps) - 1))
    return len(lps) - 1


def _no_timing(where, i, grid, s_way, times, names, how) -> str:
    frac = grid[i] / grid[-1] if grid[-1] > 0 else 0.0
    k = int(np.clip(np.searchsorted(s_way, grid[i], side="right") - 1, 0, len(s_way) - 1))
    at = f"path point {i} of {len(grid)} ({100 * frac:.0f} % of its length, after configuration {k}"
    if times is not None and len(times) == len(s_way):
        t = float(np.interp(grid[i], s_way, np.asarray(times, float)))
        at += f", t = {t:.2f} s of its current timing"
    limit = _labels(names, "a joint") or "equation of motion with the held contacts"
    return f"{where}: no timing makes the path feasible: at {at}) the {limit} cannot be met {how}"


def _binding(lps, grid, sdd, sd, F, G, x_vel, vel_joint, dt) -> tuple[tuple[str, float], ...]:
    """What binds over each interval of the time-optimal profile, as shares of its duration."""
    total = float(np.sum(dt))
    if total <= 0:
        return ()
    labels: list[str | None] = []
    for i in range(len(dt)):
        lp = lps[i]
        x = float(sd[i] ** 2)
        if x >= (1 - 1e-3) * x_vel[i] and x > 0:
            labels.append(f"velocity of {vel_joint[i]}")
            continue
        p = np.array([sdd[i] / lp.u_cap, x / lp.x_cap])
        slack = G[i] - (F[i] @ np.array([sdd[i], x]))
        active = np.flatnonzero(slack <= 1e-3 * max(1.0, float(np.abs(G[i]).max())))
        if active.size == 0:
            labels.append(None)
            continue
        normal = F[i][active[int(np.argmin(slack[active]))]] * np.array([lp.u_cap, lp.x_cap])
        normal /= max(float(np.linalg.norm(normal)), 1e-12)
        labels.append(_labels(lp.blocking(p, normal), vel_joint[i]))
    nxt = None
    for i in range(len(labels) - 1, -1, -1):  # an unconstrained interval is braking for what comes next
        if labels[i] is None:
            labels[i] = nxt
        nxt = labels[i]
    shares: dict[str, float] = defaultdict(float)
    for label, d in zip(labels, dt, strict=True):
        if label is not None:
            shares[label] += float(d) / total
    return tuple(sorted(shares.items(), key=lambda kv: -kv[1]))


def quasi_static_times(
    robot: Robot,
    path,
    *,
    speed: float = 0.3,
    base_speed: float = 0.2,
    base_rate: float = 0.5,
    min_dt: float = 0.02,
    min_duration: float = 0.5,
) -> np.ndarray:
    """Quasi-static time stamps [s] of a path of Pinocchio configurations ``(N, nq)`` (the old law).

    Each segment is given the time ``max(|dtheta_j| / (speed * v_max_j), |dp| / base_speed,
    |dr| / base_rate, min_dt)`` (every joint within ``speed`` of its velocity limit, the base
    within ``base_speed`` [m/s] and ``base_rate`` [rad/s]); the path is then traversed with a
    minimum-jerk profile over that normalized length (zero velocity and acceleration at both ends,
    peak speed 1.875x the mean, so the total is stretched by 1.875 to stay within the limits) and
    lasts at least ``min_duration`` [s].
    """
    path = np.asarray(path, float)
    seg = [0.0]
    vmax = speed * robot.velocity_limit
    for qa, qb in zip(path[:-1], path[1:], strict=True):
        xa, xb = x_from_q(qa), x_from_q(qb)
        seg.append(
            max(
                float(np.max(np.abs(xb[6:] - xa[6:]) / vmax)),
                float(np.linalg.norm(xb[:3] - xa[:3])) / base_speed,
                float(np.linalg.norm(xb[3:6] - xa[3:6])) / base_rate,
                min_dt,
            )
        )
    u = np.cumsum(seg)
    total = max(1.875 * u[-1], min_duration)
    tau = np.linspace(0.0, 1.0, 2001)
    s_of_tau = 10 * tau**3 - 15 * tau**4 + 6 * tau**5  # minimum-jerk progress
    times = total * np.interp(u / u[-1], s_of_tau, tau) if u[-1] > 0 else np.linspace(0.0, total, len(u))
    for i in range(1, len(times)):  # strictly increasing where the profile is flat at the ends
        times[i] = max(times[i], times[i - 1] + 1e-3)
    return times
