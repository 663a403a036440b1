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

Consecutive steps do not flow into each other: each starts and ends at rest. At the boundary the
two paths meet at an angle (a weight shift, then a swing), which only a blended path -- checked
again for contacts, collisions and balance -- could take without stopping.

:func:`time_plan` re-times a whole Plan on its own terrain's stances and records, per step, in its
:class:`~natmo.world.plan.StepStats`: the timing, the comfort, the time-optimal duration, the hold
and what binds (``binding``: ``"CoP at left_foot 90 %, velocity of RLEG_JOINT3 10 %"``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from natmo.errors import ConfigError
from natmo.robot.configuration import x_from_q
from natmo.world.pace import PaceLimits, check_comfort, time_optimal
from natmo.world.plan import plan_problems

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
#: (every step from rest to rest) or ``"swing"`` (a foot's weight shift and its swing: the corner
#: between them blended, :mod:`natmo.world.pace_blend`).
JOINS = ("none", "swing")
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
            ``"swing"``: a foot's weight shift and its swing, the junction blended and passed at
            the speed the limits allow (no hold between them); ``"none"``: rest at every boundary.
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
    pairs = _swing_pairs(plan, robot) if options.timing == TOPPRA and options.join == "swing" else set()
    joiner = _Joiner(plan, robot, terrain) if pairs else None
    k = 0
    while k < len(plan.steps):
        if k in pairs:
            joined = joiner.join(k, options)
            if joined is not None:
                steps += joined
                k += 2
                continue
        step = plan.steps[k]
        paced = pace_path(robot, step.path, step.stance(robot, terrain), options=options, times=step.times, where=_where(k, step))
        stats = replace(paced.stats(step.stats), retime_factor=1.0, end_speed=0.0)
        steps.append(replace(step, path=paced.path, times=paced.times, stats=stats))
        k += 1
    return replace(plan, steps=steps)


def _where(k: int, step) -> str:
    ch = step.change
    return f"step {k} ({ch.kind} {ch.name}" + (f" on {ch.target})" if ch.target else ")")


def _swing_pairs(plan: Plan, robot: Robot) -> set[int]:
    """The steps ``k`` that are a foot's weight shift whose next step is that foot's swing."""
    from natmo.robot.config import FootSpec

    out = set()
    for k in range(len(plan.steps) - 1):
        a, b = plan.steps[k], plan.steps[k + 1]
        name = a.change.name
        if a.change.kind != "remove" or b.change.kind != "add" or b.change.name != name:
            continue
        if not isinstance(robot.contact_spec(name), FootSpec) or set(b.contacts) != set(a.contacts) - {name}:
            continue
        out.add(k)
    return out


class _Joiner:
    """Times a weight shift and its swing as one (see :data:`JOINS` and :mod:`natmo.world.pace_blend`)."""

    def __init__(self, plan: Plan, robot: Robot, terrain):
        from natmo.planner.verify import step_surfaces

        from natmo.world.validity import CollisionChecker

        self.plan, self.robot, self.terrain = plan, robot, terrain
        self.collision = CollisionChecker(robot, terrain)
        self.surfaces = step_surfaces(plan, terrain)

    def join(self, k: int, options: PaceOptions) -> list | None:
        """Steps ``k`` and ``k + 1`` timed as one (None: no blend is valid or the joined path stops at the
        junction: then they are timed apart)."""
        from natmo.planner.verify import step_swing

        from natmo.errors import InfeasibleError
        from natmo.world.pace import time_optimal_joined
        from natmo.world.pace_blend import blend_junction
        from natmo.world.validity import StepValidity, max_tilt_deg

        robot, plan = self.robot, self.plan
        a, b = plan.steps[k], plan.steps[k + 1]
        pa, ta, _ = strip_hold(a.path, a.times)
        pb, tb, _ = strip_hold(b.path, b.times)
        surf = self.surfaces[k + 1]
        sa = a.stance(robot, self.terrain, self.surfaces[k])
        sb = b.stance(robot, self.terrain, surf)
        check = StepValidity(
            robot, self.collision, sb, surfaces=surf, swing=step_swing(robot, b), max_tilt_deg=max_tilt_deg(surf)
        )
        blend = blend_junction(robot, pa, pb, sb, check)
        if blend.tail == 0:
            return None
        where = f"{_where(k, a)} and {_where(k + 1, b)}"
        try:
            timed = time_optimal_joined(
                robot, [blend.first, blend.second], [sa, sb], comfort=options.comfort, limits=options.limits, where=where
            )
        except InfeasibleError:
            return None
        if timed.speeds[0] <= 0.0:
            return None
        first, second = timed.parts
        through = (
            f"flows into step {k + 1} at path speed {timed.speeds[0]:.2f} ({timed.junctions[0] or 'nothing'} binds there;"
            f" {blend.tail} configurations of its end blended into the swing)"
        )
        out = []
        for step, path, part, end, hold in ((a, blend.first, first, timed.speeds[0], 0.0), (b, blend.second, second, 0.0, options.hold)):
            t = part.times
            if hold > 0:
                path = np.vstack([path, path[-1:]])
                t = np.append(t, t[-1] + hold)
            text = part.summary() + (f"; {through}" if end > 0 else "; flows in from the weight shift")
            paced = StepPace(path, t, TOPPRA, part.comfort, part.optimal_duration, text, hold)
            stats = replace(paced.stats(step.stats), retime_factor=1.0, end_speed=float(end))
            out.append(replace(step, path=path, times=t, stats=stats))
        return out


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
