"""Shared fixtures: the shipped robot, its half-sitting posture and the double-support stance."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from natmo.planner import load_terrain
from natmo.robot import Robot, Stance


@pytest.fixture(scope="session")
def robot() -> Robot:
    return Robot.load("hrp2")


@pytest.fixture()
def fresh_robot() -> Robot:
    """A robot instance a test may modify (limits...)."""
    return Robot.load("hrp2")


@pytest.fixture(scope="session")
def q_half(robot) -> np.ndarray:
    return robot.posture("half_sitting")


@pytest.fixture(scope="session")
def double_support(robot, q_half) -> Stance:
    return Stance.from_configuration(robot, q_half, ["left_foot", "right_foot"])


def random_state(robot: Robot, rng: np.random.Generator):
    """A random (q, v, a) within joint limits."""
    q = robot.random_configuration(rng)
    v = rng.normal(size=robot.nv)
    a = rng.normal(size=robot.nv)
    return q, v, a


def perturb(robot: Robot, q: np.ndarray, rng: np.random.Generator, scale: float) -> np.ndarray:
    """q moved by a random tangent step of the given scale, clipped to the joint limits."""
    out = pin.integrate(robot.model, q, rng.normal(scale=scale, size=robot.nv))
    out[7:] = np.clip(out[7:], robot.lower, robot.upper)
    return out


@pytest.fixture(scope="session")
def flat():
    """The shipped flat terrain."""
    return load_terrain("flat")


@pytest.fixture(scope="session")
def ladder():
    """The shipped ladder with the rungs drawn from seed 0 (test modules may override the name)."""
    return load_terrain("ladder", seed=0)
