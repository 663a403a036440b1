"""One Plan validation's run (:class:`PlanRun`): the whole-body controller and the simulator in a
loop, one physics step at a time, the Plan executed step by step and measured into the reports.

The physics is the environment's simulator (``env.sim``, :class:`~natmo.envs.simulator.Simulator`);
the environment itself only scores the run with its reward (:class:`~natmo.envs.rewards.RewardScore`).
The contacts' state is a :class:`~natmo.envs.validation_contacts.ContactBook`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
import pinocchio as pin

from natmo.envs.config import SimulatorConfig
from natmo.envs.control import Trajectory, step_trajectories
from natmo.envs.course import env_class
from natmo.envs.rewards import RewardScore
from natmo.envs.validation_contacts import ContactBook
from natmo.envs.validation_types import StepReport, ValidateOptions, ValidationReport
from natmo.envs.validation_video import open_video
from natmo.envs.wbc import WholeBodyController
from natmo.errors import ConfigError
from natmo.robot.balance import Equilibrium
from natmo.robot.config import FootSpec
from natmo.world.measures import EXECUTED_RATE, MotionRecorder, measure, plan_measures

if TYPE_CHECKING:
    from natmo.robot.model import Robot
    from natmo.world.plan import Plan
    from natmo.world.terrain import Terrain

__all__ = ["PlanRun", "Phase", "make_env", "perturb_masses", "climb_required", "step_smoothing"]


def perturb_masses(model: mujoco.MjModel, n_robot_bodies: int, scale: float, noise: float, seed: int) -> None:
    """Scale the simulated robot links' masses and inertias (the controller keeps its model)."""
    if not (math.isfinite(scale) and scale > 0 and math.isfinite(noise) and 0 <= noise < 1):
        raise ConfigError(f"validate: mass_scale must be > 0 and mass_noise in [0, 1), got {scale!r}, {noise!r}")
    rng = np.random.default_rng(seed)
    factors = scale * (1.0 + rng.uniform(-noise, noise, n_robot_bodies))
    factors[0] = 1.0  # the world body
    model.body_mass[:n_robot_bodies] *= factors
    model.body_inertia[:n_robot_bodies] *= factors[:, None]


def make_env(robot: Robot, terr: Terrain, opts: ValidateOptions):
    """The task's environment with torque actuators, the simulated masses perturbed as asked."""
    env = env_class(terr)(
        robot=robot,
        terrain=terr,
        simulator=SimulatorConfig(
            reset_noise_scale=0.0,
            grasp_tolerance=opts.grasp_tolerance,
            grasp_speed=opts.grasp_speed,
            grasp_torquescale=opts.grasp_torquescale,
            actuation="motor",
        ),
    )
    if opts.mass_scale != 1.0 or opts.mass_noise != 0.0:
        scale, noise = float(opts.mass_scale), float(opts.mass_noise)
        perturb_masses(env.sim.model, robot.mj_model.nbody, scale, noise, int(opts.mass_seed))
    return env


@dataclass
class Phase:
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


