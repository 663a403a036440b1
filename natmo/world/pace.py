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

import dataclasses
import math
from collections import defaultdict
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.errors import ConfigError, InfeasibleError
from natmo.world.pace_polygons import PointLP, StanceRows, halfplanes, holds_rest, polygon, shrink_sole

if TYPE_CHECKING:
    from natmo.robot.contacts import Stance
    from natmo.robot.model import Robot

#: The fractions of :attr:`PaceLimits.cop_margin` tried in turn at a path point, the largest whose shrunk
#: soles hold the robot at rest there winning (measured on the ``stairs`` suite's seeds 3, 6, 7 and 8,
#: each executed with it: with only the whole margin or none, a step-up whose planned CoM came 2-3 cm
#: from a sole's edge was timed on the full sole, the CoP driven to its edge, and the robot fell).
COP_STEPS = (1.0, 2.0 / 3.0, 1.0 / 3.0)

__all__ = [
    "PaceLimits",
    "PathTiming",
    "raising_cap",
    "check_comfort",
    "time_optimal",
    "time_profile",
    "TimeProfile",
    "binding_shares",
    "shrink_sole",
    "MIN_INTERVALS",
    "ACCEL_CAP_MAX",
]

#: The fewest intervals a path is cut into: a rest-to-rest profile speeds up over the first ones.
MIN_INTERVALS = 16
#: The highest the acceleration cap is raised (doubling from :attr:`PaceLimits.accel_cap`) for a path
#: that cannot be timed under it [rad/s²] (a point the stance holds only while the path accelerates).
ACCEL_CAP_MAX = 160.0
#: An interval of the time-optimal profile longer than this [s] is a crawl: the profile ran at the most
#: speed it could into a point from which it can only creep on (TOPP-RA's greedy forward pass; measured
#: on ``walk`` seed 8, a swing's last 2 cm timed 242 s, and on ``stairs`` seed 4, 180 s: each robot
#: fell). Such a path is timed again with its path speed kept at :data:`CRAWL_SPEED` or more between
#: its ends, and keeps the shorter timing.
CRAWL_INTERVAL = 1.0
#: The path speed [ambient units/s] a re-timed crawl keeps at least at each point between its ends
#: (or half what the point's polygon allows, where that is less).
CRAWL_SPEED = 0.1
#: The floors tried, in turn, as fractions of :func:`_floor`'s, until the profile no longer crawls: a
#: point that cannot keep the full floor makes it infeasible (measured: a step onto a tread timed
#: 200 s, 192 s of them in its last interval, was 160 s at the full floor and at a tenth of it, and
#: 9.3 s at a hundredth).
CRAWL_FLOOR_SCALES = (1.0, 0.1, 0.01)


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
        cop_margin: Soles shrunk by this much on every side [m] (room for the controller's CoP
            feedback: measured on ``configs/terrain/stairs.yaml`` seed 1, at 1.5 cm the robot
            tipped over its sole in single support on the second tread; at 3 cm it climbed), at
            every path point where the shrunk soles still hold the robot at rest; elsewhere by the
            largest of its :data:`COP_STEPS` that does, or not at all (the planner's model).
        accel_cap: Largest acceleration of any path coordinate [rad/s², m/s²]: the joints'
            acceleration limit (the robot file states none). It bounds the polygons where nothing
            else does, and it is what keeps the whole-body controller tracking a ladder's limb moves:
            measured at 40 rad/s² (comfort 0.8), seeds 4 and 9 of ``natmo bench ladder-priors`` fell
            or overloaded a grasp; at 20 both climbed, 8 % slower. A path that cannot be timed under
            it (a posture held only while the path accelerates) gets it doubled, up to
            :data:`ACCEL_CAP_MAX`, and says so in its binding.
        grid_step: Largest spacing of the path points TOPP-RA checks [ambient units: m, rad].
        tolerance: Relative tolerance of the polygons' projection [-].
    """

    velocity_scale: float = 1.0
    torque_scale: float = 0.8
    grasp_scale: float = 0.8
    cop_margin: float = 0.03
    accel_cap: float = 20.0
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
        note: What else the timing needed (``"acceleration cap raised to 40"``), or ``""``.
    """

    times: np.ndarray
    optimal_duration: float
    comfort: float
    binding: tuple[tuple[str, float], ...] = ()
    note: str = ""

    @property
    def duration(self) -> float:
        return float(self.times[-1]) if len(self.times) else 0.0

    def summary(self, top: int = 3) -> str:
        """``"torque of RLEG_JOINT3 52 %, CoP at left_foot 31 %"`` (the ``top`` largest shares)."""
        text = ", ".join(f"{name} {100 * share:.0f} %" for name, share in self.binding[:top])
        return f"{text}; {self.note}" if self.note else text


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


def _label(names: list[tuple[float, tuple[str, str]]], velocity_joint: str) -> str | None:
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


@dataclass
class _Grid:
    """The path as TOPP-RA sees it: the spline over chord length, its points, and each point's LP."""

    spline: object
    s_way: np.ndarray  # chord length of each configuration
    grid: np.ndarray  # the points checked
    lps: list = None
    F: np.ndarray = None
    G: np.ndarray = None
    x_vel: list = None  # each point's x at the velocity limit
    vel_joint: list = None  # ... and the joint whose limit it is


def _grid(robot: Robot, path: np.ndarray, limits: PaceLimits) -> _Grid | None:
    """The spline through the path's tangent displacements and its points (None: the path does not move)."""
    import toppra

    q0 = path[0]
    xs = np.array([pin.difference(robot.model, q0, q) for q in path])
    s_way = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xs, axis=0), axis=1))])
    if len(path) < 2 or s_way[-1] < 1e-9:
        return None
    keep = np.concatenate([[True], np.diff(s_way) > 1e-9])  # coincident configurations share a stamp
    ss = s_way[keep]
    step = min(limits.grid_step, ss[-1] / MIN_INTERVALS)  # rest to rest needs intervals to speed up in
    grid = [ss[0]]
    for a, b in zip(ss[:-1], ss[1:], strict=True):
        m = max(1, int(math.ceil((b - a) / step - 1e-9)))
        grid += list(a + (b - a) * np.arange(1, m + 1) / m)
    grid = np.array(grid)
    grid[-1] = ss[-1]
    return _Grid(toppra.SplineInterpolator(ss, xs[keep]), s_way, grid)


