"""``natmo/Course-v0``: reach a terrain's goal region over its surfaces (stairs, stepping stones, a
ladder onto a landing, surfaces written by hand; default ``configs/terrain/stairs.yaml``).

Task specifics (the rest is in :mod:`natmo.envs.base`): the goal is the terrain's goal region (a
disc of radius ``goal.tolerance`` about ``goal.position``, on ``goal.surface`` where it names one);
progress is minus the distance from the feet's midpoint to the goal's centre [m]; the target
contact in the observation is the goal's centre; success is both soles on the goal's surface with
their midpoint inside the goal region.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
import pinocchio as pin

from natmo.envs.base import HumanoidEnv
from natmo.envs.flat import FlatWalkEnv
from natmo.envs.ladder import LadderClimbEnv
from natmo.envs.scene import geom_name

__all__ = ["CourseEnv", "env_class"]


def env_class(terrain) -> type[HumanoidEnv]:
    """The environment of a terrain's task: a climb to a ladder's rung, a walk on flat ground, or any
    other course (:class:`CourseEnv`)."""
    if terrain.ladder is not None and terrain.goal.surface == f"rung {terrain.climb_rungs - 1}":
        return LadderClimbEnv
    return FlatWalkEnv if terrain.kind == "flat" else CourseEnv


class CourseEnv(HumanoidEnv):
    """Any terrain to its goal region. Arguments as :class:`~natmo.envs.base.HumanoidEnv`.

    Args:
        terrain: A terrain config (default the shipped ``"stairs"``) or a ``Terrain``.
    """

    n_targets = 1

    def __init__(self, *, terrain: Any = "stairs", **kwargs):
        super().__init__(terrain=terrain, **kwargs)
        goal = self.terrain.goal
        self.goal = np.asarray(goal.position, dtype=float).copy()
        name = "floor" if goal.surface in (None, "ground") else geom_name(goal.surface)
        self.goal_geom = int(mujoco.mj_name2id(self.sim.model, mujoco.mjtObj.mjOBJ_GEOM, name))

    def _feet_mid(self) -> np.ndarray:
        return np.mean([self.site_position(f) for f in self.feet], axis=0)

    def _progress(self) -> float:
        return -float(np.linalg.norm(self._feet_mid() - self.goal))

    def _targets(self, base: pin.SE3) -> np.ndarray:
        return base.actInv(self.goal)[None, :]

    def _success(self) -> bool:
        contacts = self.foot_contacts()
        if not all(self.goal_geom in contacts[f] for f in self.feet):
            return False
        mid = self._feet_mid()
        return bool(np.linalg.norm(mid[:2] - self.goal[:2]) <= self.terrain.goal.tolerance)
