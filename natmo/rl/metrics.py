"""Motion-quality figures of RL episodes, in the columns of the planner benchmark's result rows.

The column list is :mod:`natmo.metrics`' and the measures are :mod:`natmo.world.measures`' (one
definition for planned, executed and RL motions); they are re-exported here. :class:`EpisodeRecorder`
collects an episode's timed motion from a running natmo environment.
"""

from __future__ import annotations

import numpy as np

from natmo.metrics import RESULT_COLUMNS, result_row
from natmo.world.measures import (
    LIMB_GROUPS,
    MEASURES,
    MotionRecorder,
    ang_mom_stats,
    executed,
    group_travel,
    joint_travel,
    measure,
    torque_integral,
)

__all__ = [
    "RESULT_COLUMNS",
    "MEASURES",
    "LIMB_GROUPS",
    "EpisodeRecorder",
    "joint_travel",
    "group_travel",
    "torque_integral",
    "ang_mom_stats",
    "measure",
    "result_row",
]


class EpisodeRecorder:
    """Samples the time, q, v and joint torques of a natmo environment after reset and after every step.

    Joint torques are MuJoCo's actuator forces at each sample (the PD's output clipped to the torque
    limits; actuators are in joint order): at reset, and at the end of each environment step.

    Args:
        env: A natmo :class:`~natmo.envs.base.HumanoidEnv` (the unwrapped environment).
    """

    def __init__(self, env):
        self.env = env
        self.robot = env.robot
        self.trace = MotionRecorder()

    def reset(self) -> None:
        """Start a new episode at the state the environment was just reset to."""
        self.trace.reset()
        self._sample()

    def step(self) -> None:
        """Record the state after an environment step (skipped when the state is not finite)."""
        self._sample()

    def _sample(self) -> None:
        q, v = self.env.state()
        if np.all(np.isfinite(q)) and np.all(np.isfinite(v)):
            tau = self.env.data.actuator_force[: self.robot.n_joints]
            self.trace.append(self.env.time, q, v, tau)

    def metrics(self) -> dict[str, float]:
        """The episode's measures (:func:`natmo.world.measures.measure`; no contact change is stated, so
        ``still_limb_travel`` is NaN, and no grasp load is recorded), under their names and again as
        ``<measure>_executed``: an episode's motion is its executed one."""
        motion = self.trace.current(None, grasp_known=False)
        out = measure(self.robot, [] if motion is None else [motion])
        return out | {executed(k): v for k, v in out.items()}
