"""RL baseline: stable-baselines3 policies on natmo's environments (optional extra ``rl``).

* :func:`natmo.rl.training.train` / ``natmo rl train``: PPO or SAC on vectorized environments, with
  checkpoints, periodic evaluation, a model zip beside a versioned JSON sidecar, and a learning curve.
* :func:`natmo.rl.evaluation.evaluate` / ``natmo rl eval``: seeded episodes scored with the measures
  of :mod:`natmo.world.measures`, as result rows in :data:`RESULT_COLUMNS`.
* :mod:`natmo.rl.envs`: ``natmo/LadderReach-v0`` (one step of the climb), registered on import.

Importing this package needs only Gymnasium; stable-baselines3 and torch are imported when
training or evaluating (a :class:`~natmo.errors.ConfigError` says ``pip install natmo[rl]``
where they are missing).
"""

from __future__ import annotations

from natmo.metrics import RESULT_COLUMNS
from natmo.rl.envs import REACH_ENV_ID, register_rl_envs
from natmo.rl.evaluation import evaluate, load_model, read_eval
from natmo.rl.sb3 import ALGORITHMS, require_sb3
from natmo.rl.training import train

__all__ = [
    "RESULT_COLUMNS",
    "REACH_ENV_ID",
    "ALGORITHMS",
    "train",
    "evaluate",
    "load_model",
    "read_eval",
    "require_sb3",
]

register_rl_envs()
