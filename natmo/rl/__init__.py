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

ALGORITHMS = ("ppo", "sac")

register_rl_envs()


def require_sb3():
    """Import and return ``stable_baselines3``, or raise ConfigError naming the extra to install."""
    from natmo.errors import ConfigError

    try:
        import stable_baselines3
    except ImportError as exc:
        raise ConfigError(
            f"the RL baseline needs stable-baselines3 and torch ({exc}): pip install torch==2.13.0 'natmo[rl]'"
        ) from None
    return stable_baselines3


def __getattr__(name: str):
    if name == "train":
        from natmo.rl.training import train

        return train
    if name in ("evaluate", "load_model", "read_eval"):
        import natmo.rl.evaluation as ev

        return getattr(ev, name)
    raise AttributeError(f"module 'natmo.rl' has no attribute {name!r}")