def _polygons_of(robot, g: _Grid, q0, stance_of, limits: PaceLimits, where: str, times) -> None:
    """Every point's polygon: soles shrunk by the largest of the CoP margin's :data:`COP_STEPS` that still
    holds the robot at rest there, else the soles as they are."""
    dx, ddx = g.spline(g.grid, 1), g.spline(g.grid, 2)
    vmax = robot.velocity_limit * limits.velocity_scale
    tau_max = robot.torque_limit * limits.torque_scale
    follows = np.clip(np.searchsorted(g.s_way, g.grid, side="right") - 1, 0, len(g.s_way) - 1)
    cache: dict = {}
    data, config = robot.model.createData(), robot.configuration()  # the points' dynamics (PointLP)
    g.lps, F, G, g.x_vel, g.vel_joint = [], [], [], [], []
    for i, s in enumerate(g.grid):
        q = pin.integrate(robot.model, q0, g.spline(np.array([s]))[0])
        speed = np.abs(dx[i, 6:]) / vmax
        j = int(np.argmax(speed))
        caps = (limits.accel_cap / max(float(np.max(np.abs(dx[i]))), 1e-9), min(1e4, 1.0 / max(speed[j], 1e-12) ** 2))
        st = stance_of(int(follows[i]))
        hull = lp = None
        for margin in dict.fromkeys((*(limits.cop_margin * k for k in COP_STEPS), 0.0)):
            if (id(st), margin) not in cache:
                cache[(id(st), margin)] = (StanceRows(robot, st, limits, margin), st)
            lp = PointLP(robot, cache[(id(st), margin)][0], q, dx[i], ddx[i], caps, tau_max, data, config)
            hull = polygon(lp, limits.tolerance)
            if hull is not None and holds_rest(hull):
                break
        if hull is None:
            raise InfeasibleError(_no_timing(where, i, g, times, lp.relaxation(), "at any speed"))
        lp.hull = hull
        f, h = halfplanes(hull)
        f = f / np.array(caps)  # in (u, x): rows of unit norm, for toppra's solver
        norm = np.maximum(np.linalg.norm(f, axis=1), 1e-300)
        F.append(f / norm[:, None])
        G.append(h / norm)
        g.lps.append(lp)
        g.x_vel.append(caps[1])
        g.vel_joint.append(robot.joint_names[j])
    width = max(len(h) for h in G)
    g.F, g.G = np.zeros((len(g.grid), width, 2)), np.ones((len(g.grid), width))
    for i, (f, h) in enumerate(zip(F, G, strict=True)):
        g.F[i, : len(h)], g.G[i, : len(h)] = f, h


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
    comfort = check_comfort(comfort)
    limits = limits if limits is not None else PaceLimits()
    path = np.asarray(path, float)
    if path.ndim != 2 or path.shape[1] != robot.nq or len(path) < 1 or not np.all(np.isfinite(path)):
        raise ConfigError(f"{where}: path must be a finite (N, {robot.nq}) array, got shape {path.shape}")
    if stances is not None and len(stances) != len(path):
        raise ConfigError(f"{where}: {len(stances)} stances for {len(path)} configurations")
    stance_of = (lambda k: stance) if stances is None else stances.__getitem__
    timed, note = raising_cap(limits, lambda lim: _time_optimal(robot, path, stance_of, lim, times, where))
    return dataclasses.replace(timed, times=timed.times / comfort, comfort=comfort, note=note)


