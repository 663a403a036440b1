"""Motion-quality figures and the result-row columns shared by the planner benchmark and the RL baseline.

Every function takes plain arrays, so that a Plan's trajectory, a MuJoCo validation rollout and an
RL episode are scored the same way:

* ``q``: configuration trajectory, shape ``(N, nq)``, Pinocchio convention (free-flyer first:
  position 3, quaternion ``xyzw`` 4, then the joints in :attr:`natmo.robot.Robot.joint_names`
  order);
* ``dt``: the time step between samples [s] (a number, or an array of ``N`` durations);
* ``tau``: joint torques, shape ``(N, n_joints)`` [N m];
* ``L``: angular momentum about the centre of mass, shape ``(N, 3)`` [kg m^2/s]
  (:meth:`natmo.robot.Robot.angular_momentum`, or :func:`angular_momentum_trajectory`).

A result row (one run of one method on one problem) is a dict with at least the keys of
:data:`RESULT_COLUMNS`; :func:`result_row` builds one and checks it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from natmo.errors import ConfigError, ConfigurationError

__all__ = [
    "RESULT_COLUMNS",
    "LIMB_GROUPS",
    "joint_travel",
    "limb_travel",
    "torque_integral",
    "angular_momentum_stats",
    "angular_momentum_trajectory",
    "motion_metrics",
    "result_row",
]

#: Columns of a result row, in table order. ``method``: e.g. ``"prior"``, ``"uniform"``, ``"rl-ppo"``;
#: ``success``: bool for one run, a rate in [0, 1] for an aggregate; ``time_s``: time to solution
#: [s] (RL: training wall time); ``samples``: samples drawn (RL: training environment steps);
#: ``joint_travel_*``: sum of |dq| over the group's joints [rad]; ``torque_integral``: sum of
#: tau^T tau dt [N^2 m^2 s]; ``ang_mom_peak``/``ang_mom_mean``: peak and time-mean |L_G|
#: [kg m^2/s]; ``budget``: the budget the run had, as text (e.g. ``"ppo 100000 steps, 410 s"``).
RESULT_COLUMNS: tuple[str, ...] = (
    "method",
    "success",
    "time_s",
    "samples",
    "joint_travel_arms",
    "joint_travel_legs",
    "joint_travel_torso",
    "torque_integral",
    "ang_mom_peak",
    "ang_mom_mean",
    "budget",
)

#: Limb -> the robot description's joint groups it sums (grippers and head are left out).
LIMB_GROUPS: dict[str, tuple[str, ...]] = {
    "arms": ("right_arm", "left_arm"),
    "legs": ("right_leg", "left_leg"),
    "torso": ("torso",),
}


def _array2(x, name: str, width: int | None = None) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(f"{name}: not a numeric array ({exc})") from None
    if a.ndim != 2 or (width is not None and a.shape[1] != width):
        want = f"(N, {width})" if width is not None else "(N, k)"
        raise ConfigurationError(f"{name}: expected shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ConfigurationError(f"{name}: non-finite entries")
    return a


def _durations(dt, n: int) -> np.ndarray:
    d = np.broadcast_to(np.asarray(dt, dtype=float), (n,)) if np.ndim(dt) == 0 else np.asarray(dt, dtype=float)
    if d.shape != (n,) or not np.all(np.isfinite(d)) or np.any(d < 0):
        raise ConfigurationError(f"dt: expected a number >= 0 or {n} durations >= 0, got shape {np.shape(dt)}")
    return d


def joint_travel(q, indices: Sequence[int] | np.ndarray) -> float:
    """Sum over the given joints of the path length ``sum_k |q_j[k+1] - q_j[k]|`` [rad].

    Args:
        q: Configuration trajectory ``(N, nq)`` (Pinocchio; joints from column 7).
        indices: Joint indices (0-based among the actuated joints, as
            :meth:`natmo.robot.Robot.joint_indices` returns them).
    """
    q = _array2(q, "q")
    idx = np.asarray(indices, dtype=int)
    if q.shape[0] < 2 or idx.size == 0:
        return 0.0
    if idx.min() < 0 or 7 + idx.max() >= q.shape[1]:
        raise ConfigurationError(f"joint indices {idx.tolist()} out of range for q of width {q.shape[1]}")
    return float(np.abs(np.diff(q[:, 7 + idx], axis=0)).sum())


def limb_travel(q, robot) -> dict[str, float]:
    """``{"joint_travel_arms": ..., "joint_travel_legs": ..., "joint_travel_torso": ...}`` [rad].

    Args:
        q: Configuration trajectory ``(N, robot.nq)``.
        robot: A :class:`natmo.robot.Robot` (its joint groups name the limbs, see :data:`LIMB_GROUPS`).
    """
    q = _array2(q, "q", robot.nq)
    out = {}
    for limb, groups in LIMB_GROUPS.items():
        idx = np.concatenate([robot.joint_indices(g) for g in groups if g in robot.config.joint_groups] or [[]])
        out[f"joint_travel_{limb}"] = joint_travel(q, idx.astype(int))
    return out


def torque_integral(tau, dt) -> float:
    """``sum_k tau_k^T tau_k dt_k`` [N^2 m^2 s] (rectangle rule over the samples).

    Args:
        tau: Joint torques ``(N, n_joints)`` [N m].
        dt: Sample duration [s]: a number or ``N`` durations.
    """
    tau = _array2(tau, "tau")
    return float(np.sum(np.sum(tau**2, axis=1) * _durations(dt, tau.shape[0])))


def angular_momentum_stats(L, dt=1.0) -> tuple[float, float]:
    """(peak, time-mean) of ``|L_G|`` [kg m^2/s]; (0, 0) for an empty trajectory.

    Args:
        L: Angular momentum about the CoM ``(N, 3)`` [kg m^2/s].
        dt: Sample duration [s] (weights of the mean): a number or ``N`` durations.
    """
    L = _array2(L, "L", 3)
    if L.shape[0] == 0:
        return 0.0, 0.0
    norm = np.linalg.norm(L, axis=1)
    w = _durations(dt, L.shape[0])
    mean = float(np.sum(norm * w) / np.sum(w)) if np.sum(w) > 0 else float(norm.mean())
    return float(norm.max()), mean


def angular_momentum_trajectory(robot, q, v) -> np.ndarray:
    """``L_G`` at each sample, shape ``(N, 3)`` [kg m^2/s] (:meth:`natmo.robot.Robot.angular_momentum`).

    Args:
        robot: A :class:`natmo.robot.Robot`.
        q: Configurations ``(N, nq)``; v: velocities ``(N, nv)`` (Pinocchio convention).
    """
    q = _array2(q, "q", robot.nq)
    v = _array2(v, "v", robot.nv)
    if q.shape[0] != v.shape[0]:
        raise ConfigurationError(f"q has {q.shape[0]} samples, v has {v.shape[0]}")
    return np.array([robot.angular_momentum(qk, vk) for qk, vk in zip(q, v, strict=True)]).reshape(-1, 3)


def motion_metrics(q, *, dt, tau, L, robot) -> dict[str, float]:
    """All motion-quality figures of one trajectory, under their :data:`RESULT_COLUMNS` names.

    Args:
        q: Configuration trajectory ``(N, nq)`` (Pinocchio).
        dt: Sample duration [s] (number or ``N`` durations), used by the torque integral and the mean of ``|L|``.
        tau: Joint torques ``(N, n_joints)`` [N m].
        L: Angular momentum about the CoM ``(N, 3)`` [kg m^2/s].
        robot: The :class:`natmo.robot.Robot` (joint groups).

    Returns:
        ``joint_travel_arms``, ``joint_travel_legs``, ``joint_travel_torso`` [rad],
        ``torque_integral`` [N^2 m^2 s], ``ang_mom_peak``, ``ang_mom_mean`` [kg m^2/s].
    """
    out = limb_travel(q, robot)
    out["torque_integral"] = torque_integral(_array2(tau, "tau", robot.n_joints), dt)
    out["ang_mom_peak"], out["ang_mom_mean"] = angular_momentum_stats(L, dt)
    return out


def result_row(*, method: str, success: Any, time_s: float, samples: Any, budget: str, **metrics: Any) -> dict:
    """A result row with every :data:`RESULT_COLUMNS` key first (metrics not given are NaN), extras after.

    Raises:
        ConfigError: ``method`` empty or not a string.
    """
    if not isinstance(method, str) or not method:
        raise ConfigError(f"result row: method must be a non-empty string, got {method!r}")
    row: dict[str, Any] = {"method": method, "success": success, "time_s": time_s, "samples": samples}
    for key in RESULT_COLUMNS[4:-1]:
        row[key] = metrics.pop(key, float("nan"))
    row["budget"] = budget
    row.update(metrics)
    return row
