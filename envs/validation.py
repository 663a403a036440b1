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
keyword of :func:`validate`. The validator drives the environment only through its public API
(:class:`natmo.envs.base.HumanoidEnv`: torques, physics steps, grasp welds, contact queries);
:class:`_Run` holds one validation's state and executes the Plan step by step.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
import pinocchio as pin
from natmo.envs.control import Trajectory
from natmo.envs.render import OffscreenRenderer, RenderError
from natmo.envs.rewards import RewardScore
from natmo.envs.wbc import ContactLoad, SwingTarget, WBCSettings, WholeBodyController

from natmo.errors import ConfigError, LibraryError
from natmo.robot.config import FootSpec, GraspSpec
from natmo.world.measures import EXECUTED_RATE, MEASURES, MotionRecorder, measure, plan_measures

if TYPE_CHECKING:
    from natmo.robot.model import Robot
    from natmo.world.plan import Plan
    from natmo.world.terrain import Terrain

__all__ = ["validate", "ValidateOptions", "ValidationReport", "StepReport", "Push"]


@dataclass(frozen=True)
class Push:
    """An impulse on the floating base: ``impulse`` [N s] (world axes) spread over ``duration`` [s]
    from simulated time ``time`` [s]."""

    time: float
    impulse: tuple[float, float, float]
    duration: float = 0.1


@dataclass
class StepReport:
    """What happened during one Plan step.

    Attributes:
        index: Step number (0-based).
        change: ``"add right_hand (rung 2)"``...
        duration: Executed duration [s].
        max_joint_error: Largest |q_ref - q| over joints and time [rad].
        rms_joint_error: RMS joint error over joints and time [rad].
        max_base_error: Largest base position error [m].
        max_com_error: Largest CoM tracking error |c_ref - c| [m].
        max_tilt_deg: Largest tilt of the base's z axis from vertical [deg].
        foot_slip: Largest horizontal drift of a loaded sole from where it was loaded [m]
            (``slip_foot`` names the sole).
        peak_torque_ratio: Largest |tau| / tau_max [-], and ``peak_torque_joint`` its joint.
        peak_torque: That torque [N m].
        friction_ratio: Largest |f_t| / (mu f_n) over the robot's contacts with the terrain that
            carry more than 5 % of the robot's weight [-].
        friction_margin: ``1 - friction_ratio`` [-] (< 0: sliding).
        cop_margin: Smallest distance of a fully loaded sole's centre of pressure (from MuJoCo's
            contact forces) to its sole's edge [m] (0: the sole is on an edge, rolling; ``inf``
            without such soles). Soles being loaded or unloaded (ramps) are not counted.
        grasp_margin: Smallest ``1 - |w_i| / bound_i`` of a weld's wrench (20 ms mean) [-]
            (< 0: over its bounds; ``inf`` without grasps).
        max_grasp_force: Largest grasp force component [N].
        qp_failures: Control steps whose QP had no solution; ``qp_relaxed``: solved only without the
            torque limits.
        feedforward_failures: Kept for compatibility (always equal to ``qp_failures``).
        contact_made: Whether the step's contact change was realized (None for a removal).
        message: Why the step failed, or "".
    """

    index: int
    change: str
    duration: float
    max_joint_error: float = 0.0
    rms_joint_error: float = 0.0
    max_base_error: float = 0.0
    max_com_error: float = 0.0
    max_tilt_deg: float = 0.0
    foot_slip: float = 0.0
    slip_foot: str = ""
    peak_torque_ratio: float = 0.0
    peak_torque_joint: str = ""
    peak_torque: float = 0.0
    friction_ratio: float = 0.0
    friction_margin: float = 1.0
    cop_margin: float = math.inf
    grasp_margin: float = math.inf
    max_grasp_force: float = 0.0
    qp_failures: int = 0
    qp_relaxed: int = 0
    feedforward_failures: int = 0
    contact_made: bool | None = None
    message: str = ""


