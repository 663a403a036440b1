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
"""

from __future__ import annotations

import math
import os
import tempfile
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
import pinocchio as pin
from natmo.envs.control import Trajectory
from natmo.envs.render import OffscreenRenderer, RenderError
from natmo.envs.wbc import ContactLoad, SwingTarget, WBCSettings, WholeBodyController

from natmo.errors import ConfigError, LibraryError
from natmo.robot.config import FootSpec, GraspSpec

if TYPE_CHECKING:
    from natmo.robot.model import Robot
    from natmo.world.plan import Plan
    from natmo.world.terrain import Terrain

__all__ = ["validate", "ValidationReport", "StepReport", "Push"]

RUNG_FRICTION = 1.0  # fraction of a sole's friction the controller assumes on a round rung (the planner: 1)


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
        lines.append(f"  video: {self.video}" if self.video else f"  video: none ({self.video_message or 'not asked'})")
        return "\n".join(lines)


def _load(plan, robot: Robot | None, terrain: Terrain | None) -> tuple[Plan, Robot, Terrain]:
    from natmo.robot.model import Robot as RobotCls
    from natmo.world.plan import Plan

    robot = robot if robot is not None else RobotCls.load("hrp2")
    if isinstance(plan, str | Path):
        plan = Plan.load(plan, robot=robot, terrain=terrain)
    elif not isinstance(plan, Plan):
        raise ConfigError(f"validate: expected a Plan or a plan file path, got {type(plan).__name__}")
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
            env.model, width=width, height=height, camera=camera, contact_forces=contact_forces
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
            self.writer.append_data(self.renderer.render(env.data, arrows=arrows))
            self.frames += 1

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

    __slots__ = ("contact", "load", "rate", "since", "anchor", "pose")

    def __init__(self, contact, load: float, since: float, anchor, pose=None):
        self.contact = contact
        self.load = load
        self.rate = 0.0  # d(load)/dt [1/s]
        self.since = since
        self.anchor = anchor  # sole xy where it was loaded (slip reference)
        self.pose = pose  # frame placement where it was loaded (the controller holds it there)


def validate(
    plan,
    *,
    robot: Robot | None = None,
    terrain: Terrain | None = None,
    video: str | Path | None = None,
    camera: str = "side",
    width: int = 640,
    height: int = 480,
    fps: int = 25,
    contact_forces: bool = True,
    settle: float = 0.5,
    grasp_tolerance: float = 0.03,
    grasp_speed: float = 0.1,
    grasp_torquescale: float = 1.0,
    foot_tolerance: float = 0.03,
    climb_tolerance: float = 0.05,
    touchdown: float = 0.5,
    ramp: float = 0.2,
    settings: WBCSettings | None = None,
    solver: str = "daqp",
    time_scale: float = 1.0,
    smoothing: float = 0.1,
    push: Push | None = None,
    mass_scale: float = 1.0,
    mass_noise: float = 0.0,
    mass_seed: int = 0,
    print_report: bool = True,
) -> ValidationReport:
    """Execute a Plan in MuJoCo physics with the whole-body controller and report how it went.

    Args:
        plan: A :class:`~natmo.world.plan.Plan` or the path of a plan file.
        robot: The robot (default: the shipped ``hrp2``); the plan must have been made for it.
        terrain: If given, the plan must have been made on it (same fingerprint); the scene always
            comes from the plan's own terrain description.
        video: Write an ``.mp4`` or ``.gif`` of the run here (skipped with a message where no GL
            backend renders).
        camera, width, height, fps: Video camera (``side``, ``oblique``, ``back``, ``track``), size
            [pixels] and frame rate [1/s].
        contact_forces: Draw MuJoCo's contact forces in the video (the robot's weight is 0.3 m).
        settle: Time the final configuration is held after the last step [s].
        grasp_tolerance: Largest grasp-frame distance to a rung axis for a grasp to attach [m].
        grasp_speed: Largest grasp-frame speed relative to the rung for a grasp to attach [m/s].
        grasp_torquescale: How firmly a grasp weld holds the hand's orientation (1 as its position,
            0 not at all).
        foot_tolerance: Largest sole-frame distance to its planned placement for a foot contact [m].
        touchdown: A placed foot must touch the terrain, a reaching hand attach, within this time
            after its step ends [s].
        ramp: Duration of the load ramps at contact changes [s] (unloading ends with the step).
        climb_tolerance: Allowed shortfall of the base rise against the climbed height [m].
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
        print_report: Print the report.

    Raises:
        LibraryError: The plan (file) is for another robot model or another terrain, or corrupt.
        ConfigError: Not a plan, an empty plan, malformed trajectories or options.
    """
    import time

    from natmo.envs.flat import FlatWalkEnv
    from natmo.envs.ladder import LadderClimbEnv

    from natmo.robot.balance import Equilibrium
    from natmo.robot.contacts import Stance, make_contact

    plan, robot, terr = _load(plan, robot, terrain)
    for name, value in (("time_scale", time_scale), ("ramp", ramp), ("touchdown", touchdown)):
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
            raise ConfigError(f"validate: {name} must be a number > 0, got {value!r}")
    from natmo import checks
    from natmo.world.plan import plan_problems

    checks.nonneg_float("validate: settle", settle)
    checks.positive_float("validate: mass_scale", mass_scale)
    checks.fraction("validate: mass_noise", mass_noise)
    checks.nonneg_int("validate: mass_seed", mass_seed)
    problems = plan_problems(plan, robot)
    if problems:
        more = f" (and {len(problems) - 1} more problems)" if len(problems) > 1 else ""
        raise ConfigError(f"validate: malformed plan: {problems[0]}{more}")
    cls = LadderClimbEnv if terr.kind == "ladder" else FlatWalkEnv
    env = cls(
        robot=robot,
        terrain=terr,
        reset_noise_scale=0.0,
        grasp_tolerance=grasp_tolerance,
        grasp_speed=grasp_speed,
        grasp_torquescale=grasp_torquescale,
        actuation="motor",
    )
    m, d = env.model, env.data
    if mass_scale != 1.0 or mass_noise != 0.0:
        _perturb_masses(m, robot.mj_model.nbody, float(mass_scale), float(mass_noise), int(mass_seed))
    wbc = WholeBodyController(robot, settings=settings, solver=solver)
    trajectories = [
        Trajectory(robot, np.asarray(s.times) * time_scale, s.path, smoothing=smoothing) for s in plan.steps
    ]
    env.reset(seed=0, options={"q": trajectories[0].q0})
    writer, video_message = None, ""
    if video is not None:
        try:
            writer = _VideoWriter(
                env, Path(video), fps=fps, width=width, height=height, camera=camera, contact_forces=contact_forces
            )
        except RenderError as exc:
            video_message = str(exc)
    n_j = robot.n_joints
    peak = np.zeros(n_j)
    failures: list[str] = []
    reports: list[StepReport] = []
    fell = ""
    k_phys = 0
    base0 = float(d.xpos[env._base_body][2])
    dt = m.opt.timestep
    frictions = _geom_friction(m)
    weight = robot.mass * 9.81
    feet_names = {n for n in robot.contact_names if isinstance(robot.contact_spec(n), FootSpec)}
    bounds = {
        n: np.concatenate([s.force_limit, s.moment_limit])
        for n in robot.contact_names
        if isinstance(s := robot.contact_spec(n), GraspSpec)
    }
    grasp_hist: dict[str, deque] = {h: deque(maxlen=10) for h in bounds}
    over_reported: set[tuple[int, str]] = set()
    sole_box = {f: _sole_box(robot, f) for f in feet_names}

    last_grasp_world: dict[str, np.ndarray] = {}  # hand -> weld force on it, world axes [N] (for the video)
    held: dict[str, _Limb] = {}
    pending: dict[str, tuple[int, float, Any, Any]] = {}  # name -> (step, deadline [s], contact, target pose)

    def site_pose(name: str) -> pin.SE3:
        sid = env._sole_site[name]
        return pin.SE3(d.site_xmat[sid].reshape(3, 3).copy(), d.site_xpos[sid].copy())

    first = _physical_stance(plan.steps[0].stance(robot), terr)
    for c in first.contacts:
        if c.name in bounds and not env.set_grasp(c.name, True):
            continue  # reported as missing by the first step
        held[c.name] = _Limb(c, 1.0, 0.0, env.site_position(c.name)[:2], site_pose(c.name))
    q, v = env.state()
    wall0 = time.perf_counter()
    equilibria: dict[tuple, Any] = {}

    def frame_id(name: str) -> int:
        return robot.frame_id(robot.contact_spec(name).frame)

    def load_limb(name: str, contact, rep_index: int) -> None:
        limb = _Limb(contact, 0.0, float(d.time), env.site_position(name)[:2], site_pose(name))
        limb.rate = 1.0 / ramp
        held[name] = limb
        if reports[rep_index].contact_made is None:
            reports[rep_index].contact_made = True

    def not_made(k_step: int, name: str, why: str) -> None:
        rep_k = reports[k_step]
        rep_k.contact_made = False
        rep_k.message = f"planned contact not made: {name} {why}"
        failures.append(f"step {k_step}: {rep_k.message}")

    def check_pending() -> None:
        touching = env.foot_contacts()
        for name, (k_step, deadline, contact, _) in list(pending.items()):
            if name in feet_names:
                made = bool(touching.get(name))
            else:
                made = env.set_grasp(name, True)
            if made:
                del pending[name]
                load_limb(name, contact, k_step)
            elif d.time > deadline:
                del pending[name]
                why = (
                    f"placed but not touching within {touchdown} s"
                    if name in feet_names
                    else f"did not attach within {touchdown} s ({env.grasp_refusal.get(name, 'refused')})"
                )
                not_made(k_step, name, why)

    def run(
        traj: Trajectory, duration: float, rep: StepReport, *, moving: str | None, unload: str | None, target=None
    ) -> bool:
        nonlocal k_phys, fell, q, v
        sq, count = 0.0, 0
        n = int(math.ceil(duration / dt - 1e-9))
        ramp_eff = min(ramp, 0.5 * duration)
        t_unload = duration - ramp_eff
        f0, r0 = wbc.failures, wbc.relaxations
        moving_fid = [frame_id(moving)] if moving is not None and moving not in held else []
        for i in range(n):
            t = i * dt
            ref = traj(traj.t0 + t)
            if unload is not None and unload in held and t >= t_unload and held[unload].rate >= 0:
                held[unload].rate = -1.0 / ramp_eff
            for limb in held.values():
                if limb.rate:
                    limb.load = min(1.0, max(0.0, limb.load + limb.rate * dt))
                    if limb.load in (0.0, 1.0) and limb.rate > 0:
                        limb.rate = 0.0
            if moving_fid and moving in held:
                moving_fid = []
            c_ref, vc_ref, ac_ref, swing = wbc.reference(ref.q, ref.v, ref.a, moving_fid)
            for name, (_, deadline, _, target) in pending.items():
                pose = target.copy()
                if name in feet_names:  # press a placed foot gently down until it touches
                    pose.translation = pose.translation - [0.0, 0.0, min(0.02, 0.05 * (d.time - deadline + touchdown))]
                swing.append(SwingTarget(frame_id(name), pose, np.zeros(6), np.zeros(6)))
            try:
                res = wbc.compute(
                    q,
                    v,
                    ref.q,
                    ref.v,
                    ref.a,
                    [ContactLoad(limb.contact, limb.load, limb.pose) for limb in held.values()],
                    swing,
                    (c_ref, vc_ref, ac_ref),
                )
            except Exception as exc:  # a bad state must end the validation with a reason, not a crash
                fell = f"controller error during step {rep.index} at t = {d.time:.2f} s: {exc}"
                break
            if not res.ok and not rep.message:
                rep.message = f"{res.message} at t = {d.time:.2f} s"
            d.ctrl[:n_j] = res.tau
            if push is not None:
                on = push.time <= d.time < push.time + push.duration
                d.xfrc_applied[env._base_body, :3] = np.asarray(push.impulse, float) / push.duration if on else 0.0
            mujoco.mj_step(m, d)
            k_phys += 1
            env._n_physics += 1
            if writer is not None:
                writer.maybe(env, k_phys, last_grasp_world)
            if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
                fell = f"fell during step {rep.index} at t = {d.time:.2f} s: {env.fall_reason()}"
                break
            q, v = env.state()
            err = ref.q[7:] - q[7:]
            sq += float(err @ err)
            count += n_j
            rep.max_joint_error = max(rep.max_joint_error, float(np.max(np.abs(err))))
            rep.max_base_error = max(rep.max_base_error, float(np.linalg.norm(ref.q[:3] - q[:3])))
            rep.max_com_error = max(rep.max_com_error, float(np.linalg.norm(c_ref - wbc.data.com[0])))
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, d.xmat[env._base_body][8]))))
            rep.max_tilt_deg = max(rep.max_tilt_deg, tilt)
            tau = np.abs(d.actuator_force[:n_j])
            np.maximum(peak, tau, out=peak)
            ratio = tau / robot.torque_limit
            j = int(np.argmax(ratio))
            if ratio[j] > rep.peak_torque_ratio:
                rep.peak_torque_ratio, rep.peak_torque_joint = float(ratio[j]), robot.joint_names[j]
                rep.peak_torque = float(tau[j])
            if pending:
                check_pending()
            if moving_fid and moving in feet_names and i % 5 == 0 and env.foot_contacts().get(moving):
                # touchdown before the step's end: the foot is loaded once it is near its placement
                if np.linalg.norm(env.site_position(moving) - target.translation) <= foot_tolerance:
                    placed = _physical_stance(Stance([make_contact(robot, moving, target)]), terr).contacts[0]
                    load_limb(moving, placed, rep.index)
                    moving_fid = []
            if i % 2 == 0:
                last_grasp_world.clear()
                for h, w in _grasp_wrenches(env, wbc, robot, q).items():
                    sid = env._sole_site[h]
                    last_grasp_world[h] = d.site_xmat[sid].reshape(3, 3) @ w[:3]
                    grasp_hist[h].append(w)
                    mean = np.mean(grasp_hist[h], axis=0)
                    use = np.abs(mean) / bounds[h]
                    rep.grasp_margin = min(rep.grasp_margin, 1.0 - float(use.max()))
                    rep.max_grasp_force = max(rep.max_grasp_force, float(np.max(np.abs(w[:3]))))
                    if use.max() > 1.0 and (rep.index, h) not in over_reported:
                        over_reported.add((rep.index, h))
                        axis = int(np.argmax(use))
                        what = ("force", "moment")[axis // 3] + " " + "xyz"[axis % 3]
                        unit = "N" if axis < 3 else "N m"
                        failures.append(
                            f"step {rep.index}: {h}'s grasp carries {what} {abs(mean[axis]):.1f} {unit} > its bound "
                            f"{bounds[h][axis]:g} {unit} (20 ms mean, t = {d.time:.2f} s)"
                        )
            if i % 5 == 0:
                fr = _friction_ratio(env, frictions, 0.05 * weight)
                rep.friction_ratio = max(rep.friction_ratio, fr)
                rep.friction_margin = 1.0 - rep.friction_ratio
                for f, (cop, fn) in _sole_cops(env).items():
                    limb = held.get(f)
                    if limb is not None and limb.load >= 1.0 and limb.rate == 0.0 and fn > 0.05 * weight:
                        rep.cop_margin = min(rep.cop_margin, _box_margin(sole_box[f], cop))
                for f, limb in held.items():
                    if f in feet_names:
                        slip = float(np.linalg.norm(env.site_position(f)[:2] - limb.anchor))
                        if slip > rep.foot_slip:
                            rep.foot_slip, rep.slip_foot = slip, f
                reason = env.fall_reason()
                if reason:
                    fell = f"fell during step {rep.index} at t = {d.time:.2f} s: {reason}"
                    break
        rep.rms_joint_error = math.sqrt(sq / max(count, 1))
        rep.qp_failures = rep.feedforward_failures = wbc.failures - f0
        rep.qp_relaxed = wbc.relaxations - r0
        if rep.qp_failures:
            failures.append(f"step {rep.index}: {rep.qp_failures} control steps without a QP solution ({rep.message})")
        return not fell

    for idx, (step, traj) in enumerate(zip(plan.steps, trajectories, strict=True)):
        ch = step.change
        rep = StepReport(idx, f"{ch.kind} {ch.name}" + (f" ({ch.target})" if ch.target else ""), traj.duration)
        reports.append(rep)
        stance = _physical_stance(step.stance(robot), terr)
        missing = []
        for c in stance.contacts:
            if c.name in held:
                held[c.name].contact = c
            elif c.name not in pending:
                if c.name in bounds and env.set_grasp(c.name, True):
                    load_limb(c.name, c, idx)
                else:
                    missing.append(c.name)
        for name in [n for n in held if n not in stance]:  # held but not in the plan's stance: released
            _release(env, held, name, bounds)
        if missing:
            rep.message = f"stance contact(s) not in place at the start: {', '.join(missing)}"
            failures.append(f"step {idx}: {rep.message}")
        key = tuple(sorted(stance.names))
        eq_res = _equilibrium(Equilibrium, robot, stance, step.path[0], equilibria, key)
        if eq_res is not None and not eq_res.feasible:
            msg = (
                f"the stance {list(stance.names)} cannot hold the robot: {eq_res.limiting} (margin {eq_res.margin:.3f})"
            )
            rep.message = rep.message or msg
            failures.append(f"step {idx}: {msg}")
        moving = ch.name if ch.kind == "add" else None
        unload = ch.name if ch.kind == "remove" and ch.name in held else None
        target = None
        if ch.kind == "add":
            frame = robot.contact_spec(ch.name).frame
            target = ch.pose if ch.pose is not None else robot.frame_placement(step.path[-1], frame)
        if not run(traj, traj.duration, rep, moving=moving, unload=unload, target=target):
            failures.append(fell)
            break
        if ch.kind == "remove":
            _release(env, held, ch.name, bounds)
            continue
        contact = _physical_stance(Stance([make_contact(robot, ch.name, target)]), terr).contacts[0]
        if ch.name in held:
            held[ch.name].contact = contact
            rep.contact_made = True
            continue
        gap = float(np.linalg.norm(env.site_position(ch.name) - target.translation))
        if ch.name in feet_names:
            if gap > foot_tolerance:
                touching = ", touching" if env.foot_contacts().get(ch.name) else ", not touching"
                not_made(idx, ch.name, f"at {ch.target or 'its pose'} (its frame is {gap:.3f} m away{touching})")
            elif env.foot_contacts().get(ch.name):
                load_limb(ch.name, contact, idx)
            else:
                pending[ch.name] = (idx, float(d.time) + touchdown, contact, target)
        else:
            if gap > grasp_tolerance:
                not_made(
                    idx, ch.name, f"at {ch.target or 'its pose'} (its frame is {gap:.3f} m from the planned grasp)"
                )
            elif env.set_grasp(ch.name, True):
                load_limb(ch.name, contact, idx)
            else:
                pending[ch.name] = (idx, float(d.time) + touchdown, contact, target)
    if not fell and settle > 0:
        last = plan.steps[-1]
        rep = StepReport(len(plan.steps), "settle (hold the last posture)", settle)
        reports.append(rep)
        hold = Trajectory(robot, [0.0], [last.path[-1]])
        if not run(hold, settle, rep, moving=None, unload=None):
            failures.append(fell)
    wall = time.perf_counter() - wall0
    for name, (k_step, _, _, _) in pending.items():
        if not fell:
            not_made(k_step, name, f"placed but not in contact within {touchdown} s (the run ended)")
    rise = float(d.xpos[env._base_body][2]) - base0
    climb = _climb_required(robot, plan) if terr.kind == "ladder" else 0.0
    planned_rise = float(plan.steps[-1].path[-1][2] - plan.steps[0].path[0][2])
    if terr.kind == "ladder" and climb > 0 and rise < climb - climb_tolerance:
        failures.append(
            f"the base rose {rise:.3f} m, the plan climbs {climb:.3f} m (tolerance {climb_tolerance} m; "
            f"the plan's own base rises {planned_rise:.3f} m)"
        )
    video_path = writer.finish() if writer is not None else None
    if video is not None and video_path is None and not video_message:
        video_message = "no frames"
    report = ValidationReport(
        success=not failures,
        failures=failures,
        steps=reports,
        fell=fell,
        simulated_time=float(d.time),
        wall_time=wall,
        base_rise=rise,
        planned_base_rise=planned_rise,
        climb_required=climb,
        peak_torques={
            j: (float(p), float(lim)) for j, p, lim in zip(robot.joint_names, peak, robot.torque_limit, strict=True)
        },
        final_positions={c: env.site_position(c).tolist() for c in robot.contact_names},
        controller=f"whole-body QP ({solver}) at {1.0 / dt:.0f} Hz, torque actuators",
        video=video_path,
        video_message=video_message,
    )
    env.close()
    if print_report:
        print(report)
    return report


def _release(env, held: dict, name: str, bounds: dict) -> None:
    held.pop(name, None)
    if name in bounds:
        env.set_grasp(name, False)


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


def _sole_cops(env) -> dict[str, tuple[np.ndarray, float]]:
    """Foot -> (centre of pressure in the sole frame (x, y) [m], total normal force [N]) from MuJoCo's contacts."""
    d, m = env.data, env.model
    acc: dict[str, list] = {}
    f6 = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        g0, g1 = int(c.geom[0]), int(c.geom[1])
        k = (
            env._foot_of_geom[g0]
            if not env._robot_geom[g1]
            else env._foot_of_geom[g1]
            if not env._robot_geom[g0]
            else -1
        )
        if k < 0:
            continue
        mujoco.mj_contactForce(m, d, i, f6)
        if f6[0] <= 0:
            continue
        s = acc.setdefault(env.feet[k], [np.zeros(3), 0.0])
        s[0] += f6[0] * c.pos
        s[1] += f6[0]
    out = {}
    for foot, (moment, fn) in acc.items():
        sid = env._sole_site[foot]
        p = moment / fn
        local = d.site_xmat[sid].reshape(3, 3).T @ (p - d.site_xpos[sid])
        out[foot] = (local[:2], float(fn))
    return out


