"""``natmo/FlatWalk-v0``: walk on flat ground to a goal region (scene from ``configs/terrain/flat.yaml``).

Task specifics (the rest is in :mod:`natmo.envs.base`): the goal is the terrain's goal region (a
disc of radius ``goal.tolerance`` about ``goal.position``); progress is minus the base's
horizontal distance to the goal's centre [m]; the target contact in the observation is the goal's
centre; success is both soles on the floor with their midpoint inside the goal region.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from natmo.envs.base import HumanoidEnv
from natmo.errors import ConfigError

__all__ = ["FlatWalkEnv"]


class FlatWalkEnv(HumanoidEnv):
    """Flat-ground walking. Arguments as :class:`~natmo.envs.base.HumanoidEnv`.

    Args:
        terrain: Flat terrain config (default the shipped ``"flat"``) or a flat ``Terrain``.
    """

    n_targets = 1

    def __init__(self, *, terrain: Any = "flat", **kwargs):
        super().__init__(terrain=terrain, **kwargs)
        if self.terrain.kind != "flat":
            raise ConfigError(f"FlatWalkEnv needs a flat terrain, got a {self.terrain.kind!r} terrain")
        self.goal = np.asarray(self.terrain.goal.position, dtype=float).copy()

    def _progress(self) -> float:
        return -float(np.linalg.norm(self.base_pose().translation[:2] - self.goal[:2]))

    def _targets(self, base: pin.SE3) -> np.ndarray:
        return base.actInv(self.goal)[None, :]

    def _success(self) -> bool:
        contacts = self.foot_contacts()
        if not all(self.floor_geom in contacts[f] for f in self.feet):
            return False
        mid = np.mean([self.site_position(f)[:2] for f in self.feet], axis=0)
        return bool(np.linalg.norm(mid - self.goal[:2]) <= self.terrain.goal.tolerance)
