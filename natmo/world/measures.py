"""The measures of a motion's economy, each defined once: planned, executed and RL motions alike.

A measure is a number of a *timed motion*, a :class:`Motion`: time stamps, the Pinocchio
configurations at them, and where known the velocities, the joint torques and the grasp loads.
The same functions score

* a Plan as planned (:func:`plan_motions`: one Motion per step, velocities and accelerations by
  finite differences on the manifold, torques and grasp wrenches from natmo's contact inverse
  dynamics under the step's stance),
* a Plan as executed in MuJoCo (:class:`MotionRecorder` in :func:`natmo.envs.validate`: the
  simulated state and MuJoCo's applied actuator torques, one Motion per executed step),
* an RL episode (the same recorder in :class:`natmo.rl.metrics.EpisodeRecorder`).

The measures (:data:`MEASURES`), over a list of Motions (a Plan's steps; an episode is one):

``torque_integral``
    ``∫ τᵀτ dt`` [N² m² s], trapezoid rule on the Motion's own stamps, over the samples whose
    torque is known (a sample whose inverse dynamics has no solution is left out).
``ang_mom_peak``, ``ang_mom_mean``
    Peak and time mean of ``|L|`` [kg m²/s], ``L`` the angular momentum about the centre of mass
    (Pinocchio's centroidal momentum, :meth:`natmo.robot.Robot.angular_momentum`); the mean is
    ``∫|L| dt / T`` by the same trapezoid rule.
``joint_travel_arms``, ``joint_travel_legs``, ``joint_travel_torso``
    ``Σ_k Σ_j |q_j[k+1] - q_j[k]|`` [rad] over the group's joints (:data:`LIMB_GROUPS`).
``still_limb_travel``
    The same travel of the arms and legs other than the one whose contact the step changes
    (:attr:`Motion.moving`): the motion of the limbs that keep their place. NaN for a Motion with
    no contact change (an RL episode).
``base_tilt_max``
    Largest angle between the base's z axis and the world's z axis [deg].
``grasp_load_peak``
    Largest ``max_i |w_i| / bound_i`` of a grasp's wrench against its bounds (the robot YAML's
    grasp bounds, grasp frame) [-]; 0 without grasps, NaN where unknown.
``torque_per_metre``
    ``torque_integral / d`` [N² m s]: ``d`` the distance walked or climbed, the straight-line
    displacement of the base from the first sample of the first Motion to the last sample of the
    last one [m] (NaN under :data:`MIN_DISTANCE`).
``cost_of_transport``
    The positive mechanical work of the joints, ``Σ_j ∫ max(τ_j q̇_j, 0) dt`` [J] (trapezoid rule),
    over ``m g d`` [-] (NaN under :data:`MIN_DISTANCE` or where a torque is unknown).
``pace``
    ``d`` over the total duration [m/s].

Travel depends on the sampling of a noisy signal: executed motions are recorded at
:data:`EXECUTED_RATE` (the environments' control rate), not at the physics rate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.errors import ConfigurationError, InfeasibleError
from natmo.metrics import MEASURES, executed  # the measures' names: defined with the result rows' columns
from natmo.robot import ContactDynamics
from natmo.robot.config import GraspSpec
from natmo.robot.configuration import base_tilt

if TYPE_CHECKING:
    from natmo.robot import Robot
    from natmo.world.plan import Plan

__all__ = [
    "MEASURES",
    "LIMB_GROUPS",
    "EXECUTED_RATE",
    "MIN_DISTANCE",
    "executed",
    "Motion",
    "MotionRecorder",
    "measure",
    "plan_motions",
    "plan_measures",
    "path_derivatives",
    "trapezoid",
    "torque_integral",
    "angular_momentum",
    "ang_mom_stats",
    "joint_travel",
    "group_travel",
    "still_limb_travel",
    "base_tilt_deg",
    "grasp_load",
    "positive_work",
]

#: Limb -> the robot description's joint groups it sums (grippers and head are left out).
LIMB_GROUPS: dict[str, tuple[str, ...]] = {
    "arms": ("right_arm", "left_arm"),
    "legs": ("right_leg", "left_leg"),
    "torso": ("torso",),
}

#: Samples per second of an executed motion (MuJoCo at 500 Hz is recorded every 10th step: 50 Hz).
EXECUTED_RATE = 50.0
#: The shortest displacement [m] the per-distance measures divide by (NaN below: a motion in place).
MIN_DISTANCE = 0.05

_STILL_GROUPS = ("left_arm", "right_arm", "left_leg", "right_leg")
_TRAVEL_KEYS = tuple(f"joint_travel_{limb}" for limb in LIMB_GROUPS)


@dataclass(frozen=True)
class Motion:
    """A timed motion: what every measure is computed on.

    Attributes:
        times: Time stamps [s], shape ``(N,)``, non-decreasing.
        q: Configurations ``(N, nq)`` (Pinocchio: base position, quaternion ``xyzw``, joints).
        v: Velocities ``(N, nv)``, or None (then by finite differences of ``q``: :func:`path_derivatives`).
        tau: Joint torques ``(N, n_joints)`` [N m] (rows of NaN: unknown there), or None (unknown).
        moving: The contact whose change the motion makes (``"right_foot"``...), or None (none stated).
        grasp_load: Per sample ``max_i |w_i| / bound_i`` over the held grasps ``(N,)`` (0 without
            grasps), or None (unknown).
    """

    times: np.ndarray
    q: np.ndarray
    v: np.ndarray | None = None
    tau: np.ndarray | None = None
    moving: str | None = None
    grasp_load: np.ndarray | None = None

    def check(self, robot: Robot) -> None:
        """Refuse arrays of the wrong shape (:class:`~natmo.errors.ConfigurationError`)."""
        n = len(self.times)
        want = {"q": (n, robot.nq), "v": (n, robot.nv), "tau": (n, robot.n_joints), "grasp_load": (n,)}
        if np.ndim(self.times) != 1 or np.any(np.diff(self.times) < 0):
            raise ConfigurationError("motion: times must be a non-decreasing 1-D array")
        for name, shape in want.items():
            a = getattr(self, name)
            if a is not None and np.shape(a) != shape:
                raise ConfigurationError(f"motion: {name} must have shape {shape}, got {np.shape(a)}")


# ---------------------------------------------------------------------------------------- the measures
def trapezoid(y, times) -> float:
    """``∫ y dt`` by the trapezoid rule over the samples where ``y`` is finite (0 for fewer than 2)."""
    y, t = np.asarray(y, dtype=float), np.asarray(times, dtype=float)
    ok = np.isfinite(y)
    return float(np.trapezoid(y[ok], t[ok])) if ok.sum() >= 2 else 0.0


def torque_integral(times, tau) -> float:
    """``∫ τᵀτ dt`` [N² m² s] (trapezoid rule; samples with unknown torque left out)."""
    tau = np.asarray(tau, dtype=float)
    return trapezoid(np.einsum("ij,ij->i", tau, tau), times)


def angular_momentum(robot: Robot, q, v) -> np.ndarray:
    """``L`` about the centre of mass at each sample ``(N, 3)`` [kg m²/s] (Pinocchio's centroidal momentum)."""
    return np.array([robot.angular_momentum(qk, vk) for qk, vk in zip(q, v, strict=True)]).reshape(-1, 3)


def ang_mom_stats(times, L) -> tuple[float, float, float]:
    """(peak ``|L|``, ``∫|L| dt``, duration) of one motion; the mean is ``∫|L| dt / duration``."""
    norm = np.linalg.norm(np.asarray(L, dtype=float).reshape(-1, 3), axis=1)
    if norm.size == 0:
        return math.nan, 0.0, 0.0
    t = np.asarray(times, dtype=float)
    return float(norm.max()), trapezoid(norm, t), float(t[-1] - t[0])


def joint_travel(q, indices) -> float:
    """``Σ_k Σ_j |q_j[k+1] - q_j[k]|`` [rad] over the given joints (0-based among the actuated joints)."""
    idx = np.asarray(indices, dtype=int)
    q = np.asarray(q, dtype=float)
    if len(q) < 2 or idx.size == 0:
        return 0.0
    return float(np.abs(np.diff(q[:, 7 + idx], axis=0)).sum())


def _group_indices(robot: Robot, groups: Sequence[str]) -> np.ndarray:
    found = [robot.joint_indices(g) for g in groups if g in robot.config.joint_groups]
    return np.concatenate(found).astype(int) if found else np.zeros(0, dtype=int)


def group_travel(robot: Robot, q) -> dict[str, float]:
    """``joint_travel_arms``, ``joint_travel_legs``, ``joint_travel_torso`` [rad] of one motion."""
    return {f"joint_travel_{limb}": joint_travel(q, _group_indices(robot, g)) for limb, g in LIMB_GROUPS.items()}


def still_limb_travel(robot: Robot, q, moving: str | None) -> float:
    """Joint travel [rad] of the arms and legs other than ``moving``'s limb (NaN when ``moving`` is None)."""
    if moving is None:
        return math.nan
    own = moving.replace("_foot", "_leg").replace("_hand", "_arm")
    return joint_travel(q, _group_indices(robot, [g for g in _STILL_GROUPS if g != own]))


def base_tilt_deg(q) -> np.ndarray:
    """Angle between the base's z axis and the world's z axis at each sample [deg]."""
    q = np.asarray(q, dtype=float)
    return np.degrees([base_tilt(qk) for qk in q.reshape(-1, q.shape[-1])])


def grasp_load(robot: Robot, wrenches: dict[str, np.ndarray]) -> float:
    """``max_i |w_i| / bound_i`` over the grasps among ``wrenches`` (contact -> (f, m), grasp frame); 0 if none."""

    out = 0.0
    for name, w in wrenches.items():
        spec = robot.contact_spec(name)
        if isinstance(spec, GraspSpec):
            bound = np.concatenate([spec.force_limit, spec.moment_limit])
            out = max(out, float(np.max(np.abs(w) / bound)))
    return out


def positive_work(times, tau, v_joints) -> float:
    """``Σ_j ∫ max(τ_j q̇_j, 0) dt`` [J]: the joints' positive mechanical work (trapezoid rule; NaN
    where a torque is unknown)."""
    tau, vj = np.asarray(tau, dtype=float), np.asarray(v_joints, dtype=float)
    if len(tau) < 2:
        return 0.0
    power = np.maximum(tau * vj, 0.0).sum(axis=1)
    if not np.all(np.isfinite(power)):
        return math.nan
    return float(np.trapezoid(power, np.asarray(times, dtype=float)))


def _partial(robot: Robot, m: Motion) -> dict[str, float]:
    """One motion's sums and peaks (combined over motions by :func:`measure`)."""
    m.check(robot)
    v = m.v if m.v is not None else path_derivatives(robot, m.q, m.times)[0]
    peak, l_int, duration = ang_mom_stats(m.times, angular_momentum(robot, m.q, v))
    loads = np.asarray(m.grasp_load, dtype=float) if m.grasp_load is not None else np.full(1, math.nan)
    return {
        "_work": positive_work(m.times, m.tau, v[:, 6:]) if m.tau is not None else math.nan,
        **group_travel(robot, m.q),
        "torque_integral": torque_integral(m.times, m.tau) if m.tau is not None else math.nan,
        "ang_mom_peak": peak,
        "_L_integral": l_int,
        "_duration": duration,
        "still_limb_travel": still_limb_travel(robot, m.q, m.moving),
        "base_tilt_max": float(base_tilt_deg(m.q).max()) if len(m.q) else math.nan,
        "grasp_load_peak": float(np.max(loads)) if loads.size and np.all(np.isfinite(loads)) else math.nan,
    }


def measure(robot: Robot, motions: Motion | Sequence[Motion]) -> dict[str, float]:
    """Every measure of :data:`MEASURES` over one motion or a sequence of them (a Plan's steps).

    Integrals and travels add up over the motions, peaks take the largest, ``ang_mom_mean`` is the
    total ``∫|L| dt`` over the total duration. A measure unknown for any motion is NaN.
    """
    motions = [motions] if isinstance(motions, Motion) else list(motions)
    parts = [_partial(robot, m) for m in motions if len(m.times)]
    if not parts:
        return {k: math.nan for k in MEASURES}
    out = {k: float(sum(p[k] for p in parts)) for k in ("torque_integral", "still_limb_travel", *_TRAVEL_KEYS)}
    for k in ("ang_mom_peak", "base_tilt_max", "grasp_load_peak"):
        vals = [p[k] for p in parts]
        out[k] = max(vals) if all(np.isfinite(vals)) else math.nan
    duration = sum(p["_duration"] for p in parts)
    out["ang_mom_mean"] = (
        sum(p["_L_integral"] for p in parts) / duration if duration > 0 else float(out["ang_mom_peak"])
    )
    moved = [m for m in motions if len(m.times)]
    d = float(np.linalg.norm(np.asarray(moved[-1].q)[-1, :3] - np.asarray(moved[0].q)[0, :3]))
    far = d >= MIN_DISTANCE
    work = sum(p["_work"] for p in parts)
    out["torque_per_metre"] = out["torque_integral"] / d if far else math.nan
    out["cost_of_transport"] = work / (robot.mass * 9.81 * d) if far else math.nan
    out["pace"] = d / duration if duration > 0 else math.nan
    return {k: out[k] for k in MEASURES}


# ---------------------------------------------------------------------------------------- planned motions
def path_derivatives(robot: Robot, path, times, *, before=None, after=None) -> tuple[np.ndarray, np.ndarray]:
    """Velocities and accelerations (nv each per sample) of a time-stamped configuration path.

    Central differences on the manifold (``pin.difference``); zero at the path's ends, where the
    Plan's steps start and stop at rest, and beside a repeated configuration (a hold: at rest) --
    except at an end the motion passes without stopping (a step joined to the next,
    :func:`natmo.world.pacing.time_plan`): ``before`` / ``after`` are then ``(configurations, times)``
    of the samples beside that end in the step before or after (two give the acceleration there too;
    their times on this path's clock).
    """
    path, times = np.asarray(path), np.asarray(times)
    n = len(path)
    if before is not None or after is not None:
        lead = (np.zeros((0, path.shape[1])), np.zeros(0)) if before is None else before
        tail = (np.zeros((0, path.shape[1])), np.zeros(0)) if after is None else after
        m = len(lead[1])
        path = np.vstack([np.asarray(lead[0], float), path, np.asarray(tail[0], float)])
        times = np.concatenate([np.asarray(lead[1], float), times, np.asarray(tail[1], float)])
        v, a = path_derivatives(robot, path, times)
        return v[m : m + n], a[m : m + n]
    v = np.zeros((n, robot.nv))
    for k in range(1, n - 1):
        dt = times[k + 1] - times[k - 1]
        held = np.array_equal(path[k], path[k - 1]) or np.array_equal(path[k], path[k + 1])
        if dt > 0 and not held:
            v[k] = pin.difference(robot.model, path[k - 1], path[k + 1]) / dt
    a = np.zeros_like(v)
    for k in range(1, n - 1):
        dt = times[k + 1] - times[k - 1]
        if dt > 0:
            a[k] = (v[k + 1] - v[k - 1]) / dt
    return v, a


def _contact_id(dyn, robot: Robot, q, v, a) -> tuple[np.ndarray, float]:
    """Torques and grasp load of (q, v, a); the static ones where the motion has no admissible forces; NaN else."""
    z = np.zeros(robot.nv)
    for vk, ak in ((v, a), (z, z)):
        try:
            res = dyn.inverse_dynamics(q, vk, ak)
        except InfeasibleError:
            continue
        return res.tau, grasp_load(robot, res.wrenches)
    return np.full(robot.n_joints, math.nan), math.nan


def plan_motions(plan: Plan, robot: Robot, *, solver: str = "daqp") -> list[Motion]:
    """The Plan as planned: per step its path and stamps, finite-difference velocities, and torques and
    grasp loads from contact inverse dynamics (:class:`natmo.robot.ContactDynamics`) under the step's stance
    on the Plan's terrain (:func:`~natmo.world.terrain.with_friction`: a sole on a rung is held on the
    rung's line, as the planner and the controller hold it).

    Where a sample's motion has no admissible contact forces its static torques stand in; where
    neither has, the torque is NaN (left out of the integral).
    """

    out = []
    terrain = plan.terrain_object()
    steps = plan.steps
    for k, step in enumerate(steps):
        path, times = np.asarray(step.path, dtype=float), np.asarray(step.times, dtype=float)
        if len(path) < 2:
            continue
        before = after = None  # a boundary passed without stopping: the sample beside it in the next step
        if k > 0 and steps[k - 1].stats.end_speed > 0 and len(steps[k - 1].path) > 1:
            prev_q, prev_t = np.asarray(steps[k - 1].path, float), np.asarray(steps[k - 1].times, float)
            before = (prev_q[-3:-1], times[0] - (prev_t[-1] - prev_t[-3:-1]))
        if step.stats.end_speed > 0 and k + 1 < len(steps) and len(steps[k + 1].path) > 1:
            next_q, next_t = np.asarray(steps[k + 1].path, float), np.asarray(steps[k + 1].times, float)
            after = (next_q[1:3], times[-1] + (next_t[1:3] - next_t[0]))
        v, a = path_derivatives(robot, path, times, before=before, after=after)
        # the stance as the planner and the controller hold it: a sole on a rung on the rung's line
        dyn = ContactDynamics(robot, step.stance(robot, terrain), solver=solver)
        found = [_contact_id(dyn, robot, path[k], v[k], a[k]) for k in range(len(path))]
        tau = np.array([t for t, _ in found])
        out.append(Motion(times, path, v, tau, step.change.name, np.array([g for _, g in found])))
    return out


def plan_measures(plan: Plan, robot: Robot, *, solver: str = "daqp") -> dict[str, float]:
    """:func:`measure` of :func:`plan_motions`: the Plan's measures as planned."""
    return measure(robot, plan_motions(plan, robot, solver=solver))


# ---------------------------------------------------------------------------------------- executed motions
class MotionRecorder:
    """Collects an executed motion sample by sample and cuts it into :class:`Motion` segments.

    Each :meth:`cut` closes a segment (a Plan step, an episode); the next one starts at the last
    sample, so no interval between two samples is lost at a boundary.
    """

    def __init__(self):
        self.motions: list[Motion] = []
        self._rows: list[tuple] = []

    def append(self, t: float, q, v, tau, grasp_load: float | None = None) -> None:
        """Record one sample: time [s], configuration, velocity, joint torques [N m], grasp load (or None)."""
        load = math.nan if grasp_load is None else float(grasp_load)
        q, v, tau = (np.array(x, dtype=float) for x in (q, v, tau))
        self._rows.append((float(t), q, v, tau, load))

    def current(self, moving: str | None = None, *, grasp_known: bool = True) -> Motion | None:
        """The open segment as a Motion (None if it has no sample); ``moving``: its contact change;
        ``grasp_known=False``: no grasp load was recorded."""
        if not self._rows:
            return None
        t, q, v, tau, g = (np.array(col) for col in zip(*self._rows, strict=True))
        return Motion(t, q, v, tau, moving, g if grasp_known else None)

    def cut(self, moving: str | None = None, *, grasp_known: bool = True) -> Motion | None:
        """Close the open segment (:meth:`current`) into :attr:`motions`; the next starts at its last sample."""
        m = self.current(moving, grasp_known=grasp_known)
        self._rows = self._rows[-1:]
        if m is not None:
            self.motions.append(m)
        return m

    def reset(self) -> None:
        """Drop everything recorded."""
        self.motions, self._rows = [], []
