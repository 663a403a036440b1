"""Reference trajectories of Plan steps, and the earlier joint-space tracking controller.

:class:`Trajectory` (a Plan step's samples as a smooth ``q_ref(t), v_ref(t), a_ref(t)``) is what the
validator's whole-body controller (:mod:`natmo.envs.wbc`) tracks. :class:`TrackingController` is
the controller the validator used before it (kept for comparison; it corrects nothing on the
floating base, so base tilt and CoM drift grow until the robot falls):

The torque law, per joint ``j``, evaluated at the physics rate::

    tau_j = clip(tau_ff_j + kp_j (q_ref_j - q_j) + kd_j (v_ref_j - v_j), -tau_max_j, tau_max_j)

``tau_ff`` is the inverse dynamics of the reference motion ``(q_ref, v_ref, a_ref)`` under the
step's stance, with contact forces from :class:`natmo.robot.ContactDynamics` (the base rows
balanced by admissible foot/grasp forces; eq. 6 of the paper). ``kp``/``kd`` are the gains of
the scene's joint actuators (:class:`natmo.envs.scene.PDGains`). MuJoCo evaluates this law
itself: a position actuator produces ``kp (ctrl - q) - kd v`` clipped to its force range, so
``ctrl = q_ref + (tau_ff + kd v_ref) / kp`` gives exactly the law above, with the PD's damping
integrated implicitly (stable at the 2 ms physics step for every joint, the 0.01 kg m^2 fingers
included). The actuators' control range must be off (the feed-forward offsets the targets).

:class:`Trajectory` turns a Plan step's samples ``(times, path)`` into ``q_ref(t), v_ref(t),
a_ref(t)``: a C2 cubic spline (zero velocity at both ends) of the tangent displacements
``pin.difference(q_0, q_i)``, mapped back with ``pin.integrate``. A configuration repeated at the
start or the end of a step is a hold (:mod:`natmo.world.pacing`): the reference rests there.
Steps that one timing carries through their boundary without stopping (a step whose
``stats.end_speed`` is > 0 flows into the next) share one spline, clamped only at the ends of the
run of steps: :func:`step_trajectories` gives each step its :class:`StepWindow` of it, so that the
reference's velocity and acceleration are continuous across the boundary.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import mujoco
import numpy as np
import pinocchio as pin
from scipy.interpolate import CubicSpline

from natmo.errors import ConfigError, InfeasibleError
from natmo.robot.dynamics import ContactDynamics

if TYPE_CHECKING:
    from natmo.robot.contacts import Stance
    from natmo.robot.model import Robot

__all__ = ["Reference", "Trajectory", "StepWindow", "step_trajectories", "TrackingController"]


class Reference(NamedTuple):
    """A reference state: configuration, velocity and acceleration (Pinocchio convention)."""

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray


class Trajectory:
    """A smooth reference through a step's configuration samples.

    Args:
        robot: The robot.
        times: Sample times [s], shape ``(N,)``, strictly increasing from 0 (N >= 1).
        path: Configurations, shape ``(N, nq)``.
        smoothing: Standard deviation [s] of a Gaussian filter applied to the spline in time (0: the
            interpolating spline). A planner's path has corners (shortcuts meet at an angle), where an
            interpolating spline's acceleration spikes; the filter rounds them while keeping the timing
            and both end configurations (odd reflection at the ends keeps the end values and zero
            end velocities).

    Raises:
        ConfigError: Mismatched shapes, non-increasing times or non-finite entries.
    """

    def __init__(self, robot: Robot, times, path, *, smoothing: float = 0.0):
        times = np.asarray(times, dtype=float)
        path = np.asarray(path, dtype=float)
        if path.ndim != 2 or path.shape[1] != robot.nq or times.shape != (path.shape[0],) or len(times) < 1:
            raise ConfigError(
                f"trajectory: path must be (N, {robot.nq}) and times (N,), got {path.shape} and {times.shape}"
            )
        if not (np.all(np.isfinite(path)) and np.all(np.isfinite(times))):
            raise ConfigError("trajectory: non-finite entries in the path or the times")
        if len(times) > 1 and np.any(np.diff(times) <= 0):
            raise ConfigError("trajectory: times must be strictly increasing")
        self.robot = robot
        self.t0, self.t1 = float(times[0]), float(times[-1])
        self.q0 = robot.check_q(path[0])
        self._spline = None
        # a configuration repeated at the start or the end is a hold: at rest there, the spline between
        first, last = 0, len(path) - 1
        while first < last and np.array_equal(path[first], path[first + 1]):
            first += 1
        while last > first and np.array_equal(path[last], path[last - 1]):
            last -= 1
        self.q0 = robot.check_q(path[first])
        self.motion = (float(times[first]), float(times[last]))  # [s]: at rest outside
        if last > first:
            x = np.array([pin.difference(robot.model, self.q0, robot.check_q(q)) for q in path[first : last + 1]])
            t = times[first : last + 1]
            self._spline = CubicSpline(t, x, axis=0, bc_type="clamped")
            if smoothing > 0 and t[-1] - t[0] > 4 * smoothing:
                self._spline = _smoothed(self._spline, t[0], t[-1], smoothing)

    @property
    def duration(self) -> float:
        """Length of the trajectory [s]."""
        return self.t1 - self.t0

    def __call__(self, t: float) -> Reference:
        """The reference at time ``t`` [s] (held at the end points outside the motion: before
        ``t0``, after ``t1``, and over a hold -- a configuration repeated at either end)."""
        nv = self.robot.nv
        if self._spline is None:
            return Reference(self.q0.copy(), np.zeros(nv), np.zeros(nv))
        m0, m1 = self.motion
        if t <= m0 or t >= m1:
            x = self._spline(min(max(t, m0), m1))
            return Reference(pin.integrate(self.robot.model, self.q0, x), np.zeros(nv), np.zeros(nv))
        x = self._spline(t)
        return Reference(pin.integrate(self.robot.model, self.q0, x), self._spline(t, 1), self._spline(t, 2))


class StepWindow:
    """One step's part ``[start, start + duration]`` of a :class:`Trajectory` through consecutive steps,
    on the step's own clock (from 0), as a :class:`Trajectory` of the step alone is."""

    def __init__(self, traj: Trajectory, start: float, duration: float, q0: np.ndarray):
        self._traj, self._start = traj, float(start)
        self.robot = traj.robot
        self.t0, self.t1 = 0.0, float(duration)
        self.q0 = q0
        m0, m1 = traj.motion
        self.motion = (max(m0 - self._start, 0.0), min(m1 - self._start, self.t1))

    @property
    def duration(self) -> float:
        return self.t1 - self.t0

    def __call__(self, t: float) -> Reference:
        return self._traj(self._start + min(max(float(t), 0.0), self.t1))


