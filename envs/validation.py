"""Validation of a planner Plan in physics: ``natmo.envs.validate(plan)`` and ``natmo validate PLAN_FILE``.

The Plan is executed in the environment's MuJoCo scene, built from the Plan's own terrain
(identical geometry to what the planner used). Nothing is replayed kinematically: the robot starts
at the first configuration at rest and every physics step (2 ms) is ``mj_step`` driven by the
tracking controller's torques (:mod:`natmo.envs.control`: PD plus inverse-dynamics feed-forward
with the step's stance contact forces). Contacts switch as the Plan says, at the end of each step:

* ``add`` of a hand closes it: the grasp weld switches on only if the grasp frame is within
  ``grasp_tolerance`` of a rung's axis; else the planned contact is *not made*;
* ``add`` of a foot is checked: the sole frame must be within ``foot_tolerance`` of the planned
  placement at the end of the step, and the sole must touch the terrain within ``touchdown``
  seconds (a swing foot ends a few millimetres above the ground within tracking error; the next
  step's feed-forward loads it);
* ``remove`` of a hand opens it (the weld switches off); a foot is simply lifted by the motion.

After the last step the final configuration is held for ``settle`` seconds. The Plan *succeeds*
when every step completes without a fall (the environment's criteria), every planned contact is
made, and on a ladder the base really rises by the climbed rungs' height (the planned feet's mean
height gain, within ``climb_tolerance``).

Reported per step: tracking error (largest and RMS joint error [rad], largest base position error
[m]), foot slip (largest horizontal drift of a stance sole [m]), peak torque as a fraction of its
limit, the largest contact force's tangential-to-normal ratio over the friction coefficient
(``<= 1`` inside the friction cone), the largest grasp force, and feed-forward QP failures.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
import pinocchio as pin
from natmo.envs.control import TrackingController, Trajectory
from natmo.envs.render import OffscreenRenderer, RenderError
from natmo.envs.scene import PDGains

from natmo.errors import ConfigError, LibraryError
from natmo.robot.config import FootSpec

if TYPE_CHECKING:
    from natmo.planner.plan import Plan
    from natmo.planner.terrain import Terrain

    from natmo.robot.model import Robot

__all__ = ["validate", "ValidationReport", "StepReport"]


@dataclass
class StepReport:
    """What happened during one Plan step.

    Attributes:
        index: Step number (0-based).
        change: ``"add right_hand (rung 2)"``...
        duration: Planned duration [s].
        max_joint_error: Largest |q_ref - q| over joints and time [rad].
        rms_joint_error: RMS joint error over joints and time [rad].
        max_base_error: Largest base position error [m].
        foot_slip: Largest horizontal drift of a sole in the stance from where the step began [m]
            (``slip_foot`` names the sole).
        peak_torque_ratio: Largest |tau| / tau_max [-], and ``peak_torque_joint`` its joint.
        friction_ratio: Largest |f_t| / (mu f_n) over the robot's contacts with the terrain [-].
        max_grasp_force: Largest grasp (weld) force component [N].
        feedforward_failures: Feed-forward calls whose contact QP had no solution.
        contact_made: Whether the step's contact change was realized (None for a foot removal).
        message: Why the step failed, or "".
    """

    index: int
    change: str
    duration: float
    max_joint_error: float = 0.0
    rms_joint_error: float = 0.0
    max_base_error: float = 0.0
    foot_slip: float = 0.0
    slip_foot: str = ""
    peak_torque_ratio: float = 0.0
    peak_torque_joint: str = ""
    friction_ratio: float = 0.0
    max_grasp_force: float = 0.0
    feedforward_failures: int = 0
    contact_made: bool | None = None
    message: str = ""


@dataclass
class ValidationReport:
    """The outcome of :func:`validate`.

    Attributes:
        success: Every step completed, no fall, every planned contact made, the climb achieved.
        failures: Why not (empty on success).
        steps: Per-step reports.
        fell: The fall reason, or "".
        simulated_time: Simulated seconds [s].
        base_rise: Base height gain from the first to the last state [m].
        climb_required: Planned feet height gain (ladder; 0 on flat ground) [m].
        peak_torques: Joint -> (peak |tau| [N m], limit [N m]).
        final_positions: Contact name -> world position of its frame at the end [m].
        video: Path of the written video, or None; ``video_message`` says why not.
    """

    success: bool
    failures: list[str]
    steps: list[StepReport]
    fell: str = ""
    simulated_time: float = 0.0
    base_rise: float = 0.0
    climb_required: float = 0.0
    peak_torques: dict[str, tuple[float, float]] = field(default_factory=dict)
    final_positions: dict[str, list[float]] = field(default_factory=dict)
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

    def to_dict(self) -> dict[str, Any]:
        """A JSON-friendly summary."""
        from dataclasses import asdict

        d = asdict(self)
        d["video"] = None if self.video is None else str(self.video)
        return d

    def __str__(self) -> str:
        head = "SUCCESS" if self.success else "FAILED"
        lines = [f"validation: {head} ({len(self.steps)} steps, {self.simulated_time:.2f} s simulated)"]
        lines += [f"  failure: {f}" for f in self.failures]
        lines.append(
            "  step  change                          joint err max/rms [rad]  base err [m]  slip [m]"
            "  peak tau/limit        friction  grasp [N]  contact"
        )
        for s in self.steps:
            made = {None: "-", True: "made", False: "NOT MADE"}[s.contact_made]
            lines.append(
                f"  {s.index:4d}  {s.change[:30]:30s}  {s.max_joint_error:8.4f} / {s.rms_joint_error:7.4f}"
                f"       {s.max_base_error:9.4f}  {s.foot_slip:8.4f}"
                f"  {s.peak_torque_ratio:5.2f} {s.peak_torque_joint:14s}"
                f"  {s.friction_ratio:8.2f}  {s.max_grasp_force:9.1f}  {made}"
            )
        lines.append(f"  base rise {self.base_rise:+.3f} m (climb required {self.climb_required:.3f} m)")
        worst = sorted(self.peak_torques.items(), key=lambda kv: -kv[1][0] / kv[1][1])[:3]
        lines.append("  peak torques: " + ", ".join(f"{j} {p:.1f}/{lim:.0f} N m" for j, (p, lim) in worst))
        lines.append(f"  video: {self.video}" if self.video else f"  video: none ({self.video_message or 'not asked'})")
        return "\n".join(lines)


def _load(plan, robot: Robot | None, terrain: Terrain | None) -> tuple[Plan, Robot, Terrain]:
    from natmo.planner.plan import Plan

    from natmo.robot.model import Robot as RobotCls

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

    def __init__(self, env, path: Path, *, fps: int, width: int, height: int, camera: str):
        import imageio.v2 as imageio

        self.path, self.fps, self.frames = path, fps, 0
        self.renderer = OffscreenRenderer(env.model, width=width, height=height, camera=camera)
        self.every = max(1, int(round(1.0 / (fps * env.model.opt.timestep))))
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, self.tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
        os.close(fd)
        if path.suffix.lower() == ".gif":
            self.writer = imageio.get_writer(self.tmp, mode="I", duration=1.0 / fps, loop=0)
        else:
            self.writer = imageio.get_writer(self.tmp, fps=fps, macro_block_size=8)

    def maybe(self, env, k: int) -> None:
        if k % self.every == 0:
            self.writer.append_data(self.renderer.render(env.data))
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
    settle: float = 0.5,
    grasp_tolerance: float = 0.03,
    grasp_torquescale: float = 1.0,
    foot_tolerance: float = 0.03,
    climb_tolerance: float = 0.05,
    touchdown: float = 0.5,
    gains: PDGains | None = None,
    solver: str = "daqp",
    feedforward: bool = True,
    time_scale: float = 1.0,
    print_report: bool = True,
) -> ValidationReport:
    """Execute a Plan in MuJoCo physics with the tracking controller and report how it went.

    Args:
        plan: A :class:`~natmo.planner.plan.Plan` or the path of a plan file.
        robot: The robot (default: the shipped ``hrp2``); the plan must have been made for it.
        terrain: If given, the plan must have been made on it (same fingerprint); the scene always
            comes from the plan's own terrain description.
        video: Write an ``.mp4`` or ``.gif`` of the run here (skipped with a message where no GL
            backend renders).
        camera, width, height, fps: Video camera (``side``, ``oblique``, ``back``, ``track``), size
            [pixels] and frame rate [1/s].
        settle: Time the final configuration is held after the last step [s].
        grasp_tolerance: Largest grasp-frame distance to a rung axis for a grasp to attach [m].
        grasp_torquescale: How firmly a grasp weld holds the hand's orientation (1 as its position,
            0 not at all).
        foot_tolerance: Largest sole-frame distance to its planned placement for a foot contact [m].
        touchdown: A foot placed at the end of a step (within ``foot_tolerance``) must touch the
            terrain within this time [s] (the next step's feed-forward loads it).
        climb_tolerance: Allowed shortfall of the base rise against the climbed height [m].
        gains: Joint PD gains of the tracking controller (default :class:`~natmo.envs.scene.PDGains`:
            torque limit at 0.1 rad error, critically damped).
        solver: QP solver of the feed-forward's contact forces.
        feedforward: Use the inverse-dynamics feed-forward (False: PD only).
        time_scale: Execute every step this many times slower than planned (> 0; 1 = as planned),
            to tell a plan whose timing is too fast from one whose stances do not hold.
        print_report: Print the report.

    Raises:
        LibraryError: The plan (file) is for another robot model or another terrain, or corrupt.
        ConfigError: Not a plan, an empty plan, or malformed trajectories.
    """
    plan, robot, terr = _load(plan, robot, terrain)
    from natmo.envs.flat import FlatWalkEnv
    from natmo.envs.ladder import LadderClimbEnv

    cls = LadderClimbEnv if terr.kind == "ladder" else FlatWalkEnv
    env = cls(
        robot=robot,
        terrain=terr,
        reset_noise_scale=0.0,
        grasp_tolerance=grasp_tolerance,
        grasp_torquescale=grasp_torquescale,
        gains=gains,
    )
    m, d = env.model, env.data
    m.actuator_ctrllimited[:] = 0  # controls carry the feed-forward offset
    ctrl = TrackingController(robot, m, solver=solver, feedforward=feedforward)
    if not (isinstance(time_scale, int | float) and math.isfinite(time_scale) and time_scale > 0):
        raise ConfigError(f"validate: time_scale must be a number > 0, got {time_scale!r}")
    trajectories = [Trajectory(robot, np.asarray(s.times) * time_scale, s.path) for s in plan.steps]
    env.reset(seed=0, options={"q": trajectories[0].q0})
    writer, video_message = None, ""
    if video is not None:
        try:
            writer = _VideoWriter(env, Path(video), fps=fps, width=width, height=height, camera=camera)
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

    pending: dict[str, tuple[int, float]] = {}  # placed feet awaiting touchdown: (step, deadline [s])

    def _not_touched(step_rep: StepReport, foot: str) -> None:
        step_rep.contact_made = False
        step_rep.message = f"planned contact not made: {foot} placed but not touching within {touchdown} s"
        failures.append(f"step {step_rep.index}: {step_rep.message}")

    def run(traj: Trajectory, stance, duration: float, rep: StepReport) -> bool:
        nonlocal k_phys, fell
        feet = [c.name for c in stance.contacts if isinstance(robot.contact_spec(c.name), FootSpec)]
        start = {f: env.site_position(f)[:2] for f in feet}
        sq, count = 0.0, 0
        ff_before = ctrl.infeasible
        n = int(math.ceil(duration / dt - 1e-9))
        for i in range(n):
            ref = traj(traj.t0 + i * dt)
            tau_ff = ctrl.feedforward_torque(stance, ref)
            d.ctrl[:n_j] = ctrl.controls(tau_ff, ref)
            mujoco.mj_step(m, d)
            k_phys += 1
            env._n_physics += 1
            if writer is not None:
                writer.maybe(env, k_phys)
            q, v = env.state()
            err = ref.q[7:] - q[7:]
            sq += float(err @ err)
            count += n_j
            rep.max_joint_error = max(rep.max_joint_error, float(np.max(np.abs(err))))
            rep.max_base_error = max(rep.max_base_error, float(np.linalg.norm(ref.q[:3] - q[:3])))
            tau = np.abs(d.actuator_force[:n_j])
            np.maximum(peak, tau, out=peak)
            ratio = tau / robot.torque_limit
            j = int(np.argmax(ratio))
            if ratio[j] > rep.peak_torque_ratio:
                rep.peak_torque_ratio, rep.peak_torque_joint = float(ratio[j]), robot.joint_names[j]
            if pending:
                touching = env.foot_contacts()
                for f, (k_step, deadline) in list(pending.items()):
                    if touching.get(f):
                        del pending[f]
                        start[f] = env.site_position(f)[:2]  # slip counts from touchdown
                    elif d.time > deadline:
                        del pending[f]
                        _not_touched(reports[k_step], f)
            if i % 5 == 0:
                rep.friction_ratio = max(rep.friction_ratio, _friction_ratio(env, frictions))
                rep.max_grasp_force = max(rep.max_grasp_force, _grasp_force(env))
                for f in feet:
                    slip = float(np.linalg.norm(env.site_position(f)[:2] - start[f]))
                    if slip > rep.foot_slip:
                        rep.foot_slip, rep.slip_foot = slip, f
                reason = env.fall_reason()
                if reason:
                    fell = f"fell during step {rep.index} at t = {d.time:.2f} s: {reason}"
                    break
        rep.rms_joint_error = math.sqrt(sq / max(count, 1))
        rep.feedforward_failures = ctrl.infeasible - ff_before
        return not fell

    for idx, (step, traj) in enumerate(zip(plan.steps, trajectories, strict=True)):
        ch = step.change
        rep = StepReport(idx, f"{ch.kind} {ch.name}" + (f" ({ch.target})" if ch.target else ""), traj.duration)
        reports.append(rep)
        stance = _physical_stance(step.stance(robot), terr)
        missing = _missing_contacts(env, stance, foot_tolerance, started=k_phys > 0, pending=pending)
        if missing:
            rep.message = f"stance contact(s) not in place at the start: {', '.join(missing)}"
            failures.append(f"step {idx}: {rep.message}")
        if not run(traj, stance, traj.duration, rep):
            failures.append(fell)
            break
        rep.contact_made = _apply_change(env, ch, foot_tolerance)
        if rep.contact_made and ch.name not in env.grasped() and not env.foot_contacts().get(ch.name):
            pending[ch.name] = (idx, float(d.time) + touchdown)  # placed; must touch down soon
        if rep.contact_made is False:
            where = ch.target or "its pose"
            gap = ""
            if ch.pose is not None:
                gap = f" (its frame is {np.linalg.norm(env.site_position(ch.name) - ch.pose.translation):.3f} m away"
                gap += ", touching)" if env.foot_contacts().get(ch.name) else ", not touching)"
            rep.message = f"planned contact not made: {ch.kind} {ch.name} at {where}{gap}"
            failures.append(f"step {idx}: {rep.message}")
    if not fell and settle > 0:
        last = plan.steps[-1]
        contacts = dict(last.contacts)
        if last.change.kind == "add":
            contacts[last.change.name] = last.change.pose
        else:
            contacts.pop(last.change.name, None)
        if contacts:
            from natmo.robot.contacts import Stance, make_contact

            stance = _physical_stance(Stance(make_contact(robot, n, p) for n, p in contacts.items()), terr)
            hold = Trajectory(robot, [0.0], [plan.steps[-1].path[-1]])
            rep = StepReport(len(plan.steps), "settle (hold the last posture)", settle)
            reports.append(rep)
            if not run(hold, stance, settle, rep):
                failures.append(fell)
    touching = env.foot_contacts()
    for f, (k_step, _) in pending.items():
        if not touching.get(f) and not fell:
            _not_touched(reports[k_step], f)
    rise = float(d.xpos[env._base_body][2]) - base0
    climb = _climb_required(robot, plan) if terr.kind == "ladder" else 0.0
    if terr.kind == "ladder" and climb > 0 and rise < climb - climb_tolerance:
        failures.append(f"the base rose {rise:.3f} m, the plan climbs {climb:.3f} m (tolerance {climb_tolerance} m)")
    video_path = writer.finish() if writer is not None else None
    if video is not None and video_path is None and not video_message:
        video_message = "no frames"
    report = ValidationReport(
        success=not failures,
        failures=failures,
        steps=reports,
        fell=fell,
        simulated_time=float(d.time),
        base_rise=rise,
        climb_required=climb,
        peak_torques={
            j: (float(p), float(lim)) for j, p, lim in zip(robot.joint_names, peak, robot.torque_limit, strict=True)
        },
        final_positions={c: env.site_position(c).tolist() for c in robot.contact_names},
        video=video_path,
        video_message=video_message,
    )
    env.close()
    if print_report:
        print(report)
    return report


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
                    c = replace(c, corners=np.array([[local[0], half], [local[0], -half]]))
                    changed = True
                    break
        out.append(c)
    return Stance(out) if changed else stance


def _geom_friction(model: mujoco.MjModel) -> np.ndarray:
    return model.geom_friction[:, 0].copy()


def _friction_ratio(env, friction: np.ndarray) -> float:
    """Largest |f_t| / (mu f_n) over contacts between the robot and the terrain now."""
    d, m = env.data, env.model
    worst = 0.0
    f6 = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        if env._robot_geom[c.geom[0]] == env._robot_geom[c.geom[1]]:
            continue
        mujoco.mj_contactForce(m, d, i, f6)
        fn = f6[0]
        if fn <= 1e-6:
            continue
        mu = c.friction[0] if c.friction[0] > 0 else max(friction[c.geom[0]], friction[c.geom[1]])
        worst = max(worst, float(math.hypot(f6[1], f6[2]) / (mu * fn)))
    return worst


def _grasp_force(env) -> float:
    """Largest force component carried by an active grasp weld [N]."""
    d = env.data
    if not d.eq_active.any() or d.nefc == 0:
        return 0.0
    rows = (d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & np.isin(
        d.efc_id[: d.nefc], list(env._weld.values())
    )
    idx = np.flatnonzero(rows)
    if len(idx) == 0:
        return 0.0
    forces = d.efc_force[idx].reshape(-1, 6)[:, :3]  # a weld: 3 translational then 3 rotational rows
    return float(np.max(np.abs(forces)))


def _missing_contacts(env, stance, foot_tolerance: float, *, started: bool, pending: dict) -> list[str]:
    """Contacts of the stance that the simulation does not realize now.

    Before the first physics step (``started`` False) soles resting exactly on the terrain have no
    MuJoCo contact yet, so only their placement is checked.
    """
    missing = []
    touching = env.foot_contacts()
    grasped = env.grasped()
    for c in stance.contacts:
        if c.name in grasped:
            if not grasped[c.name]:
                if not env.set_grasp(c.name, True):
                    missing.append(f"{c.name} (no rung within {env.grasp_tolerance} m)")
        else:
            far = np.linalg.norm(env.site_position(c.name) - c.pose.translation) > foot_tolerance
            if far or (started and c.name not in pending and not touching.get(c.name)):
                missing.append(c.name)
    return missing


def _apply_change(env, change, foot_tolerance: float) -> bool | None:
    """Realize a plan's contact change in the simulation; whether a planned contact was made."""
    grasped = env.grasped()
    if change.name in grasped:
        if change.kind == "remove":
            env.set_grasp(change.name, False)
            return None
        attached = env.set_grasp(change.name, True)
        if attached and change.pose is not None:
            near = np.linalg.norm(env.site_position(change.name) - change.pose.translation) <= env.grasp_tolerance
            attached = bool(near)
            if not near:
                env.set_grasp(change.name, False)
        return attached
    if change.kind == "remove":
        return None
    if change.pose is None:
        return bool(env.foot_contacts().get(change.name))
    return bool(np.linalg.norm(env.site_position(change.name) - change.pose.translation) <= foot_tolerance)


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
