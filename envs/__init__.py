"""MuJoCo Gymnasium environments (ladder climbing, flat-ground walking, any course) and the validation of Plans.

Importing this package registers (cheaply: no MuJoCo model is built until ``gymnasium.make``):

* ``natmo/LadderClimb-v0`` (:class:`natmo.envs.ladder.LadderClimbEnv`, 1000 steps = 20 s),
* ``natmo/FlatWalk-v0`` (:class:`natmo.envs.flat.FlatWalkEnv`, 1000 steps = 20 s),
* ``natmo/Course-v0`` (:class:`natmo.envs.course.CourseEnv`, any terrain to its goal region:
  stairs, stepping stones, a ladder onto a landing, surfaces written by hand; 2000 steps = 40 s),

and the same without the namespace, so that ``gymnasium.make("natmo.envs:LadderClimb-v0")``
works without importing natmo first. ``import natmo`` imports this module, so
``gymnasium.make("natmo/LadderClimb-v0")`` works after it.

The physics under both is :class:`natmo.envs.simulator.Simulator` (``env.sim``: the scene, MuJoCo's
model and data, actuation, grasp welds, contact queries), usable on its own.

``natmo.envs.validate(plan, ...)`` executes a planner Plan in physics (see :mod:`natmo.envs.validation`)
and scores the run with the environment's reward; the rewards (ratchet progress, imitation) are in
:mod:`natmo.envs.rewards`, reference-state initialization from Plans in :mod:`natmo.envs.reference`.
"""

from __future__ import annotations

import gymnasium

__all__ = [
    "LadderClimbEnv",
    "FlatWalkEnv",
    "CourseEnv",
    "HumanoidEnv",
    "Simulator",
    "SimulatorConfig",
    "validate",
    "ValidateOptions",
    "ValidationReport",
    "register_envs",
]

ENV_IDS = {
    "LadderClimb-v0": ("natmo.envs.ladder:LadderClimbEnv", 1000),
    "FlatWalk-v0": ("natmo.envs.flat:FlatWalkEnv", 1000),
    "Course-v0": ("natmo.envs.course:CourseEnv", 2000),
}


def register_envs() -> None:
    """Register natmo's environments with Gymnasium (idempotent)."""
    for name, (entry, steps) in ENV_IDS.items():
        for env_id in (f"natmo/{name}", name):
            if env_id not in gymnasium.registry:
                gymnasium.register(id=env_id, entry_point=entry, max_episode_steps=steps)


register_envs()

_LAZY = {
    "LadderClimbEnv": "natmo.envs.ladder",
    "FlatWalkEnv": "natmo.envs.flat",
    "CourseEnv": "natmo.envs.course",
    "HumanoidEnv": "natmo.envs.base",
    "Simulator": "natmo.envs.simulator",
    "SimulatorConfig": "natmo.envs.config",
    "validate": "natmo.envs.validation",
    "ValidateOptions": "natmo.envs.validation",
    "ValidationReport": "natmo.envs.validation",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'natmo.envs' has no attribute {name!r}")