def step_trajectories(robot: Robot, steps, *, time_scale: float = 1.0, smoothing=None) -> list:
    """The references of a Plan's steps: a :class:`Trajectory` per step, or a :class:`StepWindow` of one
    spline through a run of steps that flow into each other (``stats.end_speed > 0``).

    Args:
        robot: The robot.
        steps: The Plan's steps.
        time_scale: Their stamps multiplied by this.
        smoothing: ``smoothing(step)``: the time filter of a step alone (:class:`Trajectory`; None: 0).
            A run of joined steps is not filtered (its steps are time-optimal).
    """
    out: list = []
    k = 0
    while k < len(steps):
        run = [k]
        while run[-1] + 1 < len(steps) and float(getattr(steps[run[-1]].stats, "end_speed", 0.0) or 0.0) > 0:
            run.append(run[-1] + 1)
        if len(run) == 1:
            s = steps[k]
            sigma = 0.0 if smoothing is None else float(smoothing(s))
            out.append(Trajectory(robot, np.asarray(s.times, float) * time_scale, s.path, smoothing=sigma))
            k += 1
            continue
        times, path, starts, offset = [], [], [], 0.0
        for j in run:
            t = np.asarray(steps[j].times, float) * time_scale
            p = np.asarray(steps[j].path, float)
            first = 0 if j == run[0] else 1  # a step starts where the one before ends
            times.append(t[first:] + offset)
            path.append(p[first:])
            starts.append(offset)
            offset += float(t[-1])
        traj = Trajectory(robot, np.concatenate(times), np.vstack(path))
        for j, start in zip(run, starts, strict=True):
            t = np.asarray(steps[j].times, float) * time_scale
            out.append(StepWindow(traj, start, float(t[-1]), robot.check_q(np.asarray(steps[j].path[0], float))))
        k = run[-1] + 1
    return out


