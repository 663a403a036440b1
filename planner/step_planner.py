"""Planning the motion of one step on the stance's OMPL constrained space.

The step moves from a start configuration to a transition configuration while the stance's
contacts stay fixed. :class:`SampledRRTConnect` is an RRT-Connect written as a Python
:class:`ompl.base.Planner` subclass, because OMPL's RRT-family planners draw from the space's own
state sampler, which the Python bindings cannot replace (``ProjectedStateSpace`` has no
``setStateSamplerAllocator``), while the point of the prior is to change *only* the sampler. It
uses OMPL for everything else: the :class:`~ompl.base.ProjectedStateSpace`, OMPL's Newton
projection of samples and extensions onto the manifold, and the
:class:`~ompl.base.ConstrainedSpaceInformation`'s motion validator (a discrete geodesic with a
validity check every ``delta``). All its randomness comes from a numpy Generator, so a seed gives
the same path; stock planners (``og.RRTConnect``, ``og.PRM``) run on the same spaces for reference
(:func:`stock_planner`) but draw from OMPL's global RNG.

The prior samplers (``primitive``, ``interpolated``) first check the adapted nominal path as it
is; where it is valid (every waypoint and every motion between them) it is the step's path, with
0 samples and no shortcutting (the primitive's motion is kept). Otherwise the path's valid ends
seed RRT-Connect's two trees (:func:`valid_ends`: the longest valid chain of waypoints out of the
start, and the longest one into the goal), and the prior draws most of its samples around the
part between them, the part that needs repair. ``fixed`` stops at the first check.

Post-processing: :func:`shortcut` (random shortcuts checked with the constrained motion
validator, so the path stays on the stance; not applied to a nominal path taken as is),
:func:`densify` (projected interpolation, every added point re-checked) and
:func:`~natmo.world.pacing.pace_path` (time-optimal under the stance's joint velocity, torque and
contact wrench limits, TOPP-RA, at a comfort fraction; :func:`time_parameterize` keeps the
quasi-static law for the search's estimates).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
import ompl.base as ob
import ompl.geometric as og

from natmo.errors import ConfigError, InfeasibleError
from natmo.planner.constraint import StanceSpace
from natmo.planner.samplers import (
    NominalPath,
    PriorSampler,
    Sampler,
    StateSampler,
    UniformSampler,
    adapt_nominal_path,
)
from natmo.robot.configuration import q_from_x, x_from_q
from natmo.world.pace import time_optimal
from natmo.world.pacing import DEFAULT_COMFORT, QUASI_STATIC, PaceOptions, pace_path, quasi_static_times
from natmo.world.plan import StepStats

if TYPE_CHECKING:
    from natmo.robot.contacts import Stance
    from natmo.robot.model import Robot
    from natmo.world.validity import StepValidity

__all__ = [
    "solve_step",
    "SampledRRTConnect",
    "StepOutcome",
    "run_planner",
    "check_fixed_path",
    "shortcut",
    "densify",
    "time_parameterize",
    "stock_planner",
    "NatmoValidStateSampler",
    "set_validity_checker",
    "path_with_ends",
]


@dataclass
class StepOutcome:
    """The planned motion of one step (or why it failed).

    Attributes:
        success: A path was found.
        waypoints: Ambient vectors of the path, ``(N, n)`` (empty on failure).
        stats: What the planner measured (:class:`~natmo.world.plan.StepStats`).
        reason: Why it failed (``""`` on success).
    """

    success: bool
    waypoints: np.ndarray
    stats: StepStats = field(default_factory=lambda: StepStats())
    reason: str = ""


class _Tree:
    def __init__(self, n: int):
        self.x = np.empty((64, n))
        self.states: list = []
        self.parent: list[int] = []

    def add(self, x: np.ndarray, state, parent: int) -> int:
        k = len(self.states)
        if k == len(self.x):
            self.x = np.vstack([self.x, np.empty_like(self.x)])
        self.x[k] = x
        self.states.append(state)
        self.parent.append(parent)
        return k

    def nearest(self, x: np.ndarray) -> int:
        d = self.x[: len(self.states)] - x
        return int(np.argmin(np.einsum("ij,ij->i", d, d)))

    def branch(self, k: int) -> list[int]:
        out = []
        while k >= 0:
            out.append(k)
            k = self.parent[k]
        return out


class SampledRRTConnect(ob.Planner):
    """RRT-Connect on a :class:`StanceSpace`, drawing from a natmo :class:`~natmo.planner.samplers.StateSampler`.

    Each iteration draws an ambient sample, projects it onto the stance (OMPL's Newton
    projection), extends one tree toward it by at most ``step`` (the new point projected as
    well, the motion checked by OMPL's constrained motion validator) and greedily connects the
    other tree to the new node; the trees swap roles every iteration.

    Args:
        space: The step's constrained space (its ``si`` carries the validity checker).
        sampler: Where samples come from.
        rng: Numpy generator for the sampler.
        step: Largest extension in ambient units.
        max_samples: Stop after this many samples (None: only the time limit).
    """

    def __init__(
        self,
        space: StanceSpace,
        sampler: StateSampler,
        rng: np.random.Generator,
        *,
        step: float = 0.4,
        max_samples: int | None = None,
    ):
        super().__init__(space.si, f"SampledRRTConnect[{sampler.name}]")
        self.space = space
        self.sampler = sampler
        self.rng = rng
        self.step = step
        self.max_samples = max_samples
        self.stats: dict = {}
        self.result: np.ndarray | None = None
        self._trees: list[_Tree] = []

    def clear(self) -> None:
        """Drop the trees (and the OMPL states they hold)."""
        super().clear()
        self._trees = []
        self.result = None

    def _extend(self, tree: _Tree, target: np.ndarray, target_state=None) -> tuple[str, int]:
        """Extend ``tree`` toward ``target``: ("reached" | "advanced" | "trapped", node index)."""
        k = tree.nearest(target)
        x_near = tree.x[k]
        d = float(np.linalg.norm(target - x_near))
        if d < 1e-9:
            return "reached", k
        if d <= self.step:
            x_new, s_new, status = target, target_state, "reached"
        else:
            x_new = self.space.project(x_near + (target - x_near) * (self.step / d))
            if x_new is None:
                self.stats["projections_failed"] += 1
                return "trapped", k
            s_new, status = None, "advanced"
        if s_new is None:
            s_new = self.space.state(x_new)
        si = self.space.si
        if (status == "advanced" or target_state is None) and not si.isValid(s_new):
            return "trapped", k
        if not si.checkMotion(tree.states[k], s_new):
            return "trapped", k
        return status, tree.add(x_new, s_new, k)

    def plan(self, start: np.ndarray, goal: np.ndarray, stop, *, prefix=(), suffix=()) -> np.ndarray | None:
        """Plan between two ambient vectors on the manifold until ``stop()``; the path ``(N, n)`` or None.

        ``prefix`` and ``suffix`` are chains of valid points (each motion valid) that the start's and the
        goal's trees begin with: ``start, *prefix`` and ``*suffix, goal``.
        """
        t0 = time.perf_counter()
        space = self.space
        n = space.robot.nv
        a, b = _Tree(n), _Tree(n)
        a.add(start, space.state(start), -1)
        for x in prefix:
            a.add(x, space.state(x), len(a.states) - 1)
        b.add(goal, space.state(goal), -1)
        for x in reversed(list(suffix)):
            b.add(x, space.state(x), len(b.states) - 1)
        self._trees = [a, b]
        self.stats = {"samples": 0, "projections_failed": 0, "iterations": 0}
        self.result = None
        from_start = True
        while not stop():
            if self.max_samples is not None and self.stats["samples"] >= self.max_samples:
                break
            self.stats["iterations"] += 1
            self.stats["samples"] += 1
            x = space.project(self.sampler.sample(self.rng))
            if x is None:
                self.stats["projections_failed"] += 1
                continue
            res, k = self._extend(a, x)
            if res == "trapped":
                self.sampler.failed()
            else:
                x_new, s_new = a.x[k], a.states[k]
                while True:
                    res_b, kb = self._extend(b, x_new, s_new)
                    if res_b != "advanced" or stop():
                        break
                if res_b == "reached":
                    path_a = [a.x[i] for i in reversed(a.branch(k))]
                    path_b = [b.x[i] for i in b.branch(kb)]
                    path = path_a + path_b[1:]
                    if not from_start:
                        path = path[::-1]
                    self.result = np.array(path)
                    break
            a, b = b, a
            from_start = not from_start
        self.stats["nodes"] = sum(len(t.states) for t in self._trees)
        self.stats["time"] = time.perf_counter() - t0
        self._trees = []
        return self.result

    def solve(self, ptc) -> ob.PlannerStatus:
        """OMPL entry point: plan from the problem's start state to its goal state (a ``GoalState``)."""
        if isinstance(ptc, int | float):  # called from Python with a time limit [s]
            limit = time.perf_counter() + float(ptc)

            def ptc() -> bool:
                return time.perf_counter() > limit

        pdef = self.getProblemDefinition()
        space = self.space
        path = self.plan(space.x(pdef.getStartState(0)), space.x(pdef.getGoal().getState()), ptc)
        if path is None:
            return ob.PlannerStatus(ob.PlannerStatus.PlannerStatusType.TIMEOUT)
        states = [space.state(x) for x in path]
        pdef.addSolutionPath(og.PathGeometric(space.si, states), False, 0.0, self.getName())
        return ob.PlannerStatus(ob.PlannerStatus.PlannerStatusType.EXACT_SOLUTION)


def solve_step(
    robot: Robot,
    stance: Stance,
    validity: StepValidity,
    *,
    q_start: np.ndarray,
    q_goal: np.ndarray,
    sampler: Sampler | str,
    nominal: NominalPath,
    rng: np.random.Generator,
    time_limit: float,
    base_box: tuple[np.ndarray, np.ndarray],
    max_samples: int | None = None,
    shortcut_attempts: int = 30,
    keep_nominal: bool = False,
    repair: bool = True,
    pacing: PaceOptions | None = None,
) -> tuple[StepOutcome, np.ndarray | None, np.ndarray | None]:
    """Plan one step end to end: sampler, planner, shortcutting, densifying, time stamps.

    Args:
        robot: The robot.
        stance: The stance held during the step.
        validity: The step's validity test.
        q_start, q_goal: The step's ends (valid, on the stance).
        sampler: A :class:`~natmo.planner.samplers.Sampler` (or its name).
        nominal: The step's nominal path (used by all but ``"uniform"``).
        rng: Numpy generator (sampling and shortcutting).
        time_limit: Planning time limit [s].
        base_box: Bounds of the base position [m].
        max_samples: Sample budget (None: time only).
        shortcut_attempts: Random shortcut attempts.
        keep_nominal: Keep a nominal path that is valid as it is (no shortcutting).
        repair: Seed the trees with the nominal path's valid ends and sample mostly between them
            (False: trees from the two ends only, samples around the whole path).
        pacing: How the path is timed (:class:`~natmo.world.pacing.PaceOptions`; default: time-optimal).

    Returns:
        ``(outcome, path, times)``: the outcome (its statistics say how it is timed, what binds), the
        path ``(N, nq)`` ending with its hold and its stamps [s] (both None on failure).
    """
    space = StanceSpace(robot, stance, base_box=base_box)
    try:
        if sampler == Sampler.UNIFORM:
            outcome = run_planner(
                space, validity, q_start, q_goal, UniformSampler(space.low, space.high), rng=rng,
                time_limit=time_limit, max_samples=max_samples,
            )  # fmt: skip
        else:
            waypoints = path_with_ends(adapt_nominal_path(nominal, space), q_start, q_goal)
            outcome = check_fixed_path(space, validity, waypoints)
            if sampler != Sampler.FIXED and not outcome.success:  # the prior: sample around the path
                checks, rejected = outcome.stats.validity_checks, outcome.reason
                prefix, suffix, focus = (), (), None
                if repair:
                    checks0 = validity.checks
                    ia, ib = valid_ends(space, validity, waypoints)
                    checks += validity.checks - checks0
                    prefix, suffix, focus = waypoints[1 : ia + 1], waypoints[ib:-1], (ia, ib)
                outcome = run_planner(
                    space, validity, q_start, q_goal, PriorSampler(waypoints, space.low, space.high, focus=focus),
                    rng=rng, time_limit=time_limit, max_samples=max_samples, prefix=prefix, suffix=suffix,
                )  # fmt: skip
                outcome.stats.validity_checks += checks
                outcome.stats.nominal_as_is = False
                outcome.stats.nominal_rejected = rejected
            else:
                outcome.stats.nominal_as_is = outcome.success
        if not outcome.success:
            return outcome, None, None
        pts = outcome.waypoints
        if sampler == Sampler.UNIFORM or not (keep_nominal and outcome.stats.nominal_as_is):
            pts = shortcut(space, pts, rng=rng, attempts=shortcut_attempts)
        path = np.array([q_from_x(x) for x in densify(space, validity, pts)])
        path[0], path[-1] = q_start, q_goal
        if sampler != Sampler.UNIFORM:
            outcome.stats.nominal_distance = nominal_distance(path, waypoints)
        return _timed(robot, stance, outcome, path, pacing)
    finally:
        space.clear()


def _timed(robot: Robot, stance: Stance, outcome: StepOutcome, path: np.ndarray, pacing: PaceOptions | None):
    """The outcome, path and stamps of a planned path timed for its stance (:func:`~natmo.world.pacing.pace_path`).

    A path whose time-optimal timing does not exist (a point between the checked configurations that
    the stance cannot hold, on a marginal stance) keeps the quasi-static law, and its statistics say
    why (``binding``): the search's outcome does not depend on the timing.
    """
    try:
        paced = pace_path(robot, path, stance, options=pacing, where="the step's path")
    except InfeasibleError as exc:
        paced = pace_path(robot, path, stance, options=PaceOptions(timing=QUASI_STATIC))
        paced = replace(paced, binding=f"no time-optimal timing ({exc})")
    outcome.stats = paced.stats(outcome.stats)
    return outcome, paced.path, paced.times


def nominal_distance(path: np.ndarray, nominal: np.ndarray) -> float:
    """RMS joint-space distance [rad] of a path ``(N, nq)`` from a nominal path of ambient vectors:
    each point's distance to the nearest nominal waypoint's joints."""
    joints = np.asarray(nominal)[:, 6:]
    d = np.linalg.norm(np.asarray(path)[:, None, 7:] - joints[None, :, :], axis=2).min(axis=1)
    return float(np.sqrt(np.mean(d**2)))


def path_with_ends(waypoints: np.ndarray, q_start, q_goal) -> np.ndarray:
    """Ambient waypoints from ``q_start``'s to ``q_goal``'s vector: those of ``waypoints`` that are not
    (within 1e-6) an end, between the two ends."""
    xs, xg = x_from_q(q_start), x_from_q(q_goal)
    pts = [xs] + [w for w in waypoints if np.linalg.norm(w - xs) > 1e-6 and np.linalg.norm(w - xg) > 1e-6] + [xg]
    return np.array(pts)


def run_planner(
    space: StanceSpace,
    validity: StepValidity,
    q_start: np.ndarray,
    q_goal: np.ndarray,
    sampler: StateSampler,
    *,
    rng: np.random.Generator,
    time_limit: float,
    max_samples: int | None = None,
    prefix=(),
    suffix=(),
) -> StepOutcome:
    """Plan one step with :class:`SampledRRTConnect` and return its path and statistics.

    ``prefix``/``suffix``: valid chains the start's and the goal's trees begin with (see
    :meth:`SampledRRTConnect.plan`).
    """
    set_validity_checker(space, validity)
    checks0 = validity.checks
    if np.linalg.norm(x_from_q(q_goal) - x_from_q(q_start)) < 1e-9:  # nothing to plan
        return StepOutcome(True, np.array([x_from_q(q_start), x_from_q(q_goal)]), StepStats(nodes=1))
    planner = SampledRRTConnect(space, sampler, rng, max_samples=max_samples)
    deadline = time.perf_counter() + float(time_limit)
    path = planner.plan(
        x_from_q(q_start), x_from_q(q_goal), lambda: time.perf_counter() > deadline, prefix=prefix, suffix=suffix
    )
    stats = StepStats(
        **planner.stats,
        validity_checks=validity.checks - checks0,
        sampler_spread=float(np.mean(getattr(sampler, "sigma", np.array([math.nan])))),
    )
    ok = path is not None
    out = StepOutcome(ok, path if ok else np.empty((0, space.robot.nv)), stats)
    if not ok:
        why = "sample budget" if max_samples is not None and stats.samples >= max_samples else "time limit"
        out.reason = f"no path within the {why} ({stats.samples} samples, {stats.nodes} nodes, {stats.time:.1f} s)"
    return out


def check_fixed_path(space: StanceSpace, validity: StepValidity, waypoints: np.ndarray) -> StepOutcome:
    """The adapted nominal path executed as is: every waypoint and every motion between them checked."""
    set_validity_checker(space, validity)
    t0 = time.perf_counter()
    checks0 = validity.checks
    states = [space.state(x) for x in waypoints]
    reason = ""
    for i, x in enumerate(waypoints):
        r = validity.check(q_from_x(x))
        if not r.ok:
            reason = f"waypoint {i} invalid ({r.reason})"
            break
        if i and not space.si.checkMotion(states[i - 1], states[i]):
            why = _motion_failure(space, validity, waypoints[i - 1], waypoints[i])
            reason = f"motion from waypoint {i - 1} to {i} invalid ({why})"
            break
    stats = StepStats(time=time.perf_counter() - t0, nodes=len(waypoints), validity_checks=validity.checks - checks0)
    ok = not reason
    return StepOutcome(ok, waypoints if ok else np.empty((0, space.robot.nv)), stats, reason)


def valid_ends(space: StanceSpace, validity: StepValidity, waypoints: np.ndarray) -> tuple[int, int]:
    """``(ia, ib)``: ``waypoints[:ia + 1]`` is the longest valid chain from the first waypoint (every
    waypoint and motion valid), ``waypoints[ib:]`` the longest one into the last that starts after
    ``ia``. The two ends are taken valid (a step's start and goal are)."""
    set_validity_checker(space, validity)
    states = [space.state(x) for x in waypoints]
    si, last = space.si, len(waypoints) - 1

    def link(i: int, j: int) -> bool:
        return validity.check(q_from_x(waypoints[j])).ok and si.checkMotion(states[i], states[j])

    ia = 0
    while ia < last - 1 and link(ia, ia + 1):
        ia += 1
    ib = last
    while ib - 1 > ia and link(ib, ib - 1):
        ib -= 1
    return ia, ib


def _motion_failure(space: StanceSpace, validity: StepValidity, xa: np.ndarray, xb: np.ndarray) -> str:
    """Why a motion fails: the first projected point between ``xa`` and ``xb`` that is invalid."""
    for t in np.linspace(0.0, 1.0, 21)[1:-1]:
        x = space.project((1 - t) * xa + t * xb)
        if x is None:
            return f"projection failed at {t:.2f}"
        r = validity.check(q_from_x(x))
        if not r.ok:
            return f"at {t:.2f}: {r.reason}"
    return "the constrained interpolation leaves the manifold"


def shortcut(space: StanceSpace, waypoints: np.ndarray, *, rng: np.random.Generator, attempts: int = 30) -> np.ndarray:
    """Shortcuts between non-adjacent waypoints, kept where OMPL's constrained motion check passes.

    The direct connection from the first to the last waypoint is tried first, then ``attempts``
    random pairs.
    """
    pts = list(waypoints)
    if len(pts) > 2 and space.si.checkMotion(space.state(pts[0]), space.state(pts[-1])):
        return np.array([pts[0], pts[-1]])
    for _ in range(attempts):
        if len(pts) < 3:
            break
        i, j = sorted(rng.choice(len(pts), 2, replace=False))
        if j - i < 2:
            continue
        if space.si.checkMotion(space.state(pts[i]), space.state(pts[j])):
            pts = pts[: i + 1] + pts[j:]
    return np.array(pts)


def densify(
    space: StanceSpace, validity: StepValidity, waypoints: np.ndarray, *, resolution: float = 0.05
) -> np.ndarray:
    """Insert projected points every ``resolution`` (ambient norm); an added point that fails is left out."""
    out = [waypoints[0]]
    for xa, xb in zip(waypoints[:-1], waypoints[1:], strict=True):
        m = int(math.ceil(np.linalg.norm(xb - xa) / resolution))
        for t in np.arange(1, m) / m:
            x = space.project((1 - t) * xa + t * xb)
            if x is None or np.linalg.norm(x - out[-1]) > 2 * resolution or not validity.check(q_from_x(x)).ok:
                continue
            out.append(x)
        out.append(xb)
    return np.array(out)


def time_parameterize(
    robot: Robot,
    path: np.ndarray,
    *,
    stance: Stance | None = None,
    comfort: float = DEFAULT_COMFORT,
    speed: float = 0.3,
    base_speed: float = 0.2,
    base_rate: float = 0.5,
    min_dt: float = 0.02,
    min_duration: float = 0.5,
) -> np.ndarray:
    """Time stamps [s] of a path of Pinocchio configurations ``(N, nq)``.

    With a ``stance``: time-optimal under its limits, at ``comfort`` of that speed
    (:func:`natmo.world.pace.time_optimal`; no hold). Without one: the quasi-static law
    (:func:`natmo.world.pacing.quasi_static_times` with ``speed``, ``base_speed`` [m/s], ``base_rate``
    [rad/s], ``min_dt`` and ``min_duration`` [s]), which the contact search uses to estimate how
    long a weight shift or a hold lasts.

    Raises:
        InfeasibleError: (with a stance) no timing makes the path feasible.
    """
    if stance is not None:
        return time_optimal(robot, path, stance, comfort=comfort).times
    return quasi_static_times(
        robot, path, speed=speed, base_speed=base_speed, base_rate=base_rate, min_dt=min_dt, min_duration=min_duration
    )


def stock_planner(name: str, si: ob.SpaceInformation) -> ob.Planner:
    """A stock OMPL planner by name (``"RRTConnect"``, ``"PRM"``, ``"RRT"``, ``"KPIECE1"``)."""

    table = {"RRTConnect": og.RRTConnect, "PRM": og.PRM, "RRT": og.RRT, "KPIECE1": og.KPIECE1}
    if name not in table:
        raise ConfigError(f"unknown stock planner {name!r}; choose one of {sorted(table)}")
    return table[name](si)


class NatmoValidStateSampler(ob.ValidStateSampler):
    """A natmo sampler as OMPL's valid state sampler (used by PRM-family planners).

    Draws from ``sampler``, projects onto the stance and returns the first valid state of up to
    ``attempts`` draws (reporting a failure to the sampler otherwise, which widens a prior).
    Set it with ``si.setValidStateSamplerAllocator(lambda si: NatmoValidStateSampler(si, ...))``
    and keep a reference to it while the planner runs.
    """

    def __init__(
        self,
        si: ob.SpaceInformation,
        space: StanceSpace,
        sampler: StateSampler,
        validity: StepValidity,
        rng: np.random.Generator,
        *,
        attempts: int = 10,
    ):
        super().__init__(si)
        self.space, self.sampler, self.validity, self.rng, self.attempts = space, sampler, validity, rng, attempts
        self.calls = 0

    def sample(self, state) -> bool:
        """Write a valid state on the stance into ``state``; False after ``attempts`` failures."""
        self.calls += 1
        for _ in range(self.attempts):
            x = self.space.project(self.sampler.sample(self.rng))
            if x is not None and self.validity.check(q_from_x(x)).ok:
                state.copy([float(v) for v in x])
                return True
        self.sampler.failed()
        return False

    def sampleNear(self, state, near, distance) -> bool:  # noqa: N802 - OMPL's name
        """Same as :meth:`sample` (the prior already samples near its path)."""
        del near, distance
        return self.sample(state)


def set_validity_checker(space: StanceSpace, validity: StepValidity) -> None:
    """Make ``validity`` the state validity checker of ``space``'s OMPL space information (checked at
    a resolution of 1 % of the space's extent along motions), and set the space information up."""
    n = space.robot.nv

    def fn(state) -> bool:  # no reference to ``space``: a cycle through C++ would never be collected
        return validity.check(q_from_x(np.array([state[i] for i in range(n)]))).ok

    space.si.setStateValidityChecker(fn)
    space.si.setStateValidityCheckingResolution(0.01)
    space.si.setup()
