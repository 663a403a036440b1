"""A Plan as a reference motion for the environments: reference-state initialization and imitation.

:class:`PlanReference` turns a planner Plan into ``q(t), v(t)`` over the whole Plan (the steps one
after the other, each the interpolating C2 spline of :class:`natmo.envs.control.Trajectory` through
its samples, so that at every sample time the reference *is* the Plan's configuration) and says
which contacts the Plan holds at ``t`` and where. ``env.reset(options={"plan": ..., "phase": f})``
(:class:`natmo.envs.base.HumanoidEnv`) puts the simulation there (DeepMimic's reference-state
initialization); the imitation reward (:mod:`natmo.envs.rewards`) compares the simulated state
with it. The reference moves at the Plan's own timing -- the planner's time-optimal one
(:mod:`natmo.world.pacing`) -- or at one given anew (``timing=``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.envs.control import step_trajectories
from natmo.envs.rewards import IMITATION_TERMS, ImitationWeights, imitation_terms
from natmo.errors import ConfigError, LibraryError
from natmo.world.pacing import pace_options, time_plan
from natmo.world.plan import Plan

if TYPE_CHECKING:
    from natmo.robot.model import Robot

__all__ = ["PlanReference", "load_plan", "phase_range", "episode_reference", "imitation_reward"]


def phase_range(phase) -> tuple[float, float]:
    """``reference_phase`` as the (low, high) fractions it is drawn from (ConfigError if it is none)."""
    frac = lambda x: isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) and 0 <= x <= 1  # noqa: E731
    if phase == "random":
        return 0.0, 1.0
    if frac(phase):
        return float(phase), float(phase)
    if isinstance(phase, tuple | list) and len(phase) == 2 and all(map(frac, phase)) and phase[0] <= phase[1]:
        return float(phase[0]), float(phase[1])
    raise ConfigError(f"reference_phase must be a fraction in [0, 1], a range (low, high) or 'random', got {phase!r}")


def load_plan(plan, robot: Robot) -> Plan:
    """A Plan given as a Plan or a plan file path, checked against the robot (LibraryError)."""
    if isinstance(plan, str | Path):
        return Plan.load(plan, robot=robot)
    if not isinstance(plan, Plan):
        raise ConfigError(f"plan: expected a Plan or a plan file path, got {type(plan).__name__}")
    if plan.robot_hash != robot.model_hash:
        raise LibraryError(f"plan made for robot model {plan.robot_hash!r}, not this robot's ({robot.model_hash})")
    if not plan.steps:
        raise ConfigError("plan: it has no steps")
    return plan


class PlanReference:
    """A Plan's motion as one reference over time ``[0, duration]``.

    Args:
        plan: The Plan (or its file).
        robot: The robot it was made for.
        timing: ``"plan"`` (default): the Plan's own stamps (the planner's time-optimal timing,
            holds included: a repeated configuration is held at rest); ``"toppra"`` or
            ``"quasi-static"``: the Plan timed anew (:func:`natmo.world.pacing.time_plan`).
        comfort: With a new timing, the fraction of the time-optimal speed (None: the default).
    """

    def __init__(self, plan, robot: Robot, *, timing: str = "plan", comfort: float | None = None):
        self.plan = load_plan(plan, robot)
        if timing != "plan":
            self.plan = time_plan(self.plan, robot, options=pace_options(timing, comfort))
        elif comfort is not None:
            raise ConfigError(f"PlanReference: comfort needs timing='toppra', got timing='plan', comfort {comfort!r}")
        self.robot = robot
        self.trajectories = step_trajectories(robot, self.plan.steps)  # joined steps: one spline through them
        self.starts = np.concatenate([[0.0], np.cumsum([t.duration for t in self.trajectories])])
        self.duration = float(self.starts[-1])
        self._fids = {n: robot.frame_id(robot.contact_spec(n).frame) for n in robot.contact_names}
        self._data = robot.model.createData()

    def time_of(self, phase: float) -> float:
        """The Plan time [s] of a phase, a fraction of its duration in [0, 1]."""
        if not (isinstance(phase, int | float) and math.isfinite(phase) and 0.0 <= phase <= 1.0):
            raise ConfigError(f"phase must be a fraction of the plan's duration in [0, 1], got {phase!r}")
        return float(phase) * self.duration

    def step_at(self, t: float) -> tuple[int, float]:
        """(step index, time within the step [s]) at Plan time ``t`` (clamped to the Plan)."""
        t = min(max(float(t), 0.0), self.duration)
        k = int(np.searchsorted(self.starts, t, side="right") - 1)
        k = min(max(k, 0), len(self.trajectories) - 1)
        return k, t - float(self.starts[k])

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The Plan's configuration and velocity (Pinocchio convention) at Plan time ``t`` [s]."""
        k, local = self.step_at(t)
        ref = self.trajectories[k](local)
        return ref.q, ref.v

    def held(self, t: float) -> dict[str, pin.SE3]:
        """Contact name -> world placement of the contacts the Plan holds at time ``t`` (its step's stance)."""
        return dict(self.plan.steps[self.step_at(t)[0]].contacts)

    def frame_errors(self, q: np.ndarray, t: float) -> list[float]:
        """Position errors [m] of the robot's contact frames at ``q`` against the contacts held at ``t``."""
        data = self._data
        pin.framesForwardKinematics(self.robot.model, data, q)
        return [
            float(np.linalg.norm(data.oMf[self._fids[n]].translation - pose.translation))
            for n, pose in self.held(t).items()
        ]