def raising_cap(limits: PaceLimits, timing):
    """``(timing(limits), note)``, the acceleration cap doubled while ``timing`` finds the path
    infeasible under it, up to :data:`ACCEL_CAP_MAX` (the physical limits are never raised); the note
    says where it was raised (``""``: not)."""
    cap = limits.accel_cap
    while True:
        try:
            result = timing(replace(limits, accel_cap=cap))
        except InfeasibleError:
            if cap * 2 > ACCEL_CAP_MAX:
                raise
            cap *= 2
            continue
        return result, (f"acceleration cap raised to {cap:g}" if cap > limits.accel_cap else "")


def _time_optimal(robot: Robot, path: np.ndarray, stance_of, limits: PaceLimits, times, where: str) -> PathTiming:
    """:func:`time_optimal` at comfort 1 under one set of limits."""
    prof = time_profile(robot, path, stance_of, limits, times, where)
    if prof is None:
        return PathTiming(np.arange(len(path)) * 1e-3, 0.0, 1.0)
    return PathTiming(prof.t_way, float(prof.t_way[-1]), 1.0, binding_shares(prof.labels, prof.dt))


@dataclass
class TimeProfile:
    """A path's time-optimal profile at comfort 1: its grid, the path speed and acceleration at the grid's
    points, each interval's duration and what binds over it, and the configurations' stamps."""

    g: _Grid
    sdd: np.ndarray
    sd: np.ndarray
    dt: np.ndarray
    labels: list
    t_way: np.ndarray


def time_profile(
    robot: Robot, path: np.ndarray, stance_of, limits: PaceLimits, times, where: str
) -> TimeProfile | None:
    """The time-optimal profile of a path from rest to rest at comfort 1 (None: the path does not move):
    ``stance_of(i)`` is the stance held from configuration ``i`` to the next (see :func:`time_optimal`)."""
    import logging

    import toppra

    g = _grid(robot, path, limits)
    if g is None:
        return None
    _polygons_of(robot, g, path[0], stance_of, limits, where, times)
    vel = robot.velocity_limit * limits.velocity_scale
    vlim = np.full((robot.nv, 2), [-1e6, 1e6])  # the base: no limit of its own
    vlim[6:] = np.stack([-vel, vel], axis=1)
    logging.getLogger("toppra").setLevel(logging.ERROR)
    sdd, sd, dt = _unhalted(toppra, g, vlim, where, times)
    t_way = np.interp(g.s_way, g.grid, np.concatenate([[0.0], np.cumsum(dt)]))
    for k in range(1, len(path)):  # coincident configurations: strictly increasing stamps
        t_way[k] = max(t_way[k], t_way[k - 1] + 1e-4)
    return TimeProfile(g, sdd, sd, dt, _labels(g, sdd, sd), t_way)