@dataclass
class ValidationReport:
    """The outcome of :func:`validate`.

    Attributes:
        success: Every step completed, no fall, every planned contact made, grasps within bounds,
            the climb achieved.
        failures: Why not (empty on success).
        steps: Per-step reports.
        fell: The fall reason, or "".
        simulated_time: Simulated seconds [s].
        wall_time: Wall-clock seconds of the physics loop [s] (``real_time_factor`` = simulated / wall).
        base_rise: Base height gain from the first to the last state [m].
        planned_base_rise: The Plan's own base height gain, first to last configuration [m].
        climb_required: Planned feet height gain (ladder; 0 on flat ground) [m].
        peak_torques: Joint -> (peak |tau| [N m], limit [N m]).
        final_positions: Contact name -> world position of its frame at the end [m].
        controller: The controller and its settings, as text.
        video: Path of the written video, or None; ``video_message`` says why not.
        measures: The executed motion's measures (:data:`natmo.world.measures.MEASURES`: the
            simulated states at 50 Hz and MuJoCo's applied torques, over the executed steps; the final
            hold is not counted); ``planned_measures``: the same measures of the Plan as planned.
        reward: The run scored with its environment's reward (``LadderClimb-v0``/``FlatWalk-v0``
            defaults; :class:`natmo.envs.rewards.RewardScore`: one environment step per
            ``frame_skip`` physics steps, from the start until the first success or fall, as an
            episode): reward term -> its sum; ``reward_return`` their total, ``reward_steps`` the
            environment steps scored, ``reward_ended`` ``"success"``, ``"fall"`` or ``""``.
    """

    success: bool
    failures: list[str]
    steps: list[StepReport]
    fell: str = ""
    simulated_time: float = 0.0
    wall_time: float = 0.0
    base_rise: float = 0.0
    planned_base_rise: float = 0.0
    climb_required: float = 0.0
    peak_torques: dict[str, tuple[float, float]] = field(default_factory=dict)
    final_positions: dict[str, list[float]] = field(default_factory=dict)
    controller: str = ""
    video: Path | None = None
    video_message: str = ""
    measures: dict[str, float] = field(default_factory=dict)
    planned_measures: dict[str, float] = field(default_factory=dict)
    reward: dict[str, float] = field(default_factory=dict)
    reward_return: float = 0.0
    reward_steps: int = 0
    reward_ended: str = ""

    @property
    def tracking_error(self) -> list[float]:
        """Largest joint tracking error per step [rad]."""
        return [s.max_joint_error for s in self.steps]

    @property
    def foot_slip(self) -> float:
        """Largest foot slip over the plan [m]."""
        return max((s.foot_slip for s in self.steps), default=0.0)

    @property
    def friction_ratio(self) -> float:
        """Largest tangential/normal force ratio over the friction coefficient [-]."""
        return max((s.friction_ratio for s in self.steps), default=0.0)

    @property
    def com_error(self) -> float:
        """Largest CoM tracking error over the plan [m]."""
        return max((s.max_com_error for s in self.steps), default=0.0)

    @property
    def grasp_margin(self) -> float:
        """Smallest grasp margin over the plan [-] (inf without grasps)."""
        return min((s.grasp_margin for s in self.steps), default=math.inf)

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.simulated_time / self.wall_time if self.wall_time > 0 else math.inf

    def to_dict(self) -> dict[str, Any]:
        """A JSON-friendly summary (infinite margins as None)."""
        from dataclasses import asdict

        def clean(x):
            if isinstance(x, float) and not math.isfinite(x):
                return None
            if isinstance(x, dict):
                return {k: clean(v) for k, v in x.items()}
            if isinstance(x, list | tuple):
                return [clean(v) for v in x]
            return x

        d = clean(asdict(self))
        d["video"] = None if self.video is None else str(self.video)
        d["real_time_factor"] = clean(self.real_time_factor)
        return d

    def __str__(self) -> str:
        head = "SUCCESS" if self.success else "FAILED"
        lines = [
            f"validation: {head} ({len(self.steps)} steps, {self.simulated_time:.2f} s simulated, "
            f"{self.real_time_factor:.1f}x real time; {self.controller})"
        ]
        lines += [f"  failure: {f}" for f in self.failures]
        lines.append(
            "  step  change                     dur[s]  CoM err[m]  tilt[deg]  joint err[rad]  slip[m]"
            "  peak tau/limit         fric.margin  CoP margin[m]  grasp margin  contact"
        )

        def fmt(x, spec):
            return f"{x:{spec}}" if math.isfinite(x) else " " * (int(spec.split(".")[0]) - 1) + "-"

        for s in self.steps:
            made = {None: "-", True: "made", False: "NOT MADE"}[s.contact_made]
            qp = f"  QP failed x{s.qp_failures}" if s.qp_failures else ""
            lines.append(
                f"  {s.index:4d}  {s.change[:25]:25s}  {s.duration:6.2f}"
                f"  {s.max_com_error:10.4f}  {s.max_tilt_deg:9.2f}"
                f"  {s.max_joint_error:14.4f}  {s.foot_slip:7.4f}"
                f"  {s.peak_torque_ratio:5.2f} {s.peak_torque_joint:15s}"
                f"  {s.friction_margin:11.2f}  {fmt(s.cop_margin, '13.3f')}  {fmt(s.grasp_margin, '12.2f')}  {made}{qp}"
            )
        lines.append(
            f"  base rise {self.base_rise:+.3f} m (planned {self.planned_base_rise:+.3f} m; "
            f"climb required {self.climb_required:.3f} m)"
        )
        worst = sorted(self.peak_torques.items(), key=lambda kv: -kv[1][0] / kv[1][1])[:3]
        lines.append("  peak torques: " + ", ".join(f"{j} {p:.1f}/{lim:.0f} N m" for j, (p, lim) in worst))
        if self.measures:
            lines.append("  measure               planned    executed")
            pl, ex = self.planned_measures, self.measures
            lines += [f"  {m:18s}  {pl.get(m, math.nan):10.4g}  {ex[m]:10.4g}" for m in MEASURES if m in ex]
        if self.reward_steps:
            lines.append(
                f"  env reward: return {self.reward_return:.1f} over {self.reward_steps} env steps"
                f" ({self.reward_ended or 'no success or fall'})"
            )
        lines.append(f"  video: {self.video}" if self.video else f"  video: none ({self.video_message or 'not asked'})")
        return "\n".join(lines)