class PlanRun:
    """One validation: the environment's simulator, the controller and the contacts' state
    (:attr:`contacts`, a :class:`~natmo.envs.validation_contacts.ContactBook`), advanced step by step."""

    def __init__(self, plan: Plan, robot: Robot, terr: Terrain, opts: ValidateOptions):
        self.plan, self.robot, self.terr, self.opts = plan, robot, terr, opts
        self.wbc = WholeBodyController(robot, settings=opts.settings, solver=opts.solver)
        self.trajectories = step_trajectories(
            robot, plan.steps, time_scale=opts.time_scale, smoothing=lambda s: step_smoothing(s, opts)
        )
        self.env = env = make_env(robot, terr, opts)  # last: nothing after it can fail but the reset
        env.reset(seed=0, options={"q": self.trajectories[0].q0})
        self.sim = sim = env.sim  # the physics; the environment scores the run
        self.score = RewardScore(env)  # the run, scored with the env's reward
        self.writer, self.video_message = open_video(sim, opts)
        self.peak = np.zeros(robot.n_joints)
        self.failures: list[str] = []
        self.reports: list[StepReport] = []
        self.fell = ""
        self.k_phys = 0
        self.base0 = sim.base_height()
        self.dt = sim.physics_dt
        self.trace = MotionRecorder()  # the executed motion, for the measures
        self.record_every = max(1, round(1.0 / (EXECUTED_RATE * self.dt)))
        self.weight = robot.mass * 9.81
        self.contacts = ContactBook(sim, robot, terr, opts, self.reports, self.failures)
        self.equilibria: dict[tuple, Any] = {}
        self.contacts.hold_initial(plan.steps[0].stance(robot, terr))
        self.q, self.v = sim.state()
        self.wall0 = time.perf_counter()

    def close(self) -> None:
        """Release the video (deleted if unfinished) and the environment."""
        if self.writer is not None:
            self.writer.abort()
            self.writer = None
        self.env.close()

    # ------------------------------------------------------------------ one Plan step
    def execute_step(self, idx: int, step, traj: Trajectory) -> bool:
        """Run one Plan step: enter its stance, execute its motion, realize its contact change.

        Returns:
            False when the robot fell (or the controller failed): the validation stops.
        """
        ch, contacts = step.change, self.contacts
        rep = StepReport(idx, f"{ch.kind} {ch.name}" + (f" ({ch.target})" if ch.target else ""), traj.duration)
        self.reports.append(rep)
        stance = step.stance(self.robot, self.terr)  # soles on rungs: line contacts (with_friction)
        contacts.enter_stance(idx, stance, rep)
        self._check_equilibrium(idx, stance, step.path[0], rep)
        target = None
        if ch.kind == "add":
            frame = self.robot.contact_spec(ch.name).frame
            target = ch.pose if ch.pose is not None else self.robot.frame_placement(step.path[-1], frame)
        unload = ch.name if ch.kind == "remove" and ch.name in contacts.held else None
        ok = self.drive(
            traj, traj.duration, rep, moving=ch.name if ch.kind == "add" else None, unload=unload, target=target
        )
        self.trace.cut(ch.name)
        if not ok:
            self.failures.append(self.fell)
            return False
        if ch.kind == "remove":
            contacts.release(ch.name)
        else:
            contacts.realize(idx, ch, target, rep)
        return True

    def _check_equilibrium(self, idx: int, stance, q, rep: StepReport) -> None:
        eq_res = equilibrium(self.robot, stance, q, self.equilibria, tuple(sorted(stance.names)))
        if eq_res is not None and not eq_res.feasible:
            msg = (
                f"the stance {list(stance.names)} cannot hold the robot: {eq_res.limiting} (margin {eq_res.margin:.3f})"
            )
            rep.message = rep.message or msg
            self.failures.append(f"step {idx}: {msg}")

    def settle(self, q) -> None:
        """Hold the final configuration for ``settle`` seconds."""
        rep = StepReport(len(self.plan.steps), "settle (hold the last posture)", self.opts.settle)
        self.reports.append(rep)
        if not self.drive(Trajectory(self.robot, [0.0], [q]), self.opts.settle, rep, moving=None, unload=None):
            self.failures.append(self.fell)

    # ------------------------------------------------------------------ the physics loop
    def drive(self, traj: Trajectory, duration: float, rep: StepReport, *, moving, unload, target=None) -> bool:
        """Track ``traj`` for ``duration`` seconds, the controller acting every physics step; False on a fall."""
        ramp, held = min(self.opts.ramp, 0.5 * duration), self.contacts.held
        ph = Phase(
            traj,
            rep,
            n=int(math.ceil(duration / self.dt - 1e-9)),
            ramp=ramp,
            t_unload=duration - ramp,
            moving=moving,
            unload=unload,
            target=target,
            moving_fid=[self.contacts.frame_id(moving)] if moving is not None and moving not in held else [],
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

    def _control_step(self, ph: Phase, i: int) -> bool:
        """One physics step: the controller's torques, the step, the measurements; False to stop."""
        sim, rep, contacts = self.sim, ph.rep, self.contacts
        ref = ph.traj(ph.traj.t0 + i * self.dt)
        contacts.update_loads(ph.unload, ph.t_unload, ph.ramp, i * self.dt, self.dt)
        if ph.moving_fid and ph.moving in contacts.held:
            ph.moving_fid = []
        c_ref, vc_ref, ac_ref, swing = self.wbc.reference(ref.q, ref.v, ref.a, ph.moving_fid)
        swing += contacts.pending_targets()
        loads = contacts.loads()
        try:
            res = self.wbc.compute(self.q, self.v, ref.q, ref.v, ref.a, loads, swing, (c_ref, vc_ref, ac_ref))
        except Exception as exc:  # a bad state must end the validation with a reason, not a crash
            self.fell = f"controller error during step {rep.index} at t = {sim.time:.2f} s: {exc}"
            return False
        if not res.ok and not rep.message:
            rep.message = f"{res.message} at t = {sim.time:.2f} s"
        sim.apply_torques(res.tau)
        push = self.opts.push
        if push is not None:
            on = push.time <= sim.time < push.time + push.duration
            sim.apply_base_force(np.asarray(push.impulse, float) / push.duration if on else 0.0)
        sim.step_physics()
        self.score.physics_step()
        self.k_phys += 1
        if self.writer is not None:
            self.writer.maybe(sim, self.k_phys, contacts.grasps.world)
        if sim.diverged():
            self.fell = f"fell during step {rep.index} at t = {sim.time:.2f} s: {sim.fall_reason()}"
            return False
        self.q, self.v = sim.state()
        self._track(ph, ref.q, c_ref)
        if self.k_phys % self.record_every == 0:
            self.trace.append(sim.time, self.q, self.v, sim.joint_torques(), contacts.grasps.load)
        if contacts.pending:
            contacts.check_pending()
        if ph.moving_fid and ph.moving in contacts.feet and i % 5 == 0 and sim.foot_contacts().get(ph.moving):
            self._early_touchdown(ph)
        if i % 2 == 0:
            contacts.grasps.measure(sim, self.q, rep, self.failures)
        return i % 5 != 0 or self._watch_contacts(rep)

    def _track(self, ph: Phase, q_ref: np.ndarray, c_ref: np.ndarray) -> None:
        """Tracking errors, tilt and peak torques of the state just reached."""
        rep, q = ph.rep, self.q
        err = q_ref[7:] - q[7:]
        ph.sq += float(err @ err)
        ph.count += self.robot.n_joints
        rep.max_joint_error = max(rep.max_joint_error, float(np.max(np.abs(err))))
        rep.max_base_error = max(rep.max_base_error, float(np.linalg.norm(q_ref[:3] - q[:3])))
        rep.max_com_error = max(rep.max_com_error, float(np.linalg.norm(c_ref - self.wbc.data.com[0])))
        rep.max_tilt_deg = max(rep.max_tilt_deg, math.degrees(self.sim.base_tilt()))
        tau = np.abs(self.sim.joint_torques())
        np.maximum(self.peak, tau, out=self.peak)
        ratio = tau / self.robot.torque_limit
        j = int(np.argmax(ratio))
        if ratio[j] > rep.peak_torque_ratio:
            rep.peak_torque_ratio, rep.peak_torque_joint = float(ratio[j]), self.robot.joint_names[j]
            rep.peak_torque = float(tau[j])

    def _early_touchdown(self, ph: Phase) -> None:
        """The swinging foot touched the terrain before the step's end: load it once near its placement."""
        if np.linalg.norm(self.sim.site_position(ph.moving) - ph.target.translation) <= self.opts.foot_tolerance:
            self.contacts.load_limb(ph.moving, self.contacts.placed(ph.moving, ph.target), ph.rep.index)
            ph.moving_fid = []

    def _watch_contacts(self, rep: StepReport) -> bool:
        """Friction, centre-of-pressure and slip of the contacts, and the fall criteria; False on a fall."""
        sim, light = self.sim, 0.05 * self.weight
        rep.friction_ratio = max(rep.friction_ratio, sim.friction_ratio(light))
        rep.friction_margin = 1.0 - rep.friction_ratio
        self.contacts.measure_soles(rep, light)
        reason = sim.fall_reason()
        if reason:
            self.fell = f"fell during step {rep.index} at t = {sim.time:.2f} s: {reason}"
            return False
        return True

    # ------------------------------------------------------------------ the outcome
    def report(self) -> ValidationReport:
        """The report; contacts still pending count as not made, a climb the Plan makes must have happened."""
        wall = time.perf_counter() - self.wall0
        sim, robot, plan, opts = self.sim, self.robot, self.plan, self.opts
        for name, (k_step, _, _, _) in self.contacts.pending.items():
            if not self.fell:
                self.contacts.not_made(
                    k_step, name, f"placed but not in contact within {opts.touchdown} s (the run ended)"
                )
        self.score.finish()
        rise = sim.base_height() - self.base0
        climb = climb_required(robot, plan)
        planned_rise = float(plan.steps[-1].path[-1][2] - plan.steps[0].path[0][2])
        if climb > opts.climb_tolerance and rise < climb - opts.climb_tolerance:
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
            simulated_time=sim.time,
            wall_time=wall,
            base_rise=rise,
            planned_base_rise=planned_rise,
            climb_required=climb,
            peak_torques={j: (float(p), float(lim)) for j, p, lim in limits},
            final_positions={c: sim.site_position(c).tolist() for c in robot.contact_names},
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


def step_smoothing(step, opts: ValidateOptions) -> float:
    """The reference's time filter for a step [s]: ``opts.smoothing`` unless the step is time-optimal."""
    return 0.0 if step.stats.timing == "toppra" else opts.smoothing


def equilibrium(robot, stance, q, cache: dict, key):
    """Static equilibrium of the stance at q (None when the LP itself fails)."""
    try:
        eq = cache.get(key)
        if eq is None or eq.stance is not stance:
            eq = cache[key] = Equilibrium(robot, stance)
        return eq.check(q)
    except Exception:  # a diagnosis, never a crash
        return None


def climb_required(robot: Robot, plan: Plan) -> float:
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