def episode_reference(
    options: dict,
    default: PlanReference | None,
    robot: Robot,
    *,
    imitation: bool,
    reference_phase,
    rng: np.random.Generator,
) -> tuple[PlanReference | None, float]:
    """The Plan reference of an episode and its start time [s], from ``reset``'s options.

    Args:
        options: ``reset``'s options: ``plan`` (a Plan, its file or a :class:`PlanReference`; else
            ``default``), ``phase`` (a fraction of the Plan's duration; else drawn from
            ``reference_phase``'s range with ``rng``), ``q``/``v`` (excluded with a Plan).
        default: The environment's ``reference_plan`` (None: none).
        robot: The robot.
        imitation: Whether the reward imitates a Plan (then one is needed).
        reference_phase: The environment's ``reference_phase`` (see :func:`phase_range`).
        rng: The environment's ``np_random``.

    Raises:
        ConfigError: A phase or an imitation reward without a Plan; a Plan with q/v.
    """
    if "plan" in options:
        ref = options["plan"]
        ref = ref if isinstance(ref, PlanReference) else PlanReference(ref, robot)
    elif "phase" in options and default is None:
        raise ConfigError("reset options['phase'] needs a plan (options['plan'] or reference_plan)")
    else:
        ref = default
    if ref is None:
        if imitation:
            raise ConfigError("reward='imitation' needs a plan: reference_plan=... or reset(options={'plan': ...})")
        return None, 0.0
    if "q" in options or "v" in options:
        raise ConfigError("reset options: give either a plan (reference-state init) or q/v, not both")
    if "phase" in options:
        return ref, ref.time_of(options["phase"])
    low, high = phase_range(reference_phase)
    return ref, ref.time_of(float(rng.uniform(low, high)) if high > low else low)


def imitation_reward(
    ref: PlanReference, t: float, q, v, grasped: dict[str, bool], weights: ImitationWeights
) -> dict[str, float]:
    """The imitation reward's terms (:func:`natmo.envs.rewards.imitation_terms`) of the state (q, v)
    against the Plan at time ``t``, with ``grasped`` (hand -> grasp weld on) for the Plan's held
    hands; all 0 for a diverged simulation (``q`` None)."""
    if q is None:
        return dict.fromkeys(IMITATION_TERMS, 0.0)
    q_ref, v_ref = ref.state(t)
    held = [h for h in ref.held(t) if h in grasped]
    match = float(np.mean([grasped[h] for h in held])) if held else 1.0
    return imitation_terms(q, v, q_ref, v_ref, ref.frame_errors(q, t), match, weights)