class TrackingController:
    """PD plus inverse-dynamics feed-forward, realized through the scene's position actuators.

    Args:
        robot: The robot.
        model: The scene (its first ``n_joints`` actuators are the joints' position actuators).
        solver: Contact-force QP solver for the feed-forward (see :class:`ContactDynamics`).
        feedforward: Use the inverse-dynamics feed-forward (False: plain PD, for comparison).

    Raises:
        ConfigError: The scene's actuators are not position actuators on the robot's joints.
    """

    def __init__(self, robot: Robot, model: mujoco.MjModel, *, solver: str = "daqp", feedforward: bool = True):
        n = robot.n_joints
        if model.nu < n or not np.allclose(model.actuator_biasprm[:n, 1], -model.actuator_gainprm[:n, 0]):
            raise ConfigError("TrackingController needs a scene with one position actuator per joint (robot_spec)")
        self.robot = robot
        self.kp = model.actuator_gainprm[:n, 0].copy()
        self.kd = -model.actuator_biasprm[:n, 2].copy()
        self.solver = solver
        self.feedforward = feedforward
        self._dynamics: dict[tuple, ContactDynamics] = {}
        self._last: tuple = (None, None)
        self.infeasible = 0  # feed-forward calls whose contact QP had no solution (then gravity only)

    def dynamics(self, stance: Stance) -> ContactDynamics:
        """The (cached) contact dynamics of a stance."""
        if stance is self._last[0]:
            return self._last[1]
        key = tuple((c.name, *np.round(c.pose.homogeneous.ravel(), 9)) for c in stance.contacts)
        dyn = self._dynamics.get(key)
        if dyn is None:
            dyn = self._dynamics[key] = ContactDynamics(self.robot, stance, solver=self.solver)
        self._last = (stance, dyn)
        return dyn

    def feedforward_torque(self, stance: Stance, ref: Reference) -> np.ndarray:
        """Joint torques [N m] of the reference motion under the stance.

        Falls back to the static torques (``v = a = 0``) when no admissible contact force realizes the
        reference acceleration, and to zero when not even those exist (counted in :attr:`infeasible`).
        """
        if not self.feedforward:
            return np.zeros(self.robot.n_joints)
        dyn = self.dynamics(stance)
        try:
            return dyn.inverse_dynamics(ref.q, ref.v, ref.a).tau
        except InfeasibleError:
            self.infeasible += 1
            z = np.zeros(self.robot.nv)
            try:
                return dyn.inverse_dynamics(ref.q, z, z).tau
            except InfeasibleError:
                return np.zeros(self.robot.n_joints)

    def controls(self, tau_ff: np.ndarray, ref: Reference) -> np.ndarray:
        """Position-actuator controls that produce the tracking law (see the module docstring)."""
        return ref.q[7:] + (tau_ff + self.kd * ref.v[6:]) / self.kp

    def torque(self, q: np.ndarray, v: np.ndarray, tau_ff: np.ndarray, ref: Reference) -> np.ndarray:
        """The tracking law's torque [N m] at state (q, v), clipped to the torque limits."""
        tau = tau_ff + self.kp * (ref.q[7:] - q[7:]) + self.kd * (ref.v[6:] - v[6:])
        return np.clip(tau, -self.robot.torque_limit, self.robot.torque_limit)


def _smoothed(spline: CubicSpline, t0: float, t1: float, sigma: float) -> CubicSpline:
    """The spline sampled at 200 Hz, Gaussian-filtered in time (odd reflection at both ends), re-splined."""
    from scipy.ndimage import gaussian_filter1d

    n = max(8, int(round((t1 - t0) * 200.0)) + 1)
    ts = np.linspace(t0, t1, n)
    x = spline(ts)
    pad = min(n - 1, int(np.ceil(4 * sigma * 200.0)))
    head = 2 * x[0] - x[1 : pad + 1][::-1]
    tail = 2 * x[-1] - x[-pad - 1 : -1][::-1]
    xf = gaussian_filter1d(np.vstack([head, x, tail]), sigma * 200.0, axis=0, mode="nearest")[pad : pad + n]
    xf[0], xf[-1] = x[0], x[-1]
    return CubicSpline(ts, xf, axis=0, bc_type="clamped")
