"""``natmo/Course-v0``: any terrain to its goal region, and which env a terrain's task gets."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import natmo.envs  # noqa: F401  (registers the environments)
from natmo.envs.config import SimulatorConfig
from natmo.envs.course import CourseEnv, env_class
from natmo.envs.flat import FlatWalkEnv
from natmo.envs.ladder import LadderClimbEnv
from natmo.world.terrain import load_terrain

NO_NOISE = SimulatorConfig(reset_noise_scale=0.0)


@pytest.mark.parametrize(
    ("config", "cls"),
    [
        ("ladder", LadderClimbEnv),
        ("ladder-landing", CourseEnv),
        ("flat", FlatWalkEnv),
        ("walk", FlatWalkEnv),
        ("stairs", CourseEnv),
        ("stones", CourseEnv),
        ("surfaces", CourseEnv),
    ],
)
def test_each_terrain_gets_the_env_of_its_task(config, cls):
    assert env_class(load_terrain(config)) is cls


def _surfaces(goal: dict) -> dict:
    """A ground with a low platform 1 m ahead; the goal as given."""
    return {
        "format": 1,
        "type": "surfaces",
        "surfaces": [{"type": "box", "name": "platform", "center": [1.2, 0.0, 0.1], "size": [0.6, 0.8]}],
        "goal": goal,
    }


def test_success_needs_both_soles_on_the_goal_surface_inside_the_region():
    at_start = CourseEnv(terrain=_surfaces({"x": 0.0, "y": 0.0, "tolerance": 0.2}), simulator=NO_NOISE)
    on_platform = CourseEnv(terrain=_surfaces({"surface": "platform", "x": 1.2, "y": 0.0}), simulator=NO_NOISE)
    try:
        for env in (at_start, on_platform):
            env.reset(seed=0)
            for _ in range(5):
                _, _, terminated, _, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
            assert not terminated or env is at_start
        assert at_start._success()  # standing on the ground inside the goal's disc
        assert not on_platform._success()  # on the ground, 1.2 m short of the platform
        assert on_platform._progress() == pytest.approx(-1.2, abs=0.05)
        target = on_platform._targets(on_platform.base_pose())[0]  # the goal's centre in the base frame
        assert target[0] == pytest.approx(1.2, abs=0.05) and abs(target[1]) < 0.05
    finally:
        at_start.close()
        on_platform.close()


def test_gymnasium_make_builds_the_shipped_courses():
    for config in ("stairs", "stones", "ladder-landing"):
        env = gym.make("natmo/Course-v0", terrain=config)
        obs, _ = env.reset(seed=1)
        assert env.observation_space.contains(obs)
        assert env.unwrapped.goal_geom >= 0  # the goal's surface is a geom of the scene
        env.close()