def _unhalted(toppra, g: _Grid, vlim, where: str, times):
    """``(sdd, sd, dt)``: the time-optimal profile, or where it crawls (an interval longer than
    :data:`CRAWL_INTERVAL`), the profile kept moving (:func:`_floor`) if that one is shorter."""
    best = _profile(toppra, g, vlim, where, times)
    for scale in CRAWL_FLOOR_SCALES:
        if best[2].max() <= CRAWL_INTERVAL:
            break
        try:
            floored = _profile(toppra, g, vlim, where, times, scale * _floor(g))
        except InfeasibleError:  # a point that cannot keep that speed: a lower floor
            continue
        if floored[2].sum() < best[2].sum():
            best = floored
    return best


def _profile(toppra, g: _Grid, vlim, where: str, times, floor=None):
    """``(sdd, sd, dt)`` of the time-optimal profile over the grid's polygons (with ``floor``: the path
    speed² kept at or above it at each interior point)."""
    F, G = g.F, g.G
    if floor is not None:
        F = np.concatenate([F, np.tile([0.0, -1.0], (len(g.grid), 1, 1))], axis=1)
        G = np.concatenate([G, -floor[:, None]], axis=1)
    constraints = [toppra.constraint.JointVelocityConstraint(vlim), _polygons(F, G)]
    algo = toppra.algorithm.TOPPRA(constraints, g.spline, gridpoints=g.grid, solver_wrapper="seidel")
    sdd, sd, _, _ = algo.compute_parameterization(0.0, 0.0, return_data=True)
    if sd is None or not np.all(np.isfinite(sd)):  # toppra's solver gives up on thin polygons: the exact passes
        sdd, sd, bad = _reachability(g, floor)
        if bad is not None:
            how = "at rest, and no speed carries the path past it"
            raise InfeasibleError(_no_timing(where, bad, g, times, g.lps[bad].relaxation(at_rest=True), how))
    sd = np.maximum(sd, 0.0)
    dt = 2.0 * np.diff(g.grid) / np.maximum(sd[:-1] + sd[1:], 1e-12)
    stuck = np.flatnonzero(sd[:-1] + sd[1:] < 1e-9)
    if stuck.size:  # two points in a row at rest: the path stops there for good
        i = int(stuck[0]) + 1
        how = "at any speed but rest, and the path cannot pass it at rest"
        raise InfeasibleError(_no_timing(where, i, g, times, g.lps[i].relaxation(), how))
    return sdd, sd, dt


def _floor(g: _Grid) -> np.ndarray:
    """The path speed² each interior point keeps at least (:data:`CRAWL_SPEED`, or half what its polygon
    allows); 0 at the ends, where the path is at rest."""
    x_max = np.array([float(np.max(lp.hull[:, 1])) * lp.x_cap for lp in g.lps])
    floor = np.minimum(CRAWL_SPEED**2, 0.5 * x_max)
    floor[0] = floor[-1] = 0.0
    return floor


def _clip(poly: np.ndarray, a: np.ndarray, b: float) -> np.ndarray:
    """The convex polygon (vertices ``(u, x)``, in order; a segment or a point too) cut to ``a . p <= b``."""
    out = []
    n = len(poly)
    for k in range(n):
        p, q = poly[k], poly[(k + 1) % n]
        fp, fq = float(a @ p - b), float(a @ q - b)
        if fp <= 0:
            out.append(p)
        if (fp < 0 < fq or fq < 0 < fp) and n > 1:
            out.append(p + (q - p) * (fp / (fp - fq)))
    return np.array(out).reshape(-1, 2)


