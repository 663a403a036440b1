"""The constraint polygons of time-optimal path parameterization (:mod:`natmo.world.pace`).

At one point of a path, the pairs ``(u, x) = (s̈, ṡ²)`` that some admissible contact force makes
dynamically feasible form a convex polygon: the projection onto the plane of the polytope in
``(u, x, f)`` cut by the equation of motion's base rows, the friction pyramids (a sole's centre of
pressure inside it, a rung's line), the grasp bounds and the joint torque limits. :class:`PointLP`
holds those rows (in normalized units: ``u / u_cap``, ``x / x_cap``, forces in robot weights) and
solves its LPs with DAQP; :func:`polygon` projects by support LPs, refining each edge until the
next support point is within a tolerance (Bretl and Lall's incremental projection). The hull of
points found by LPs lies inside the true polygon: a timing within it is feasible. The LP's
multipliers name what binds (:meth:`PointLP.blocking`) and, where nothing is feasible, what a
uniform relaxation must lift (:meth:`PointLP.relaxation`).
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.robot.contacts import HandGrasp, Stance, shrink_sole

if TYPE_CHECKING:
    from natmo.robot.model import Robot
    from natmo.world.pace import PaceLimits

__all__ = ["StanceRows", "PointLP", "polygon", "halfplanes", "holds_rest", "shrink_sole", "INF"]

INF = 1e30
_COMPONENTS = ("force x", "force y", "force z", "moment x", "moment y", "moment z")


# ---------------------------------------------------------------------------------------- the LPs
class StanceRows:
    """The constant rows of a stance's contact forces (in units of the robot's weight) and their names."""

    def __init__(self, robot: Robot, stance: Stance, limits: PaceLimits, margin: float):
        self.stance = Stance([shrink_sole(c, margin) for c in stance.contacts])
        w = robot.mass * 9.81
        self.g = self.stance.wrench_map()
        c, lo, hi = self.stance.force_rows()
        bounded = np.isfinite(lo) & np.isfinite(hi)
        self.c = c
        self.lo = np.where(bounded, lo * limits.grasp_scale, lo) / w
        self.hi = np.where(bounded, hi * limits.grasp_scale, np.minimum(hi, INF)) / w
        self.lo = np.maximum(self.lo, -INF)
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


class PointLP:
    """The LP rows of one path point: variables ``(û, x̂, φ)`` with ``u = û u_cap``, ``x = x̂ x_cap`` and
    ``φ`` the contact forces in units of the robot's weight.

    ``data``: the Pinocchio data (of the robot's model) its inverse dynamics run in, and
    ``config``: the :class:`~natmo.robot.Configuration` its contact Jacobians are read from (moved
    to ``q``), the caller's (the timing of a path passes the same for all its points); new ones
    when None.
    """

    def __init__(self, robot: Robot, rows: StanceRows, q, dx, ddx, caps, tau_max, data=None, config=None):
        self._joint_names = tuple(robot.joint_names)
        model = robot.model
        data = model.createData() if data is None else data
        config = robot.configuration(q) if config is None else config.update(q)
        nv = robot.nv
        z = np.zeros(nv)
        gq = pin.rnea(model, data, q, z, z).copy()
        a = pin.rnea(model, data, q, z, dx) - gq  # M x'
        b = pin.rnea(model, data, q, dx, ddx) - gq  # M x'' + C(q, x') x'
        jg = rows.stance.frame_jacobians(config).T @ rows.g  # (nv, n_force)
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
                if bound >= INF / 2:
                    continue
                row = np.zeros(n + 1)
                row[:n] = side * self.A[r]
                row[-1] = -scale[k]
                rows_a.append(row[None])
                rows_lo.append([-INF])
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
                if abs(x[0]) > 0.5:  # at the cap, not at rest
                    out[("acceleration", "cap")] += dual[r]
            elif x[1] > 0.5:  # x at the speed cap (x = 0 is rest, not a limit)
                out[("velocity", "cap")] += dual[r]
        return sorted(((v, k) for k, v in out.items()), reverse=True)


def hull_of(points: list[np.ndarray], tol: float) -> np.ndarray:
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


def polygon(lp: PointLP, tol: float) -> np.ndarray | None:
    """The vertices (CCW, ``(û, x̂)``) of the point's feasible polygon, to ``tol`` (None: empty)."""
    angles = np.linspace(0.0, 2 * np.pi, 8, endpoint=False)
    pts = []
    for a in angles:
        p = lp.support((math.cos(a), math.sin(a)))
        if p is None:
            return None
        pts.append(p)
    hull = hull_of(pts, 1e-7)
    for _ in range(8):
        if len(hull) < 2:  # a point (a segment is refined along both of its normals)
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
        hull = hull_of(list(hull) + new, 1e-7)
    return hull


def holds_rest(hull: np.ndarray) -> bool:
    """Whether the polygon holds ``(0, 0)``: the robot at rest, neither moving nor accelerating."""
    if len(hull) < 3:
        return bool(np.any(np.linalg.norm(hull, axis=1) < 1e-6))
    f, g = halfplanes(hull)
    return bool(np.all(g >= -1e-6))


def halfplanes(hull: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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
