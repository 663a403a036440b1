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
``stats.end_speed`` is > 0 flows into the next) meet at the velocity of the motion through the
boundary: :func:`step_trajectories` clamps each step's spline there to it instead of to rest.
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

__all__ = ["Reference", "Trajectory", "step_trajectories", "TrackingController"]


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

        end_velocities: ``(v_start, v_end)``: the velocities the spline starts and ends with, in its
            tangent coordinates (about the first configuration); None for either: at rest (a step
            that flows into the next, :func:`step_trajectories`). Not with ``smoothing``.

    Raises:
        ConfigError: Mismatched shapes, non-increasing times or non-finite entries.
    """

    def __init__(self, robot: Robot, times, path, *, smoothing: float = 0.0, end_velocities=(None, None)):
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
        self._moving = (False, False)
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
            v0, v1 = end_velocities
            v0 = np.zeros(robot.nv) if v0 is None or first > 0 else np.asarray(v0, float)  # a hold: at rest
            v1 = np.zeros(robot.nv) if v1 is None or last < len(path) - 1 else np.asarray(v1, float)
            self._spline = CubicSpline(t, x, axis=0, bc_type=((1, v0), (1, v1)))
            self._moving = (bool(np.any(v0)), bool(np.any(v1)))  # an end passed at speed, not at rest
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
        if t < m0 or t > m1 or (t == m0 and not self._moving[0]) or (t == m1 and not self._moving[1]):
            x = self._spline(min(max(t, m0), m1))
            return Reference(pin.integrate(self.robot.model, self.q0, x), np.zeros(nv), np.zeros(nv))
        x = self._spline(t)
        return Reference(pin.integrate(self.robot.model, self.q0, x), self._spline(t, 1), self._spline(t, 2))


def step_trajectories(robot: Robot, steps, *, time_scale: float = 1.0, smoothing=None) -> list[Trajectory]:
    """The references of a Plan's steps, one :class:`Trajectory` each; a step that flows into the next
    (``stats.end_speed > 0``) ends, and the next starts, with the velocity of the motion through their
    boundary instead of at rest.

    Each step's spline stays in the tangent coordinates about its own first configuration (one
    spline through a whole walk would be in coordinates about its start, metres and a turn away,
    where ``d/dt pin.difference(q_0, q)`` is no longer the base's velocity: measured, the tracking
    error then grew step after step, 0.0003 to 0.3 m of CoM error over a 40-step walk). The velocity at
    a boundary is the derivative there of a spline through both steps' samples in coordinates about
    the boundary's configuration, mapped into each step's coordinates (``pin.dDifference``).

    Args:
        robot: The robot.
        steps: The Plan's steps.
        time_scale: Their stamps multiplied by this.
        smoothing: ``smoothing(step)``: the time filter of a step that starts and ends at rest
            (:class:`Trajectory`; None: 0). A step joined to another is not filtered (its steps are
            time-optimal).
    """
    model = robot.model
    n = len(steps)
    joined = [float(getattr(steps[k].stats, "end_speed", 0.0) or 0.0) > 0 and k + 1 < n for k in range(n)]
    at_end: list = [None] * n  # the velocity through each step's end, in the tangent space at its last configuration
    for k in range(n):
        if joined[k]:
            at_end[k] = _boundary_velocity(robot, steps[k], steps[k + 1], time_scale)
    out = []
    for k, s in enumerate(steps):
        t = np.asarray(s.times, float) * time_scale
        if not (joined[k] or (k > 0 and joined[k - 1])):
            sigma = 0.0 if smoothing is None else float(smoothing(s))
            out.append(Trajectory(robot, t, s.path, smoothing=sigma))
            continue
        path = np.asarray(s.path, float)
        v0 = at_end[k - 1] if k > 0 and joined[k - 1] else None  # its first configuration is the boundary's
        v1 = None
        if joined[k]:
            v1 = pin.dDifference(model, path[0], path[-1], pin.ARG1) @ at_end[k]
        out.append(Trajectory(robot, t, path, end_velocities=(v0, v1)))
    return out


def _boundary_velocity(robot: Robot, a, b, time_scale: float) -> np.ndarray:
    """The velocity [tangent at the boundary] of the motion from step ``a`` into step ``b``: the derivative
    at the boundary of the spline through both steps' samples, in coordinates about the boundary."""
    ta, tb = np.asarray(a.times, float) * time_scale, np.asarray(b.times, float) * time_scale
    qa, qb = np.asarray(a.path, float), np.asarray(b.path, float)
    qj = qa[-1]
    times = np.concatenate([ta - ta[-1], tb[1:] - tb[0]])
    path = np.vstack([qa, qb[1:]])
    x = np.array([pin.difference(robot.model, qj, q) for q in path])
    keep = np.concatenate([[True], np.diff(times) > 0])
    return CubicSpline(times[keep], x[keep], axis=0, bc_type="not-a-knot")(0.0, 1)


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
