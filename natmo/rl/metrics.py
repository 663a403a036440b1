"""Motion-quality figures of RL episodes, in the columns of the planner benchmark's result rows.

The column list and the array functions live in :mod:`natmo.metrics` (shared with the benchmark
runner, which need not install the ``rl`` extra); they are re-exported here. :class:`EpisodeRecorder`
collects what they need from a running natmo environment.
"""

from __future__ import annotations

import numpy as np

from natmo.metrics import (
    LIMB_GROUPS,
    RESULT_COLUMNS,
    angular_momentum_stats,
    joint_travel,
    limb_travel,
    motion_metrics,
    result_row,
    torque_integral,
)

__all__ = [
    "RESULT_COLUMNS",
    "LIMB_GROUPS",
    "EpisodeRecorder",
    "joint_travel",
    "limb_travel",
    "torque_integral",
    "angular_momentum_stats",
    "motion_metrics",
    "result_row",
]


class EpisodeRecorder:
    """Samples q, joint torques and L_G of a natmo environment after reset and after every step.

    Joint torques are MuJoCo's actuator forces at the end of each environment step (the PD's
    output clipped to the torque limits; actuators are in joint order), held over the step's
    ``dt`` for the torque integral.

    Args:
        env: A natmo :class:`~natmo.envs.base.HumanoidEnv` (the unwrapped environment).
    """

    def __init__(self, env):
        self.env = env
        self.robot = env.robot
        self.q: list[np.ndarray] = []
        self.tau: list[np.ndarray] = []
        self.L: list[np.ndarray] = []

    def reset(self) -> None:
        """Start a new episode at the state the environment was just reset to."""
        q, _ = self.env.state()
        self.q, self.tau, self.L = [q], [], []

    def step(self) -> None:
        """Record the state after an environment step (skipped when the state is not finite)."""
        q, v = self.env.state()
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            return
        self.q.append(q)
        self.tau.append(np.array(self.env.data.actuator_force[: self.robot.n_joints], dtype=float))
        self.L.append(np.asarray(self.robot.angular_momentum(q, v), dtype=float))

    def metrics(self) -> dict[str, float]:
        """:func:`natmo.metrics.motion_metrics` of the episode so far."""
        n = self.robot.n_joints
        tau = np.array(self.tau).reshape(-1, n)
        L = np.array(self.L).reshape(-1, 3)
        return motion_metrics(np.array(self.q), dt=self.env.dt, tau=tau, L=L, robot=self.robot)
