"""stable-baselines3, the RL baseline's optional dependency: the algorithms natmo trains and the
import that names the extra to install where it is missing (re-exported by :mod:`natmo.rl`)."""

from __future__ import annotations

from natmo.errors import ConfigError

__all__ = ["ALGORITHMS", "require_sb3"]

ALGORITHMS = ("ppo", "sac")


def require_sb3():
    """Import and return ``stable_baselines3``, or raise ConfigError naming the extra to install."""
    try:
        import stable_baselines3
    except ImportError as exc:
        raise ConfigError(
            f"the RL baseline needs stable-baselines3 and torch ({exc}): pip install torch==2.13.0 'natmo[rl]'"
        ) from None
    return stable_baselines3
