"""How a Plan's steps are timed: the time-optimal law at a comfort fraction, or the quasi-static one.

``timing="toppra"`` (the default) times each step's path time-optimally under the joint velocity
and torque limits and the stance's contact wrench limits (:func:`natmo.world.pace.time_optimal`,
TOPP-RA), then at ``comfort`` of that speed, and ends the step with a *hold*: its last
configuration kept at rest for ``hold`` seconds while its contact change happens (a removed
contact unloaded, an added foot touching down and loaded, a grasp attached), so that no contact
changes its load while the robot accelerates on a stance the timing did not assume. In the
stored Plan the hold is the last configuration repeated at the hold's end; the validator's
reference (:class:`natmo.envs.control.Trajectory`) keeps a repeated configuration at rest.

``timing="quasi-static"`` is the law natmo had before (kept for comparison): joints within 30 %
of their speed limits, the base within 0.2 m/s, a minimum-jerk profile, no hold.

With ``join="none"`` (the default) consecutive steps do not flow into each other: each starts and
ends at rest (the planner times each step so as it plans it). With ``join="swing"`` a foot's
weight shift and the swing of that foot that follows are timed as one path, and with
``join="walk"`` also a swing's landing and the next weight shift (a walk's foot moves become one
run of steps): the two paths meet at a corner (a
weight shift, then a swing: 76-130 deg apart on the ``flat`` suite's Plans), so the junction is
first blended inside the single-support step beside it (:mod:`natmo.world.pace_blend`: the
blended configurations projected onto that step's stance and checked by its validity test, as
:func:`natmo.planner.verify.verify_plan` checks them), then one TOPP-RA profile
(:func:`natmo.world.pace_join.time_optimal_joined`) times the joined path, each point on the polygons
of the stance it is in, and passes the junction at the speed the limits allow. No hold separates
joined steps (the run's last step has it); each step keeps its stance and its contact change, and
records the speed it hands on (``StepStats.end_speed``) and, in its ``binding``, what binds at
the junction. A junction no blend makes valid, or a run no timing makes feasible, is split and
timed apart. The validator's reference is one spline through a run of joined steps
(:func:`natmo.envs.control.step_trajectories`).

:func:`time_plan` re-times a whole Plan on its own terrain's stances and records, per step, in its
:class:`~natmo.world.plan.StepStats`: the timing, the comfort, the time-optimal duration, the hold
and what binds (``binding``: ``"CoP at left_foot 90 %, velocity of RLEG_JOINT3 10 %"``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from natmo.errors import ConfigError, InfeasibleError
from natmo.robot.config import FootSpec
from natmo.robot.configuration import x_from_q
from natmo.world.pace import PaceLimits, check_comfort, time_optimal
from natmo.world.pace_blend import blend_junction, step_validity
from natmo.world.pace_join import time_optimal_joined
from natmo.world.plan import plan_problems, step_surfaces
from natmo.world.validity import CollisionChecker

if TYPE_CHECKING:
    from natmo.robot.contacts import Stance
    from natmo.robot.model import Robot
    from natmo.world.plan import Plan

__all__ = [
    "TOPPRA",
    "QUASI_STATIC",
    "TIMINGS",
    "JOINS",
    "DEFAULT_COMFORT",
    "DEFAULT_HOLD",
    "PaceOptions",
    "StepPace",
    "pace_path",
    "time_plan",
    "strip_hold",
    "pace_options",
    "quasi_static_times",
]

TOPPRA = "toppra"
QUASI_STATIC = "quasi-static"
TIMINGS = (TOPPRA, QUASI_STATIC)
#: Which step boundaries one timing may carry the robot through without stopping: ``"none"``
#: (every step from rest to rest), ``"swing"`` (a foot's weight shift and its swing: the corner
#: between them blended, :mod:`natmo.world.pace_blend`) or ``"walk"`` (also a swing's landing and
#: the next weight shift: a walk's feet moves one run).
JOINS = ("none", "swing", "walk")
#: The fraction of the time-optimal speed natmo plans at (measured with validation: see the module's
#: users' docs; at 1 the controller has no margin left for its feedback).
DEFAULT_COMFORT = 0.8
#: Seconds a step's last configuration is held for its contact change (the validator's load ramps,
#: 0.2 s, end with the step and start at the next: half of each at rest is enough; measured, 0.1 s
#: executed 13 of 13 ladder, walk and stairs Plans that executed at 0.2 s, the climbs 11 % faster).
DEFAULT_HOLD = 0.1


@dataclass(frozen=True)
class PaceOptions:
    """How steps are timed.

    Attributes:
        timing: ``"toppra"`` (time-optimal at ``comfort``) or ``"quasi-static"`` (the old law).
        comfort: Fraction of the time-optimal speed in (0, 1] (``toppra`` only).
        hold: Seconds at rest at the end of each step, for its contact change (``toppra`` only;
            the quasi-static law has none).
        limits: The limits of the time-optimal law (:class:`~natmo.world.pace.PaceLimits`).
        join: Which consecutive steps :func:`time_plan` times as one (:data:`JOINS`; ``toppra`` only):
            ``"walk"``: a foot's weight shift and its swing, and a swing's landing and the next
            weight shift, each junction blended and passed at the speed the limits allow (no hold
            between them); ``"swing"``: the first kind only; ``"none"`` (the default): rest at every
            boundary. Measured with validation at 7f85d62 (``natmo bench configs/bench/flat.yaml
            --join walk``): the prior's Plans executed 20 of 20 at 0.071-0.080 m/s (0.048-0.054 m/s
            rest to rest), but the interpolated stand-in's 18 of 20 and the uniform sampler's 15 of
            20, each of the 7 that fell executing rest to rest: not the default until it executes
            every sampler's Plans.
    """

    timing: str = TOPPRA
    comfort: float = DEFAULT_COMFORT
    hold: float = DEFAULT_HOLD
    limits: PaceLimits = field(default_factory=PaceLimits)
    join: str = "none"

    def __post_init__(self):
        if self.timing not in TIMINGS:
            raise ConfigError(f"timing must be one of {list(TIMINGS)}, got {self.timing!r}")
        check_comfort(self.comfort)
        if not (isinstance(self.hold, int | float) and math.isfinite(self.hold) and 0 <= self.hold <= 5):
            raise ConfigError(f"hold must be a number of seconds in [0, 5], got {self.hold!r}")
        if not isinstance(self.limits, PaceLimits):
            raise ConfigError(f"limits must be a PaceLimits, got {type(self.limits).__name__}")
        if self.join not in JOINS:
            raise ConfigError(f"join must be one of {list(JOINS)}, got {self.join!r}")


def pace_options(timing: str | None = None, comfort: float | None = None, **kwargs) -> PaceOptions:
    """:class:`PaceOptions` from optional values (None: the default), checked (ConfigError)."""
    base = PaceOptions()
    return replace(
        base,
        timing=base.timing if timing is None else timing,
        comfort=base.comfort if comfort is None else comfort,
        **kwargs,
    )


@dataclass(frozen=True)
class StepPace:
    """A timed step path.

    Attributes:
        path: The configurations ``(N, nq)``, the last one repeated at the hold's end (if any).
        times: Their stamps [s], from 0.
        timing: The law (:data:`TIMINGS`).
        comfort: The fraction of the time-optimal speed (NaN: quasi-static).
        optimal_duration: The time-optimal duration of the motion, without the hold [s] (NaN: quasi-static).
        binding: What binds, as text (``""``: quasi-static).
        hold: The hold at the end [s].
    """

    path: np.ndarray
    times: np.ndarray
    timing: str
    comfort: float
    optimal_duration: float
    binding: str
    hold: float

    def stats(self, stats):
        """``stats`` (a :class:`~natmo.world.plan.StepStats`) with this timing recorded."""
        return replace(
            stats,
            timing=self.timing,
            comfort=self.comfort,
            optimal_duration=self.optimal_duration,
            binding=self.binding,
            hold=self.hold,
        )


def strip_hold(path, times) -> tuple[np.ndarray, np.ndarray, float]:
    """The path and stamps without a trailing hold (the last configuration repeated), and its length [s]."""
    path, times = np.asarray(path, float), np.asarray(times, float)
    n = len(path)
    while n > 1 and np.array_equal(path[n - 1], path[n - 2]):
        n -= 1
    hold = float(times[-1] - times[n - 1]) if len(times) else 0.0
    return path[:n], times[:n], hold


def pace_path(
    robot: Robot,
    path,
    stance: Stance,
    *,
    options: PaceOptions | None = None,
    times=None,
    where: str = "path",
) -> StepPace:
    """Time one step's path (a trailing hold of the input is dropped first).

    Args:
        robot: The robot.
        path: Configurations ``(N, nq)`` on the stance.
        stance: The contacts held (their friction from the terrain; soles on rungs as lines).
        options: How (:class:`PaceOptions`; default: its defaults).
        times: The path's current stamps [s] (to name an instant in an error).
        where: What the path is, for errors.

    Raises:
        ConfigError: Bad options or path.
        InfeasibleError: No timing makes the path feasible (:func:`~natmo.world.pace.time_optimal`).
    """
    options = options if options is not None else PaceOptions()
    path = np.asarray(path, float)
    if times is not None and len(times) == len(path):
        path, times, _ = strip_hold(path, times)
    else:
        path, _, _ = strip_hold(path, np.zeros(len(path)))
        times = None
    if options.timing == QUASI_STATIC:
        t = quasi_static_times(robot, path)
        return StepPace(path, t, QUASI_STATIC, math.nan, math.nan, "", 0.0)
    timed = time_optimal(robot, path, stance, comfort=options.comfort, limits=options.limits, times=times, where=where)
    t = timed.times
    hold = float(options.hold)
    if hold > 0:
        path = np.vstack([path, path[-1:]])
        t = np.append(t, t[-1] + hold)
    return StepPace(path, t, TOPPRA, timed.comfort, timed.optimal_duration, timed.summary(), hold)


def time_plan(plan: Plan, robot: Robot, *, options: PaceOptions | None = None) -> Plan:
    """A copy of the Plan with every step re-timed (see the module docstring), on the Plan's terrain.

    Each step's :class:`~natmo.world.plan.StepStats` records the timing, what binds and the hold;
    ``retime_factor`` is reset to 1.

    Raises:
        ConfigError: Bad options; a malformed plan.
        InfeasibleError: A step whose path no timing makes feasible: names the step, the instant
            and the binding limit.
    """
    options = options if options is not None else PaceOptions()
    problems = plan_problems(plan, robot)
    if problems:
        raise ConfigError(f"timing: malformed plan: {problems[0]}")
    terrain = plan.terrain_object()
    steps: list = []
    junctions = _junctions(plan, robot, options.join) if options.timing == TOPPRA else {}
    joiner = _Joiner(plan, robot, terrain, junctions, options) if junctions else None
    k = 0
    while k < len(plan.steps):
        end = k
        while end in junctions:
            end += 1
        if end > k:
            steps += joiner.run(k, end)
            k = end + 1
            continue
        step = plan.steps[k]
        paced = pace_path(
            robot, step.path, step.stance(robot, terrain), options=options, times=step.times, where=_where(k, step)
        )
        stats = replace(paced.stats(step.stats), retime_factor=1.0, end_speed=0.0)
        steps.append(replace(step, path=paced.path, times=paced.times, stats=stats))
        k += 1
    return replace(plan, steps=steps)


def _where(k: int, step) -> str:
    ch = step.change
    return f"step {k} ({ch.kind} {ch.name}" + (f" on {ch.target})" if ch.target else ")")


def _junctions(plan: Plan, robot: Robot, join: str) -> dict[int, str]:
    """The boundaries ``k`` (between steps ``k`` and ``k + 1``) one timing passes, and which step the blend
    goes into (:func:`~natmo.world.pace_blend.blend_junction`'s ``inside``): ``"second"`` where a foot's
    weight shift is followed by its swing, ``"first"`` (``join="walk"``) where a swing's landing is followed
    by the other foot's weight shift."""
    out: dict[int, str] = {}
    if join == "none":
        return out
    for k in range(len(plan.steps) - 1):
        a, b = plan.steps[k], plan.steps[k + 1]
        if a.stats.timing == QUASI_STATIC or b.stats.timing == QUASI_STATIC:
            continue
        na, nb = a.change.name, b.change.name
        feet = all(isinstance(robot.contact_spec(n), FootSpec) for n in (na, nb))
        if not feet:
            continue
        if (
            a.change.kind == "remove"
            and b.change.kind == "add"
            and nb == na
            and set(b.contacts) == set(a.contacts) - {na}
        ):
            out[k] = "second"
        elif (
            join == "walk"
            and a.change.kind == "add"
            and b.change.kind == "remove"
            and nb != na
            and set(b.contacts) == set(a.contacts) | {na}
        ):
            out[k] = "first"
    return out


class _Joiner:
    """Times runs of steps as one (see :data:`JOINS` and :mod:`natmo.world.pace_blend`)."""

    def __init__(self, plan: Plan, robot: Robot, terrain, junctions: dict[int, str], options: PaceOptions):
        self.plan, self.robot, self.terrain, self.options = plan, robot, terrain, options
        self.junctions = junctions
        self.collision = CollisionChecker(robot, terrain)
        self.surfaces = step_surfaces(plan, terrain)
        self.stances = [s.stance(robot, terrain) for s in plan.steps]  # as the steps timed apart
        self.checked = [s.stance(robot, terrain, self.surfaces[k]) for k, s in enumerate(plan.steps)]  # as verify_plan

    def _valid(self, k: int):
        return step_validity(self.robot, self.collision, self.plan, k, self.checked[k], self.surfaces[k])

    def run(self, first: int, last: int) -> list:
        """Steps ``first`` to ``last`` (each boundary between them in :attr:`junctions`), timed as one where
        the limits allow it; a run that cannot be is split in two at a boundary, a pair that cannot be
        is timed apart."""
        robot, plan, options = self.robot, self.plan, self.options
        idx = list(range(first, last + 1))
        paths = [strip_hold(plan.steps[k].path, plan.steps[k].times)[0] for k in idx]
        notes: dict[int, str] = {}
        for j, k in enumerate(idx[:-1]):  # each junction blended in the single-support step beside it
            inside = self.junctions[k]
            single = k + 1 if inside == "second" else k
            blend = blend_junction(
                robot, paths[j], paths[j + 1], self.stances[single], self._valid(single), inside=inside
            )
            if blend.tail == 0:  # no valid blend: the run splits here
                return self._split(first, last, k)
            paths[j], paths[j + 1] = blend.first, blend.second
            notes[k] = f"{blend.tail + blend.head} configurations about it blended"
        where = f"steps {first}-{last}"
        try:
            timed = time_optimal_joined(
                robot,
                paths,
                [self.stances[k] for k in idx],
                comfort=options.comfort,
                limits=options.limits,
                where=where,
            )
        except InfeasibleError:
            if last - first == 1:
                return [self._apart(k) for k in idx]
            return self._split(first, last, (first + last) // 2)
        out = []
        for j, k in enumerate(idx):
            step, part, path = plan.steps[k], timed.parts[j], paths[j]
            end = timed.speeds[j] if j < len(timed.speeds) else 0.0
            hold = float(options.hold) if k == last else 0.0
            t = part.times
            if hold > 0:
                path = np.vstack([path, path[-1:]])
                t = np.append(t, t[-1] + hold)
            text = part.summary()
            if j > 0:
                text += f"; from step {k - 1} at path speed {timed.speeds[j - 1]:.2f}"
            if j < len(timed.speeds):
                binds = timed.junctions[j] or "nothing"
                text += f"; into step {k + 1} at path speed {end:.2f} ({binds} binds there, {notes[k]})"
            paced = StepPace(path, t, TOPPRA, part.comfort, part.optimal_duration, text, hold)
            stats = replace(paced.stats(step.stats), retime_factor=1.0, end_speed=float(end))
            out.append(replace(step, path=path, times=t, stats=stats))
        return out

    def _split(self, first: int, last: int, k: int) -> list:
        """The run timed as two runs, ``first..k`` and ``k + 1..last``."""
        return self._part(first, k) + self._part(k + 1, last)

    def _part(self, first: int, last: int) -> list:
        return self.run(first, last) if last > first else [self._apart(first)]

    def _apart(self, k: int):
        step = self.plan.steps[k]
        paced = pace_path(
            self.robot, step.path, self.stances[k], options=self.options, times=step.times, where=_where(k, step)
        )
        return replace(
            step,
            path=paced.path,
            times=paced.times,
            stats=replace(paced.stats(step.stats), retime_factor=1.0, end_speed=0.0),
        )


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