def _load(plan, robot: Robot | None, terrain: Terrain | None) -> tuple[Plan, Robot, Terrain]:
    from natmo.robot.model import Robot as RobotCls
    from natmo.world.plan import Plan

    if isinstance(plan, str | Path):
        plan = Plan.load(plan, robot=robot, terrain=terrain)
    elif not isinstance(plan, Plan):
        raise ConfigError(f"validate: expected a Plan or a plan file path, got {type(plan).__name__}")
    if robot is None:  # the robot the Plan names; older Plans name none: HRP-2
        robot = plan.load_robot() if plan.robot else RobotCls.load("hrp2")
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


class _VideoWriter:
    """Streams frames to a temporary file beside the target (constant memory) and renames it at the end."""

    def __init__(self, env, path: Path, *, fps: int, width: int, height: int, camera: str, contact_forces: bool):
        import imageio.v2 as imageio

        self.path, self.fps, self.frames = path, fps, 0
        self.contact_forces = contact_forces
        self.force_scale = 2.0 / (env.robot.mass * 9.81)  # the robot's weight: a 2 m arrow
        if contact_forces:  # MuJoCo draws a force f as an arrow of length f * map.force / meanmass
            env.model.vis.map.force = self.force_scale * float(env.model.stat.meanmass)
            env.model.vis.scale.forcewidth = 0.04
            env.model.vis.rgba.contactforce = (1.0, 0.25, 0.1, 1.0)
        self.renderer = OffscreenRenderer(
            env.model, env.data, width=width, height=height, camera=camera, contact_forces=contact_forces
        )
        self.every = max(1, int(round(1.0 / (fps * env.model.opt.timestep))))
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, self.tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
        os.close(fd)
        if path.suffix.lower() == ".gif":
            self.writer = imageio.get_writer(self.tmp, mode="I", duration=1.0 / fps, loop=0)
        else:
            self.writer = imageio.get_writer(self.tmp, fps=fps, macro_block_size=8)

    def maybe(self, env, k: int, grasp_forces: dict | None = None) -> None:
        if k % self.every == 0:
            arrows = []
            if self.contact_forces and grasp_forces:  # the welds' forces on the hands (world axes), in blue
                for hand, f in grasp_forces.items():
                    p = env.site_position(hand)
                    arrows.append((p, p + self.force_scale * f, (0.2, 0.5, 1.0, 1.0)))
            self.writer.append_data(self.renderer.render(arrows=arrows))
            self.frames += 1

    def abort(self) -> None:
        """Close the video and delete it (a validation that ended in an error)."""
        self.frames = 0
        self.finish()

    def finish(self) -> Path | None:
        """Close the video; rename it over the target if it has frames (else delete it)."""
        self.renderer.close()
        try:
            self.writer.close()
            if self.frames:
                os.chmod(self.tmp, 0o644)
                os.replace(self.tmp, self.path)
                return self.path
            return None
        finally:
            if os.path.exists(self.tmp):
                os.unlink(self.tmp)


def _perturb_masses(model: mujoco.MjModel, n_robot_bodies: int, scale: float, noise: float, seed: int) -> None:
    """Scale the simulated robot links' masses and inertias (the controller keeps its model)."""
    if not (math.isfinite(scale) and scale > 0 and math.isfinite(noise) and 0 <= noise < 1):
        raise ConfigError(f"validate: mass_scale must be > 0 and mass_noise in [0, 1), got {scale!r}, {noise!r}")
    rng = np.random.default_rng(seed)
    factors = scale * (1.0 + rng.uniform(-noise, noise, n_robot_bodies))
    factors[0] = 1.0  # the world body
    model.body_mass[:n_robot_bodies] *= factors
    model.body_inertia[:n_robot_bodies] *= factors[:, None]


class _Limb:
    """The controller-side state of one contact: held (with a load factor), pending, or free."""

    __slots__ = ("contact", "load", "rate", "anchor", "pose")

    def __init__(self, contact, load: float, anchor, pose=None):
        self.contact = contact
        self.load = load
        self.rate = 0.0  # d(load)/dt [1/s]
        self.anchor = anchor  # sole xy where it was loaded (slip reference)
        self.pose = pose  # frame placement where it was loaded (the controller holds it there)