def _grasp_wrenches(env, wbc, robot, q) -> dict[str, np.ndarray]:
    """Hand -> wrench its weld exerts on it, at the grasp frame, in grasp-frame axes [N, N m].

    The weld's constraint forces are mapped to generalized forces (``J^T f``, MuJoCo), converted to
    Pinocchio's convention, and explained as one wrench at the grasp frame (exact: the weld acts on
    the hand's body only). Uses the controller's kinematics of the current step.
    """
    d, m = env.data, env.model
    out = {}
    if d.nefc == 0:
        return out
    is_eq = d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    for hand, wid in env._weld.items():
        if not d.eq_active[wid]:
            continue
        rows = is_eq & (d.efc_id[: d.nefc] == wid)
        if not rows.any():
            continue
        vec = np.where(rows, d.efc_force[: d.nefc], 0.0)
        gen = np.zeros(m.nv)
        mujoco.mj_mulJacTVec(m, d, gen, vec)
        tau = robot.tau_from_mujoco(q, gen[: robot.nv])
        fid = robot.frame_id(robot.contact_spec(hand).frame)
        jac = pin.computeFrameJacobian(robot.model, wbc.ref_data, q, fid, pin.ReferenceFrame.LOCAL)
        out[hand] = np.linalg.lstsq(jac.T, tau, rcond=None)[0]
    return out


