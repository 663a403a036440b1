"""The environments' physics, observations and rewards do not drift when their code is reorganized.

``tests/data/env_rollouts.json`` holds zero-action rollouts (``gymnasium.make``, ``reset(seed=5)``,
200 steps) of both environments recorded before ``HumanoidEnv`` was split into the Gymnasium env
and its :class:`natmo.envs.simulator.Simulator`: every reward, the observations every 25 steps and
the last step's ``info``. On the machine that recorded them the values match bit for bit (the
comparison below allows a relative 1e-9 for other CPUs' floating point). Regenerate them (only for
a deliberate change of the physics or the reward) with ``python tests/test_env_regression.py``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import natmo.envs  # noqa: F401  (registers the environments)

DATA = Path(__file__).parent / "data" / "env_rollouts.json"
IDS = ["natmo/LadderClimb-v0", "natmo/FlatWalk-v0"]
SEED, STEPS, EVERY = 5, 200, 25


def rollout(env_id: str) -> dict:
    """A zero-action rollout: rewards, sampled observations, terminations and the last info."""
    env = gym.make(env_id)
    try:
        obs, _ = env.reset(seed=SEED)
        observations, rewards, ends = {0: obs.tolist()}, [], []
        info: dict = {}
        for k in range(1, STEPS + 1):
            obs, reward, terminated, truncated, info = env.step(np.zeros(env.action_space.shape, np.float32))
            rewards.append(float(reward))
            if k % EVERY == 0:
                observations[k] = obs.tolist()
            if terminated or truncated:
                ends.append(k)
                env.reset()
        last = {k: (float(v) if isinstance(v, float | int | np.floating) else v) for k, v in info.items()}
        return {
            "rewards": rewards,
            "observations": {str(k): v for k, v in observations.items()},
            "ends": ends,
            "info": last,
        }
    finally:
        env.close()


@pytest.fixture(scope="module")
def recorded() -> dict:
    return json.loads(DATA.read_text(encoding="utf-8"))


@pytest.mark.parametrize("env_id", IDS)
def test_a_zero_action_rollout_matches_the_recorded_one(env_id, recorded):
    want, got = recorded[env_id], rollout(env_id)
    assert got["ends"] == want["ends"]
    np.testing.assert_allclose(got["rewards"], want["rewards"], rtol=1e-9, atol=1e-12)
    assert got["observations"].keys() == want["observations"].keys()
    for k, obs in want["observations"].items():
        np.testing.assert_allclose(got["observations"][k], obs, rtol=1e-9, atol=1e-12, err_msg=f"step {k}")
    assert got["info"].keys() == want["info"].keys()
    for key, value in want["info"].items():
        if isinstance(value, float):
            assert got["info"][key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
        else:
            assert got["info"][key] == value, key


if __name__ == "__main__":
    DATA.write_text(json.dumps({env_id: rollout(env_id) for env_id in IDS}, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {DATA}", file=sys.stderr)