@dataclass(frozen=True)
class ValidateOptions:
    """How :func:`validate` executes a Plan; each field is also a keyword argument of :func:`validate`.

    Attributes:
        video: Write an ``.mp4`` or ``.gif`` of the run here (skipped with a message where no GL
            backend renders).
        camera, width, height, fps: Video camera (``side``, ``oblique``, ``back``, ``track``), size
            [pixels] and frame rate [1/s].
        contact_forces: Draw MuJoCo's contact forces in the video (the robot's weight is a 2 m arrow).
        settle: Time the final configuration is held after the last step [s].
        grasp_tolerance: Largest grasp-frame distance to a rung axis for a grasp to attach [m].
        grasp_speed: Largest grasp-frame speed relative to the rung for a grasp to attach [m/s].
        grasp_torquescale: How firmly a grasp weld holds the hand's orientation (1 as its position,
            0 not at all).
        foot_tolerance: Largest sole-frame distance to its planned placement for a foot contact [m].
        climb_tolerance: Allowed shortfall of the base rise against the climbed height [m].
        touchdown: A placed foot must touch the terrain, a reaching hand attach, within this time
            after its step ends [s].
        ramp: Duration of the load ramps at contact changes [s] (unloading ends with the step).
        settings: Gains and weights of the whole-body controller.
        solver: QP solver of the controller (``"daqp"``, or a qpsolvers name).
        time_scale: Execute every step this many times slower than its time stamps (> 0; 1 = as
            planned). For diagnosis only: the Plan's own timing is what is validated by default
            (see :func:`natmo.envs.timing.retime` to make a Plan's timing feasible).
        smoothing: The reference's Gaussian time filter [s] (see :class:`~natmo.envs.control.Trajectory`;
            it keeps the Plan's timing and every step's end configurations; 0: the plain spline).
        push: An impulse on the base (robustness probe), or None.
        mass_scale: Factor on every simulated link mass and inertia (the controller's model keeps
            the nominal ones).
        mass_noise: Relative per-link mass error, uniform in ``+-mass_noise`` (seeded by ``mass_seed``).
        mass_seed: Seed of ``mass_noise``.
    """

    video: str | Path | None = None
    camera: str = "side"
    width: int = 640
    height: int = 480
    fps: int = 25
    contact_forces: bool = True
    settle: float = 0.5
    grasp_tolerance: float = 0.03
    grasp_speed: float = 0.1
    grasp_torquescale: float = 1.0
    foot_tolerance: float = 0.03
    climb_tolerance: float = 0.05
    touchdown: float = 0.5
    ramp: float = 0.2
    settings: WBCSettings | None = None
    solver: str = "daqp"
    time_scale: float = 1.0
    smoothing: float = 0.1
    push: Push | None = None
    mass_scale: float = 1.0
    mass_noise: float = 0.0
    mass_seed: int = 0

    def check(self) -> None:
        """Refuse bad values (:class:`~natmo.errors.ConfigError`)."""
        from natmo.envs.scene import CAMERAS

        from natmo import checks

        for name in ("fps", "width", "height"):
            checks.positive_int(f"validate: {name}", getattr(self, name))
        checks.choice("validate: camera", self.camera, CAMERAS)  # not a video silently dropped

        for name in ("time_scale", "ramp", "touchdown"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ConfigError(f"validate: {name} must be a number > 0, got {value!r}")
        checks.nonneg_float("validate: settle", self.settle)
        checks.positive_float("validate: mass_scale", self.mass_scale)
        checks.fraction("validate: mass_noise", self.mass_noise)
        checks.nonneg_int("validate: mass_seed", self.mass_seed)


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
    from natmo.world.plan import plan_problems

    opts = _options(options, overrides)
    plan, robot, terr = _load(plan, robot, terrain)
    opts.check()
    problems = plan_problems(plan, robot)
    if problems:
        more = f" (and {len(problems) - 1} more problems)" if len(problems) > 1 else ""
        raise ConfigError(f"validate: malformed plan: {problems[0]}{more}")
    run = _Run(plan, robot, terr, opts)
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


def _make_env(robot: Robot, terr: Terrain, opts: ValidateOptions):
    """The task's environment with torque actuators, the simulated masses perturbed as asked."""
    from natmo.envs.flat import FlatWalkEnv
    from natmo.envs.ladder import LadderClimbEnv

    cls = LadderClimbEnv if terr.kind == "ladder" else FlatWalkEnv
    env = cls(
        robot=robot,
        terrain=terr,
        reset_noise_scale=0.0,
        grasp_tolerance=opts.grasp_tolerance,
        grasp_speed=opts.grasp_speed,
        grasp_torquescale=opts.grasp_torquescale,
        actuation="motor",
    )
    if opts.mass_scale != 1.0 or opts.mass_noise != 0.0:
        scale, noise = float(opts.mass_scale), float(opts.mass_noise)
        _perturb_masses(env.model, robot.mj_model.nbody, scale, noise, int(opts.mass_seed))
    return env


def _open_video(env, opts: ValidateOptions) -> tuple[_VideoWriter | None, str]:
    """The video writer (or None) and why there is none where one was asked for."""
    if opts.video is None:
        return None, ""
    try:
        writer = _VideoWriter(
            env,
            Path(opts.video),
            fps=opts.fps,
            width=opts.width,
            height=opts.height,
            camera=opts.camera,
            contact_forces=opts.contact_forces,
        )
    except RenderError as exc:
        return None, str(exc)
    return writer, ""


@dataclass
class _Phase:
    """One executed Plan step (or the final hold): its reference, its limb changes, its running sums."""

    traj: Trajectory
    rep: StepReport
    n: int  # physics steps
    ramp: float  # the unloading ramp [s]
    t_unload: float  # when the unloading starts [s]
    moving: str | None  # the limb being added
    unload: str | None  # the contact being removed
    target: pin.SE3 | None  # the moving limb's planned placement
    moving_fid: list[int]  # its frame while it swings (empty once loaded)
    f0: int  # the controller's QP failure count at the start
    r0: int  # ... and relaxation count
    sq: float = 0.0  # sum of squared joint errors
    count: int = 0


@dataclass
class _GraspWatch:
    """The grasp welds' wrenches against their bounds (20 ms means), for the step reports."""

    bounds: dict[str, np.ndarray]  # hand -> |wrench| bounds (force, moment)
    hist: dict[str, deque] = field(default_factory=dict)
    reported: set[tuple[int, str]] = field(default_factory=set)  # (step, hand) already over its bounds
    world: dict[str, np.ndarray] = field(default_factory=dict)  # hand -> weld force, world axes [N] (video)
    load: float = 0.0  # the latest largest |w_i| / bound_i of the welds (20 ms means) [-]

    def __post_init__(self):
        self.hist = {h: deque(maxlen=10) for h in self.bounds}

    def measure(self, env, q, rep: StepReport, failures: list[str]) -> None:
        self.world.clear()
        self.load = 0.0
        for h, w in env.grasp_wrenches(q).items():
            self.world[h] = env.site_pose(h).rotation @ w[:3]
            self.hist[h].append(w)
            mean = np.mean(self.hist[h], axis=0)
            use = np.abs(mean) / self.bounds[h]
            self.load = max(self.load, float(use.max()))
            rep.grasp_margin = min(rep.grasp_margin, 1.0 - float(use.max()))
            rep.max_grasp_force = max(rep.max_grasp_force, float(np.max(np.abs(w[:3]))))
            if use.max() > 1.0 and (rep.index, h) not in self.reported:
                self.reported.add((rep.index, h))
                axis = int(np.argmax(use))
                what = ("force", "moment")[axis // 3] + " " + "xyz"[axis % 3]
                unit = "N" if axis < 3 else "N m"
                failures.append(
                    f"step {rep.index}: {h}'s grasp carries {what} {abs(mean[axis]):.1f} {unit} > its bound "
                    f"{self.bounds[h][axis]:g} {unit} (20 ms mean, t = {env.time:.2f} s)"
                )


class _Run:
    """One validation: the environment, the controller and the contacts' state, advanced step by step.

    A contact is *held* (a :class:`_Limb`, loaded by a factor that ramps), *pending* (placed, waiting
    for touchdown or for its grasp to attach: ``name -> (step, deadline [s], contact, target pose)``)
    or free.
    """

    def __init__(self, plan: Plan, robot: Robot, terr: Terrain, opts: ValidateOptions):
        self.plan, self.robot, self.terr, self.opts = plan, robot, terr, opts
        self.wbc = WholeBodyController(robot, settings=opts.settings, solver=opts.solver)
        self.trajectories = [
            Trajectory(robot, np.asarray(s.times) * opts.time_scale, s.path, smoothing=opts.smoothing)
            for s in plan.steps
        ]
        self.env = env = _make_env(robot, terr, opts)  # last: nothing after it can fail but the reset
        env.reset(seed=0, options={"q": self.trajectories[0].q0})
        self.score = RewardScore(env)  # the run, scored with the env's reward
        self.writer, self.video_message = _open_video(env, opts)
        self.peak = np.zeros(robot.n_joints)
        self.failures: list[str] = []
        self.reports: list[StepReport] = []
        self.fell = ""
        self.k_phys = 0
        self.base0 = env.base_height()
        self.dt = env.physics_dt
        self.trace = MotionRecorder()  # the executed motion, for the measures
        self.record_every = max(1, round(1.0 / (EXECUTED_RATE * self.dt)))
        self.weight = robot.mass * 9.81
        self.feet = {n for n in robot.contact_names if isinstance(robot.contact_spec(n), FootSpec)}
        self.grasps = _GraspWatch(
            {
                n: np.concatenate([s.force_limit, s.moment_limit])
                for n in robot.contact_names
                if isinstance(s := robot.contact_spec(n), GraspSpec)
            }
        )
        self.sole_box = {f: _sole_box(robot, f) for f in self.feet}
        self.held: dict[str, _Limb] = {}
        self.pending: dict[str, tuple[int, float, Any, Any]] = {}
        self.equilibria: dict[tuple, Any] = {}
        for c in plan.steps[0].stance(robot, terr).contacts:
            if c.name in self.grasps.bounds and not env.set_grasp(c.name, True):
                continue  # reported as missing by the first step
            self.held[c.name] = _Limb(c, 1.0, env.site_position(c.name)[:2], env.site_pose(c.name))
        self.q, self.v = env.state()
        self.wall0 = time.perf_counter()

    # ------------------------------------------------------------------ contacts

    def close(self) -> None:
        """Release the video (deleted if unfinished) and the environment."""
        if self.writer is not None:
            self.writer.abort()
            self.writer = None
        self.env.close()

    def frame_id(self, name: str) -> int:
        return self.robot.frame_id(self.robot.contact_spec(name).frame)

    def load_limb(self, name: str, contact, rep_index: int) -> None:
        """Hold a contact from now on, its load ramping up from 0."""
        env = self.env
        limb = _Limb(contact, 0.0, env.site_position(name)[:2], env.site_pose(name))
        limb.rate = 1.0 / self.opts.ramp
        self.held[name] = limb
        if self.reports[rep_index].contact_made is None:
            self.reports[rep_index].contact_made = True

    def release(self, name: str) -> None:
        self.held.pop(name, None)
        if name in self.grasps.bounds:
            self.env.set_grasp(name, False)

    def not_made(self, k_step: int, name: str, why: str) -> None:
        rep = self.reports[k_step]
        rep.contact_made = False
        rep.message = f"planned contact not made: {name} {why}"
        self.failures.append(f"step {k_step}: {rep.message}")

    def check_pending(self) -> None:
        """Load the pending contacts that touched down or attached; fail those past their deadline."""
        touching = self.env.foot_contacts()
        for name, (k_step, deadline, contact, _) in list(self.pending.items()):
            made = bool(touching.get(name)) if name in self.feet else self.env.set_grasp(name, True)
            if made:
                del self.pending[name]
                self.load_limb(name, contact, k_step)
            elif self.env.time > deadline:
                del self.pending[name]
                limit = self.opts.touchdown
                why = (
                    f"placed but not touching within {limit} s"
                    if name in self.feet
                    else f"did not attach within {limit} s ({self.env.grasp_refusal.get(name, 'refused')})"
                )
                self.not_made(k_step, name, why)

    def _placed(self, name: str, pose: pin.SE3):
        from natmo.robot.contacts import make_contact
        from natmo.world.terrain import with_friction

        return with_friction(make_contact(self.robot, name, pose), self.terr)

    # ------------------------------------------------------------------ one Plan step
    def execute_step(self, idx: int, step, traj: Trajectory) -> bool:
        """Run one Plan step: enter its stance, execute its motion, realize its contact change.

        Returns:
            False when the robot fell (or the controller failed): the validation stops.
        """
        ch = step.change
        rep = StepReport(idx, f"{ch.kind} {ch.name}" + (f" ({ch.target})" if ch.target else ""), traj.duration)
        self.reports.append(rep)
        stance = step.stance(self.robot, self.terr)  # soles on rungs: line contacts (with_friction)
        self._enter_stance(idx, stance, rep)
        self._check_equilibrium(idx, stance, step.path[0], rep)
        target = None
        if ch.kind == "add":
            frame = self.robot.contact_spec(ch.name).frame
            target = ch.pose if ch.pose is not None else self.robot.frame_placement(step.path[-1], frame)
        unload = ch.name if ch.kind == "remove" and ch.name in self.held else None
        ok = self.drive(
            traj, traj.duration, rep, moving=ch.name if ch.kind == "add" else None, unload=unload, target=target
        )
        self.trace.cut(ch.name)
        if not ok:
            self.failures.append(self.fell)
            return False
        if ch.kind == "remove":
            self.release(ch.name)
        else:
            self._realize(idx, ch, target, rep)
        return True

    def _enter_stance(self, idx: int, stance, rep: StepReport) -> None:
        """Hold the stance's contacts (grasps attach now), release those it lacks, report missing ones."""
        missing = []
        for c in stance.contacts:
            if c.name in self.held:
                self.held[c.name].contact = c
            elif c.name not in self.pending:
                if c.name in self.grasps.bounds and self.env.set_grasp(c.name, True):
                    self.load_limb(c.name, c, idx)
                else:
                    missing.append(c.name)
        for name in [n for n in self.held if n not in stance]:  # held but not in the plan's stance: released
            self.release(name)
        if missing:
            rep.message = f"stance contact(s) not in place at the start: {', '.join(missing)}"
            self.failures.append(f"step {idx}: {rep.message}")

    def _check_equilibrium(self, idx: int, stance, q, rep: StepReport) -> None:
        from natmo.robot.balance import Equilibrium

        eq_res = _equilibrium(Equilibrium, self.robot, stance, q, self.equilibria, tuple(sorted(stance.names)))
        if eq_res is not None and not eq_res.feasible:
            msg = (
                f"the stance {list(stance.names)} cannot hold the robot: {eq_res.limiting} (margin {eq_res.margin:.3f})"
            )
            rep.message = rep.message or msg
            self.failures.append(f"step {idx}: {msg}")

    def _realize(self, idx: int, ch, target: pin.SE3, rep: StepReport) -> None:
        """At the end of an ``add`` step: load the contact if it is in place, or wait for it (pending)."""
        env, name = self.env, ch.name
        contact = self._placed(name, target)
        if name in self.held:
            self.held[name].contact = contact
            rep.contact_made = True
            return
        gap = float(np.linalg.norm(env.site_position(name) - target.translation))
        where = ch.target or "its pose"
        if name in self.feet:
            if gap > self.opts.foot_tolerance:
                touching = ", touching" if env.foot_contacts().get(name) else ", not touching"
                self.not_made(idx, name, f"at {where} (its frame is {gap:.3f} m away{touching})")
                return
            made = bool(env.foot_contacts().get(name))
        else:
            if gap > self.opts.grasp_tolerance:
                self.not_made(idx, name, f"at {where} (its frame is {gap:.3f} m from the planned grasp)")
                return
            made = env.set_grasp(name, True)
        if made:
            self.load_limb(name, contact, idx)
        else:
            self.pending[name] = (idx, env.time + self.opts.touchdown, contact, target)

    def settle(self, q) -> None:
        """Hold the final configuration for ``settle`` seconds."""
        rep = StepReport(len(self.plan.steps), "settle (hold the last posture)", self.opts.settle)
        self.reports.append(rep)
        if not self.drive(Trajectory(self.robot, [0.0], [q]), self.opts.settle, rep, moving=None, unload=None):
            self.failures.append(self.fell)

    # ------------------------------------------------------------------ the physics loop
    def drive(self, traj: Trajectory, duration: float, rep: StepReport, *, moving, unload, target=None) -> bool:
        """Track ``traj`` for ``duration`` seconds, the controller acting every physics step; False on a fall."""
        ramp = min(self.opts.ramp, 0.5 * duration)
        ph = _Phase(
            traj,
            rep,
            n=int(math.ceil(duration / self.dt - 1e-9)),
            ramp=ramp,
            t_unload=duration - ramp,
            moving=moving,
            unload=unload,
            target=target,
            moving_fid=[self.frame_id(moving)] if moving is not None and moving not in self.held else [],
            f0=self.wbc.failures,
            r0=self.wbc.relaxations,
        )
        for i in range(ph.n):
            if not self._control_step(ph, i):
                break
        rep.rms_joint_error = math.sqrt(ph.sq / max(ph.count, 1))
        rep.qp_failures = rep.feedforward_failures = self.wbc.failures - ph.f0
        rep.qp_relaxed = self.wbc.relaxations - ph.r0
        if rep.qp_failures:
            self.failures.append(
                f"step {rep.index}: {rep.qp_failures} control steps without a QP solution ({rep.message})"
            )
        return not self.fell

    def _update_loads(self, ph: _Phase, t: float) -> None:
        """Ramp the held contacts' loads; start unloading the contact to remove."""
        if ph.unload is not None and ph.unload in self.held and t >= ph.t_unload and self.held[ph.unload].rate >= 0:
            self.held[ph.unload].rate = -1.0 / ph.ramp
        for limb in self.held.values():
            if limb.rate:
                limb.load = min(1.0, max(0.0, limb.load + limb.rate * self.dt))
                if limb.load in (0.0, 1.0) and limb.rate > 0:
                    limb.rate = 0.0
        if ph.moving_fid and ph.moving in self.held:
            ph.moving_fid = []

    def _pending_targets(self, ph: _Phase) -> list[SwingTarget]:
        """Swing targets holding the pending limbs at their placements (a placed foot pressed gently down)."""
        out = []
        for name, (_, deadline, _, target) in self.pending.items():
            pose = target.copy()
            if name in self.feet:
                pose.translation = pose.translation - [
                    0.0,
                    0.0,
                    min(0.02, 0.05 * (self.env.time - deadline + self.opts.touchdown)),
                ]
            out.append(SwingTarget(self.frame_id(name), pose, np.zeros(6), np.zeros(6)))
        return out

    def _control_step(self, ph: _Phase, i: int) -> bool:
        """One physics step: the controller's torques, the step, the measurements; False to stop."""
        env, rep = self.env, ph.rep
        ref = ph.traj(ph.traj.t0 + i * self.dt)
        self._update_loads(ph, i * self.dt)
        c_ref, vc_ref, ac_ref, swing = self.wbc.reference(ref.q, ref.v, ref.a, ph.moving_fid)
        swing += self._pending_targets(ph)
        loads = [ContactLoad(limb.contact, limb.load, limb.pose) for limb in self.held.values()]
        try:
            res = self.wbc.compute(self.q, self.v, ref.q, ref.v, ref.a, loads, swing, (c_ref, vc_ref, ac_ref))
        except Exception as exc:  # a bad state must end the validation with a reason, not a crash
            self.fell = f"controller error during step {rep.index} at t = {env.time:.2f} s: {exc}"
            return False
        if not res.ok and not rep.message:
            rep.message = f"{res.message} at t = {env.time:.2f} s"
        env.apply_torques(res.tau)
        push = self.opts.push
        if push is not None:
            on = push.time <= env.time < push.time + push.duration
            env.apply_base_force(np.asarray(push.impulse, float) / push.duration if on else 0.0)
        env.step_physics()
        self.score.physics_step()
        self.k_phys += 1
        if self.writer is not None:
            self.writer.maybe(env, self.k_phys, self.grasps.world)
        if env.diverged():
            self.fell = f"fell during step {rep.index} at t = {env.time:.2f} s: {env.fall_reason()}"
            return False
        self.q, self.v = env.state()
        self._track(ph, ref.q, c_ref)
        if self.k_phys % self.record_every == 0:
            self.trace.append(env.time, self.q, self.v, env.joint_torques(), self.grasps.load)
        if self.pending:
            self.check_pending()
        if ph.moving_fid and ph.moving in self.feet and i % 5 == 0 and env.foot_contacts().get(ph.moving):
            self._early_touchdown(ph)
        if i % 2 == 0:
            self.grasps.measure(env, self.q, rep, self.failures)
        return i % 5 != 0 or self._watch_contacts(rep)

    def _track(self, ph: _Phase, q_ref: np.ndarray, c_ref: np.ndarray) -> None:
        """Tracking errors, tilt and peak torques of the state just reached."""
        rep, q = ph.rep, self.q
        err = q_ref[7:] - q[7:]
        ph.sq += float(err @ err)
        ph.count += self.robot.n_joints
        rep.max_joint_error = max(rep.max_joint_error, float(np.max(np.abs(err))))
        rep.max_base_error = max(rep.max_base_error, float(np.linalg.norm(q_ref[:3] - q[:3])))
        rep.max_com_error = max(rep.max_com_error, float(np.linalg.norm(c_ref - self.wbc.data.com[0])))
        rep.max_tilt_deg = max(rep.max_tilt_deg, math.degrees(self.env.base_tilt()))
        tau = np.abs(self.env.joint_torques())
        np.maximum(self.peak, tau, out=self.peak)
        ratio = tau / self.robot.torque_limit
        j = int(np.argmax(ratio))
        if ratio[j] > rep.peak_torque_ratio:
            rep.peak_torque_ratio, rep.peak_torque_joint = float(ratio[j]), self.robot.joint_names[j]
            rep.peak_torque = float(tau[j])

    def _early_touchdown(self, ph: _Phase) -> None:
        """The swinging foot touched the terrain before the step's end: load it once near its placement."""
        if np.linalg.norm(self.env.site_position(ph.moving) - ph.target.translation) <= self.opts.foot_tolerance:
            self.load_limb(ph.moving, self._placed(ph.moving, ph.target), ph.rep.index)
            ph.moving_fid = []

    def _watch_contacts(self, rep: StepReport) -> bool:
        """Friction, centre-of-pressure and slip of the contacts, and the fall criteria; False on a fall."""
        env, light = self.env, 0.05 * self.weight
        rep.friction_ratio = max(rep.friction_ratio, env.friction_ratio(light))
        rep.friction_margin = 1.0 - rep.friction_ratio
        for f, (cop, fn) in env.centers_of_pressure().items():
            limb = self.held.get(f)
            if limb is not None and limb.load >= 1.0 and limb.rate == 0.0 and fn > light:
                rep.cop_margin = min(rep.cop_margin, _box_margin(self.sole_box[f], cop))
        for f, limb in self.held.items():
            if f in self.feet:
                slip = float(np.linalg.norm(env.site_position(f)[:2] - limb.anchor))
                if slip > rep.foot_slip:
                    rep.foot_slip, rep.slip_foot = slip, f
        reason = env.fall_reason()
        if reason:
            self.fell = f"fell during step {rep.index} at t = {env.time:.2f} s: {reason}"
            return False
        return True

    # ------------------------------------------------------------------ the outcome
    def report(self) -> ValidationReport:
        """The report; contacts still pending count as not made, a ladder climb must have happened."""
        wall = time.perf_counter() - self.wall0
        env, robot, plan, opts = self.env, self.robot, self.plan, self.opts
        for name, (k_step, _, _, _) in self.pending.items():
            if not self.fell:
                self.not_made(k_step, name, f"placed but not in contact within {opts.touchdown} s (the run ended)")
        self.score.finish()
        rise = env.base_height() - self.base0
        ladder = self.terr.kind == "ladder"
        climb = _climb_required(robot, plan) if ladder else 0.0
        planned_rise = float(plan.steps[-1].path[-1][2] - plan.steps[0].path[0][2])
        if ladder and climb > 0 and rise < climb - opts.climb_tolerance:
            self.failures.append(
                f"the base rose {rise:.3f} m, the plan climbs {climb:.3f} m (tolerance {opts.climb_tolerance} m; "
                f"the plan's own base rises {planned_rise:.3f} m)"
            )
        video_path = self.writer.finish() if self.writer is not None else None
        self.writer = None
        video_message = self.video_message
        if opts.video is not None and video_path is None and not video_message:
            video_message = "no frames"
        limits = zip(robot.joint_names, self.peak, robot.torque_limit, strict=True)
        return ValidationReport(
            success=not self.failures,
            failures=self.failures,
            steps=self.reports,
            fell=self.fell,
            simulated_time=env.time,
            wall_time=wall,
            base_rise=rise,
            planned_base_rise=planned_rise,
            climb_required=climb,
            peak_torques={j: (float(p), float(lim)) for j, p, lim in limits},
            final_positions={c: env.site_position(c).tolist() for c in robot.contact_names},
            controller=f"whole-body QP ({opts.solver}) at {1.0 / self.dt:.0f} Hz, torque actuators",
            video=video_path,
            video_message=video_message,
            measures=measure(robot, self.trace.motions),
            planned_measures=plan_measures(plan, robot),
            reward=dict(self.score.terms),
            reward_return=self.score.total,
            reward_steps=self.score.steps,
            reward_ended=self.score.ended,
        )


def _equilibrium(cls, robot, stance, q, cache: dict, key):
    """Static equilibrium of the stance at q (None when the LP itself fails)."""
    try:
        eq = cache.get(key)
        if eq is None or eq.stance is not stance:
            eq = cache[key] = cls(robot, stance)
        return eq.check(q)
    except Exception:  # a diagnosis, never a crash
        return None


def _sole_box(robot, foot: str) -> np.ndarray:
    """(xmin, xmax, ymin, ymax) of a sole's corners in its frame [m]."""
    from natmo.robot.contacts import make_contact

    c = make_contact(robot, foot, pin.SE3.Identity()).corners
    return np.array([c[:, 0].min(), c[:, 0].max(), c[:, 1].min(), c[:, 1].max()])


def _box_margin(box: np.ndarray, p: np.ndarray) -> float:
    return float(min(p[0] - box[0], box[1] - p[0], p[1] - box[2], box[3] - p[1]))


def _climb_required(robot: Robot, plan: Plan) -> float:
    """Mean planned sole height gain from the first stance to the final one [m] (0 without feet)."""

    def feet_height(contacts: dict[str, pin.SE3]) -> float | None:
        zs = [p.translation[2] for n, p in contacts.items() if isinstance(robot.contact_spec(n), FootSpec)]
        return float(np.mean(zs)) if zs else None

    first = feet_height(plan.steps[0].contacts)
    last = dict(plan.steps[-1].contacts)
    ch = plan.steps[-1].change
    if ch.kind == "add" and ch.pose is not None:
        last[ch.name] = ch.pose
    else:
        last.pop(ch.name, None)
    final = feet_height(last)
    if first is None or final is None:
        return 0.0
    return max(0.0, final - first)