def _physical_stance(stance, terrain):
    """The stance with every sole that stands on a rung supported along the rung's top line only.

    A sole on a round rung touches it along a line, not over its rectangle: the feed-forward's
    contact forces are put at the two ends of that line (the sole's width), so the centre of pressure
    of that foot stays on the rung.
    """
    from dataclasses import replace

    from natmo.robot.contacts import FootContact, Stance

    if terrain.ladder is None:
        return stance
    out, changed = [], False
    for c in stance.contacts:
        if isinstance(c, FootContact):
            for rung in terrain.ladder.rungs:
                local = c.pose.actInv(np.asarray(rung.center, float))  # rung axis point in the sole frame
                if abs(local[2] + rung.radius) < 0.01 and abs(local[0]) < 0.12:
                    half = float(np.max(np.abs(c.corners[:, 1])))
                    c = replace(
                        c, corners=np.array([[local[0], half], [local[0], -half]]), friction=RUNG_FRICTION * c.friction
                    )
                    changed = True
                    break
        out.append(c)
    return Stance(out) if changed else stance


def _geom_friction(model: mujoco.MjModel) -> np.ndarray:
    return model.geom_friction[:, 0].copy()


def _friction_ratio(env, friction: np.ndarray, min_force: float = 0.0) -> float:
    """Largest |f_t| / (mu f_n) over contacts between the robot and the terrain carrying > ``min_force`` [N]."""
    d, m = env.data, env.model
    worst = 0.0
    f6 = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        if env._robot_geom[c.geom[0]] == env._robot_geom[c.geom[1]]:
            continue
        mujoco.mj_contactForce(m, d, i, f6)
        fn = f6[0]
        if fn <= max(min_force, 1e-6):
            continue
        mu = c.friction[0] if c.friction[0] > 0 else max(friction[c.geom[0]], friction[c.geom[1]])
        worst = max(worst, float(math.hypot(f6[1], f6[2]) / (mu * fn)))
    return worst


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