def _reachability(g: _Grid, floor=None):
    """TOPP-RA's two passes done exactly on the polygons (their vertices clipped by the reachability
    strips, and by ``x >= floor``): ``(sdd, sd, None)``, or ``(None, None, i)`` with ``i`` the last point
    that cannot reach rest."""
    polys = [g.lps[i].hull * np.array([g.lps[i].u_cap, g.lps[i].x_cap]) for i in range(len(g.grid))]
    if floor is not None:
        polys = [_clip(p, np.array([0.0, -1.0]), -f) for p, f in zip(polys, floor, strict=True)]
    delta = np.diff(g.grid)
    n, eps = len(g.grid), 1e-9
    K = np.zeros((n, 2))
    bottom = _clip(polys[-1], np.array([0.0, 1.0]), eps)  # at rest at the end
    if len(bottom) == 0:
        return None, None, n - 1
    for i in range(n - 2, -1, -1):
        lo, hi = K[i + 1]
        cut = _clip(_clip(polys[i], np.array([2 * delta[i], 1.0]), hi + eps), -np.array([2 * delta[i], 1.0]), eps - lo)
        if len(cut) == 0:
            return None, None, i
        K[i] = max(0.0, float(cut[:, 1].min())), max(0.0, float(cut[:, 1].max()))
    if K[0, 0] > eps:
        return None, None, 0
    x, sdd = np.zeros(n), np.zeros(n - 1)
    for i in range(n - 1):
        lo, hi = K[i + 1]
        row = _clip(_clip(polys[i], np.array([0.0, 1.0]), x[i] + eps), np.array([0.0, -1.0]), eps - x[i])
        u_hi = float(row[:, 0].max()) if len(row) else 0.0
        u = min(u_hi, (hi - x[i]) / (2 * delta[i]))
        sdd[i] = u
        x[i + 1] = min(max(x[i] + 2 * delta[i] * u, lo), hi)
    return sdd, np.sqrt(np.maximum(x, 0.0)), None


def _no_timing(where: str, i: int, g: _Grid, times, names, how: str) -> str:
    """The message of a path that no timing makes feasible, naming the point, the instant and the limit."""
    frac = g.grid[i] / g.grid[-1] if g.grid[-1] > 0 else 0.0
    k = int(np.clip(np.searchsorted(g.s_way, g.grid[i], side="right") - 1, 0, len(g.s_way) - 1))
    at = f"path point {i} of {len(g.grid)} ({100 * frac:.0f} % of its length, after configuration {k}"
    if times is not None and len(times) == len(g.s_way):
        at += f", t = {float(np.interp(g.grid[i], g.s_way, np.asarray(times, float))):.2f} s of its current timing"
    limit = _label(names, "a joint") or "equation of motion with the held contacts"
    return f"{where}: no timing makes the path feasible: at {at}) the {limit} cannot be met {how}"


def _labels(g: _Grid, sdd, sd) -> list[str | None]:
    """What binds over each interval of the time-optimal profile (an unconstrained interval: what it brakes for)."""
    labels: list[str | None] = []
    for i in range(len(g.grid) - 1):
        lp, x = g.lps[i], float(sd[i] ** 2)
        if x > 0 and x >= (1 - 1e-3) * g.x_vel[i]:
            labels.append(f"velocity of {g.vel_joint[i]}")
            continue
        slack = g.G[i] - g.F[i] @ np.array([sdd[i], x])
        rest = g.F[i][:, 1] < -0.999  # the edge x >= 0 is rest, not a limit
        active = np.flatnonzero((slack <= 1e-3 * max(1.0, float(np.abs(g.G[i]).max()))) & ~rest)
        if active.size == 0:
            labels.append(None)
            continue
        normal = g.F[i][active[int(np.argmin(slack[active]))]] * np.array([lp.u_cap, lp.x_cap])
        normal /= max(float(np.linalg.norm(normal)), 1e-12)
        point = np.array([sdd[i] / lp.u_cap, x / lp.x_cap])
        labels.append(_label(lp.blocking(point, normal), g.vel_joint[i]))
    nxt = None
    for i in range(len(labels) - 1, -1, -1):  # an unconstrained interval brakes for what comes next
        labels[i] = nxt = labels[i] if labels[i] is not None else nxt
    return labels


def binding_shares(labels, dt) -> tuple[tuple[str, float], ...]:
    """The labels' shares of the intervals' total duration, largest first."""
    total = float(np.sum(dt))
    if total <= 0:
        return ()
    shares: dict[str, float] = defaultdict(float)
    for label, d in zip(labels, dt, strict=True):
        if label is not None:
            shares[label] += float(d) / total
    return tuple(sorted(shares.items(), key=lambda kv: -kv[1]))
