"""Validation of a planner Plan in physics: ``natmo.envs.validate(plan)`` and ``natmo validate PLAN_FILE``.

The Plan is executed in the environment's MuJoCo scene, built from the Plan's own terrain
(identical geometry to what the planner used), with torque-controlled joints (MuJoCo motor
actuators). Nothing is replayed kinematically: the robot starts at the first configuration at rest
and every physics step (2 ms, so the controller runs at 500 Hz) the whole-body controller
(:mod:`natmo.envs.wbc`: one QP over accelerations and contact forces, tasks on the measured CoM,
base orientation, swinging limb and posture) computes the joint torques from the simulated state.

Contacts change as the Plan says, but physically:

* a contact to be *removed* is unloaded first: its force bounds ramp to zero over the last
  ``ramp`` seconds of its step (the other contacts take the load), then it leaves the QP; a hand
  opens (its weld switches off);
* a foot being *added* follows its planned frame trajectory; at the end of its step it must be
  within ``foot_tolerance`` of its placement, and it is loaded only once MuJoCo reports the sole
  touching the terrain (touchdown, within ``touchdown`` seconds; meanwhile it is pressed gently
  towards its placement); its force bounds then ramp up over ``ramp`` seconds;
* a hand being *added* attaches (a weld) only when its grasp frame is within ``grasp_tolerance`` of
  a rung's axis and moves slower than ``grasp_speed`` relative to it (tried every control step
  until ``touchdown`` seconds after its step); then its wrench bounds ramp up. The weld's wrench
  is measured and compared with the grasp's bounds (``configs/robot/*.yaml``): a grasp that
  carries more (over a 20 ms mean) fails the validation with that reason.

After the last step the final configuration is held for ``settle`` seconds. The Plan *succeeds*
when every step completes without a fall (the environment's criteria), every planned contact is
made, no grasp exceeds its bounds, no controller QP fails, and on a ladder the base really rises
by the climbed rungs' height (the planned feet's mean height gain, within ``climb_tolerance``).
A stance that cannot hold the robot statically (:class:`natmo.robot.Equilibrium`) and a QP with
no solution are reported with the step and the constraint, never raised.

Reported per step: CoM tracking error [m], largest base tilt [deg], joint and base tracking
errors, foot slip, peak torque against its limit, contact-wrench margins -- friction (``1 -
|f_t|/(mu f_n)`` of the worst MuJoCo contact), CoP (distance of each loaded sole's centre of
pressure to the sole's edge [m]) and grasp (``1 - max_i |w_i|/bound_i`` of the weld's wrench) --
and the controller's QP failures and relaxations. Robustness probes: ``push`` (an impulse on the
base at a given time) and ``mass_scale``/``mass_noise`` (the simulated link masses differ from
the controller's model).

The settings are a :class:`ValidateOptions` (``validate(plan, options=...)``), each field also a
keyword of :func:`validate`. The validator drives the physics through the environment's simulator
(``env.sim``, :class:`natmo.envs.simulator.Simulator`: torques, physics steps, grasp welds,
contact queries) and scores the run with the environment's reward. Its parts:
:mod:`natmo.envs.validation_types` (the options and reports, re-exported here),
:mod:`natmo.envs.validation_run` (:class:`~natmo.envs.validation_run.PlanRun`: one validation's
control loop, step by step), :mod:`natmo.envs.validation_contacts` (held and pending contacts,
loads, touchdown, grasps) and :mod:`natmo.envs.validation_video`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Any

from natmo.envs.validation_run import PlanRun
from natmo.envs.validation_types import Push, StepReport, ValidateOptions, ValidationReport
from natmo.errors import ConfigError, LibraryError
from natmo.robot.model import Robot
from natmo.world.pacing import pace_options, time_plan
from natmo.world.plan import Plan, plan_problems

if TYPE_CHECKING:
    from natmo.world.terrain import Terrain

__all__ = ["validate", "ValidateOptions", "ValidationReport", "StepReport", "Push"]


def _load(plan, robot: Robot | None, terrain: Terrain | None) -> tuple[Plan, Robot, Terrain]:
    if isinstance(plan, str | Path):
        plan = Plan.load(plan, robot=robot, terrain=terrain)
    elif not isinstance(plan, Plan):
        raise ConfigError(f"validate: expected a Plan or a plan file path, got {type(plan).__name__}")
    if robot is None:  # the robot the Plan names; older Plans name none: HRP-2
        robot = plan.load_robot() if plan.robot else Robot.load("hrp2")
    if plan.robot_hash != robot.model_hash:
        raise LibraryError(
            f"plan made for robot model {plan.robot_hash!r}, not the loaded robot {robot.config.name!r} "
            f"({robot.model_hash}); re-plan for this robot"
        )
    planned = plan.terrain_object()
    if terrain is not None and planned.fingerprint != terrain.fingerprint:
        raise LibraryError(
            f"plan made on terrain {planned.fingerprint}, not the given terrain ({terrain.fingerprint}); "
            "the same config and seed give the same terrain"
        )
    if not plan.steps:
        raise ConfigError("validate: the plan has no steps")
    return plan, robot, planned


def _options(options: ValidateOptions | None, overrides: dict[str, Any]) -> ValidateOptions:
    base = options if options is not None else ValidateOptions()
    if not isinstance(base, ValidateOptions):
        raise ConfigError(f"validate: options must be a ValidateOptions, got {type(base).__name__}")
    unknown = sorted(set(overrides) - {f.name for f in dataclasses.fields(ValidateOptions)})
    if unknown:
        raise TypeError(f"validate() got unexpected keyword argument(s) {unknown}; see ValidateOptions")
    return dataclasses.replace(base, **overrides) if overrides else base


def validate(
    plan,
    *,
    robot: Robot | None = None,
    terrain: Terrain | None = None,
    options: ValidateOptions | None = None,
    print_report: bool = True,
    **overrides: Any,
) -> ValidationReport:
    """Execute a Plan in MuJoCo physics with the whole-body controller and report how it went.

    Args:
        plan: A :class:`~natmo.world.plan.Plan` or the path of a plan file.
        robot: The robot (default: the one the Plan names, :meth:`~natmo.world.plan.Plan.load_robot`;
            ``hrp2`` for a Plan that names none); the plan must have been made for it.
        terrain: If given, the plan must have been made on it (same fingerprint); the scene always
            comes from the plan's own terrain description.
        options: How to execute it (:class:`ValidateOptions`; default: its defaults).
        print_report: Print the report.
        **overrides: :class:`ValidateOptions` fields (``video=...``, ``push=...``), over ``options``.

    Raises:
        LibraryError: The plan (file) is for another robot model or another terrain, or corrupt.
        ConfigError: Not a plan, an empty plan, malformed trajectories or options.
        TypeError: A keyword that is no :class:`ValidateOptions` field.
    """
    opts = _options(options, overrides)
    plan, robot, terr = _load(plan, robot, terrain)
    opts.check()
    problems = plan_problems(plan, robot)
    if problems:
        more = f" (and {len(problems) - 1} more problems)" if len(problems) > 1 else ""
        raise ConfigError(f"validate: malformed plan: {problems[0]}{more}")
    if opts.timing != "plan":
        plan = time_plan(plan, robot, options=pace_options(opts.timing, opts.comfort))
    run = PlanRun(plan, robot, terr, opts)
    try:
        for idx, (step, traj) in enumerate(zip(plan.steps, run.trajectories, strict=True)):
            if not run.execute_step(idx, step, traj):
                break
        if not run.fell and opts.settle > 0:
            run.settle(plan.steps[-1].path[-1])
        report = run.report()
    finally:
        run.close()
    if print_report:
        print(report)
    return report
