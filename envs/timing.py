"""Whether a Plan's time stamps are feasible for the whole-body controller, and a retiming pass.

A step's timing is *feasible* when, at every sampled instant of the reference the controller
tracks (the Plan's spline, time-filtered as in :func:`natmo.envs.validate`), some contact force
realizes the reference's acceleration within the controller's own contact model: soles shrunk by
:meth:`~natmo.envs.wbc.WBCSettings.sole_margin`, soles on a rung supported along a line, grasp
wrenches within :attr:`~natmo.envs.wbc.WBCSettings.grasp_safety` of their bounds
(:class:`natmo.robot.ContactDynamics`: the base rows of the equation of motion balanced exactly),
with every joint torque of that solution within its limit (the robot's ``torque_limit``).

:func:`retime` first times every step anew (:func:`natmo.world.pacing.time_plan`: time-optimal
under the stance's torque and contact limits at a comfort fraction, or the old quasi-static law;
``timing="plan"`` keeps the Plan's stamps), then stretches each step that is still infeasible for
the controller by the smallest factor of a list that makes it feasible (accelerations fall with
the square of the factor) and writes the new time stamps into the Plan, each step's factor in its
``stats.retime_factor`` -- a stored, visible timing, not a hidden slow-down. A step that is
infeasible even statically keeps the largest factor and is reported (``feasible`` False): no
timing makes it hold. A run of steps that flow into each other (``stats.end_speed > 0``,
:func:`natmo.world.pacing.time_plan`'s joined timing) is checked on the references the validator
tracks through it and stretched as one, all its steps by the factor the worst needs (stretching one
alone would break the velocity it hands on). ``natmo retime PLAN_FILE [--timing T] [--comfort C]``
does this on a file.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from natmo.envs.control import Trajectory, step_trajectories
from natmo.envs.wbc import WBCSettings, shrunk_contact
from natmo.errors import ConfigError, InfeasibleError
from natmo.robot.contacts import HandGrasp, Stance
from natmo.robot.dynamics import ContactDynamics
from natmo.world.pacing import pace_options, time_plan
from natmo.world.plan import plan_problems

if TYPE_CHECKING:
    from natmo.robot.model import Robot
    from natmo.world.plan import Plan

__all__ = ["StepTiming", "timing_feasibility", "retime"]

FACTORS = (1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0)


@dataclass(frozen=True)
class StepTiming:
    """The timing verdict of one step.

    Attributes:
        index: Step number.
        factor: Time-stretch factor applied (1: as planned).
        feasible: Whether every sampled instant is realizable at that factor.
        worst_time: First infeasible instant [s] at that factor (None when feasible).
        duration: The step's duration at that factor [s].
    """

    index: int
    factor: float
    feasible: bool
    worst_time: float | None
    duration: float


def _controller_stance(robot: Robot, step, terrain, settings):
    stance = step.stance(robot, terrain)  # soles on rungs supported along the rung's line (with_friction)
    out = []
    for c in stance.contacts:
        if isinstance(c, HandGrasp):
            c = replace(
                c,
                force_limit=settings.grasp_safety * c.force_limit,
                moment_limit=settings.grasp_safety * c.moment_limit,
            )
        else:
            c = shrunk_contact(c, settings.sole_margin(c))
        out.append(c)
    return Stance(out)


def _first_infeasible(dyn, traj, samples: int) -> float | None:
    limit = dyn.robot.torque_limit
    for t in np.linspace(traj.t0, traj.t1, samples):
        ref = traj(float(t))
        try:
            tau = dyn.inverse_dynamics(ref.q, ref.v, ref.a).tau
        except InfeasibleError:
            return float(t)
        if np.any(np.abs(tau) > limit):
            return float(t)
    return None


def timing_feasibility(
    plan: Plan,
    robot: Robot,
    *,
    factors=FACTORS,
    smoothing: float = 0.1,
    samples: int = 60,
    settings=None,
) -> list[StepTiming]:
    """The smallest feasible stretch factor of every step (see the module docstring).

    Args:
        plan: The Plan.
        robot: Its robot.
        factors: Candidate factors, increasing, the first normally 1.
        smoothing: The reference's time filter [s] (as the validator's: not on time-optimal steps).
        samples: Instants checked per step.
        settings: The controller's :class:`~natmo.envs.wbc.WBCSettings` (its CoP margin and grasp safety).

    Raises:
        ConfigError: No factors, or a factor <= 0; a malformed plan (:func:`~natmo.world.plan.plan_problems`:
            times not increasing, a step longer than ``MAX_STEP_SECONDS``...).
    """
    factors = [float(f) for f in factors]
    if not factors or min(factors) <= 0:
        raise ConfigError(f"timing: factors must be numbers > 0, got {factors}")
    problems = plan_problems(plan, robot)  # a step's length included: checked before sampling it
    if problems:
        raise ConfigError(f"timing: malformed plan: {problems[0]}")
    settings = settings if settings is not None else WBCSettings()
    terrain = plan.terrain_object()
    out: list[StepTiming] = []
    k = 0
    while k < len(plan.steps):  # a run of steps that flow into each other is stretched as one
        run = [k]
        while run[-1] + 1 < len(plan.steps) and plan.steps[run[-1]].stats.end_speed > 0:
            run.append(run[-1] + 1)
        steps = [plan.steps[j] for j in run]
        dyns = [ContactDynamics(robot, _controller_stance(robot, s, terrain, settings), solver="daqp") for s in steps]
        verdicts = None
        for f in factors:
            stretched = [replace(s, times=np.asarray(s.times, float) * f) for s in steps]
            if len(run) > 1:  # the validator's references: each step meeting the next at the velocity through it
                trajs = step_trajectories(robot, stretched)
            else:
                sigma = 0.0 if steps[0].stats.timing == "toppra" else smoothing
                trajs = [Trajectory(robot, stretched[0].times, steps[0].path, smoothing=sigma)]
            bads = [_first_infeasible(dyn, traj, samples) for dyn, traj in zip(dyns, trajs, strict=True)]
            verdicts = [
                StepTiming(j, f, bad is None, bad, float(s.times[-1] - s.times[0]))
                for j, s, bad in zip(run, stretched, bads, strict=True)
            ]
            if all(bad is None for bad in bads):
                break
        out += verdicts
        k = run[-1] + 1
    return out


def retime(
    plan: Plan,
    robot: Robot,
    *,
    timing: str = "toppra",
    comfort: float | None = None,
    join: str | None = None,
    **kwargs,
) -> tuple[Plan, list[StepTiming]]:
    """A copy of the Plan timed anew and stretched where the controller needs it (see the module docstring).

    Args:
        plan: The Plan.
        robot: Its robot.
        timing: ``"toppra"`` (default), ``"quasi-static"`` (:data:`natmo.world.pacing.TIMINGS`) or
            ``"plan"`` (keep the Plan's stamps: only stretch).
        comfort: The fraction of the time-optimal speed (None: the default).
        join: Which consecutive steps the new timing joins (:data:`natmo.world.pacing.JOINS`; None:
            the default). A run of joined steps is stretched as one, by the factor its worst step needs.
        **kwargs: :func:`timing_feasibility`'s options.

    Returns:
        The retimed Plan (each step's timing and ``stats.retime_factor`` set) and the per-step verdicts.

    Raises:
        ConfigError: An unknown timing, a comfort outside (0, 1], a malformed plan.
        InfeasibleError: A step whose path no timing makes feasible under the planner's limits
            (naming the step, the instant and the limit).
    """
    if timing != "plan":
        plan = time_plan(plan, robot, options=pace_options(timing, comfort, **({} if join is None else {"join": join})))
    elif comfort is not None:
        raise ConfigError(f"retime: comfort applies to a new timing, not to timing='plan' (got comfort {comfort!r})")
    elif join is not None:
        raise ConfigError(f"retime: join applies to a new timing, not to timing='plan' (got join {join!r})")
    verdicts = timing_feasibility(plan, robot, **kwargs)
    steps = [
        replace(s, times=np.asarray(s.times, float) * v.factor, stats=replace(s.stats, retime_factor=v.factor))
        for s, v in zip(plan.steps, verdicts, strict=True)
    ]
    return replace(plan, steps=steps), verdicts
