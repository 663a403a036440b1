"""``natmo/LadderClimb-v0``: climb an uneven ladder (scene from ``configs/terrain/ladder.yaml``).

The ladder's per-rung height offsets are drawn at every ``reset``: ``reset(seed=s)`` gives the
same rungs as the planner's ``load_terrain(config, seed=s)`` (the same fingerprint), a reset
without a seed draws them from the environment's ``np_random``, and ``options={"offsets": [...]}``
sets them explicitly. A planner ``Terrain`` value passed as ``terrain`` is used as it is.

Task specifics (the rest is in :mod:`natmo.envs.base`): progress is the base height [m]; the next
target contacts are the ``n_target_rungs`` lowest rungs whose axis is above the highest sole
(padded with the top rung); success is both soles on rung ``climb_rungs`` (1-based, from the
terrain's goal) with the robot not fallen.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from natmo.envs.base import HumanoidEnv
from natmo.errors import ConfigError
from natmo.world.terrain import Terrain, load_terrain

__all__ = ["LadderClimbEnv"]


class LadderClimbEnv(HumanoidEnv):
    """Ladder climbing. Arguments as :class:`~natmo.envs.base.HumanoidEnv`, plus:

    Args:
        terrain: Ladder terrain config (default the shipped ``"ladder"``) or a ladder ``Terrain``.
        n_target_rungs: How many upcoming rungs the observation carries.
    """

    _option_keys = frozenset({"q", "v", "offsets", "plan", "phase"})

    def __init__(self, *, terrain: Any = "ladder", n_target_rungs: int = 3, **kwargs):
        if not isinstance(n_target_rungs, int) or n_target_rungs < 1:
            raise ConfigError(f"n_target_rungs must be an integer >= 1, got {n_target_rungs!r}")
        self.n_targets = n_target_rungs
        super().__init__(terrain=terrain, **kwargs)
        self.record_constructor_arguments({**self.constructor_arguments, "n_target_rungs": n_target_rungs})
        if self.terrain.kind != "ladder":
            raise ConfigError(f"LadderClimbEnv needs a ladder terrain, got a {self.terrain.kind!r} terrain")

    def _initial_terrain(self, terrain):
        self._fixed = isinstance(terrain, Terrain)
        if self._fixed:
            self._source = terrain.source
            return terrain
        self._source = terrain
        return load_terrain(terrain, seed=0)

    def _reset_terrain(self, seed: int | None, options: dict) -> None:
        lad = self.terrain.ladder
        uneven = float(self.terrain.source.get("ladder", {}).get("uneven", 0.0))
        terrain = self.terrain
        if "terrain" in options:  # a reference Plan's ladder: the same rungs, at the Plan's heights
            terrain = self.check_plan_terrain(options["terrain"])
            if len(terrain.ladder.rungs) != len(self.rung_geoms):
                raise ConfigError(
                    f"reset: the plan's ladder has {len(terrain.ladder.rungs)} rungs, this scene {len(self.rung_geoms)}"
                )
        elif "offsets" in options:
            try:
                terrain = load_terrain(self._source, offsets=options["offsets"])
            except ConfigError as exc:
                raise ConfigError(f"reset options['offsets']: {exc}") from None
        elif not self._fixed:
            offsets = self.np_random.uniform(-uneven, uneven, len(lad.rungs)) if uneven > 0 else None
            if seed is not None:  # the same draw as the planner's load_terrain(config, seed=seed)
                terrain = load_terrain(self._source, seed=seed)
            else:
                terrain = load_terrain(self._source, offsets=offsets)
        self.terrain = terrain  # the simulator moves the rung geoms to the terrain's rungs

    def _progress(self) -> float:
        return self.base_height()

    def _targets(self, base: pin.SE3) -> np.ndarray:
        rungs = self.terrain.ladder.rungs
        top = max(self.site_position(f)[2] for f in self.feet)
        above = [r for r in rungs if r.center[2] - r.radius > top + 0.02]
        if not above:
            above = [rungs[-1]]
        chosen = (above + [above[-1]] * self.n_targets)[: self.n_targets]
        return np.array([base.actInv(np.asarray(r.center, float)) for r in chosen])

    def goal_rung(self) -> int:
        """0-based index of the rung both feet must stand on."""
        return self.terrain.climb_rungs - 1

    def _success(self) -> bool:
        gid = int(self.rung_geoms[self.goal_rung()])
        contacts = self.foot_contacts()
        return all(gid in contacts[f] for f in self.feet)
