"""The simulator layer (natmo.envs.simulator): usable on its own, and what the environments run on."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import natmo.envs  # noqa: F401  (registers the environments)
from natmo.envs.base import SimulatorAPI
from natmo.envs.config import SimulatorConfig
from natmo.envs.simulator import Simulator, segment_distance
from natmo.errors import ConfigError
from natmo.world.terrain import load_terrain


@pytest.fixture(scope="module")
def flat():
    return load_terrain("flat")


@pytest.fixture(scope="module")
def ladder():
    return load_terrain("ladder", seed=0)


def _hold(sim: Simulator, q_nom: np.ndarray, steps: int) -> list[np.ndarray]:
    """A joint PD about ``q_nom`` in torques, ``steps`` physics steps; the states visited."""
    states = []
    for _ in range(steps):
        q, v = sim.state()
        sim.apply_torques(300.0 * (q_nom[7:] - q[7:]) - 20.0 * v[6:])
        sim.step_physics()
        states.append(np.concatenate(sim.state()))
    return states


def test_a_standalone_simulator_is_the_physics_of_an_environment(robot, flat):
    env = gym.make("natmo/FlatWalk-v0", simulator=SimulatorConfig(actuation="motor", reset_noise_scale=0.0)).unwrapped
    assert isinstance(env.sim, Simulator) and env.sim.actuation == "motor"
    q0 = env.q_nominal
    env.reset(seed=0, options={"q": q0})
    sim = Simulator(robot, flat, actuation="motor")
    sim.reset(q0)
    a, b = _hold(env.sim, q0, 50), _hold(sim, q0, 50)
    np.testing.assert_array_equal(np.array(a), np.array(b))  # the same scene, the same physics, bit for bit
    assert sim.time == env.time == pytest.approx(50 * sim.physics_dt)
    assert sim.foot_contacts() == env.foot_contacts() == {f: {sim.floor_geom} for f in sim.feet}
    assert sim.fall_reason() is None and not sim.diverged()
    env.close()


def test_the_environment_delegates_its_physics_api_to_the_simulator():
    env = gym.make("natmo/LadderClimb-v0").unwrapped
    env.reset(seed=1)
    env.step(np.zeros(env.action_space.shape, np.float32))
    sim = env.sim
    assert env.model is sim.model and env.data is sim.data and env.terrain is sim.terrain
    assert env.base_height() == sim.base_height()
    np.testing.assert_array_equal(env.base_pose().translation, sim.base_pose().translation)
    assert env.foot_contacts() == sim.foot_contacts() and env.grasped() == sim.grasped()
    np.testing.assert_array_equal(env.site_position("right_hand"), sim.site_position("right_hand"))
    assert env.nearest_rung("left_hand") == sim.nearest_rung("left_hand")
    env.grasp_tolerance = 0.05  # the grasp rule's settings are the simulator's
    assert sim.grasp_tolerance == 0.05 and env.grasp_speed == sim.grasp_speed == 0.1 and env.actuation == "position"
    methods = [n for n, m in vars(SimulatorAPI).items() if callable(m) and not n.startswith("__")]
    assert len(methods) >= 10  # what the envs, RewardScore, natmo.rl and the tests use on an env
    for name in methods:  # every delegation exists on the simulator, documented as there
        assert getattr(SimulatorAPI, name).__doc__ == getattr(Simulator, name).__doc__ is not None, name
    env.close()


def test_grasps_attach_only_near_a_rung_and_say_why_not(robot, ladder):
    sim = Simulator(robot, ladder, grasp_tolerance=0.03, grasp_speed=0.1)
    sim.reset(robot.posture("half_sitting"))
    rung, dist = sim.nearest_rung("right_hand")
    bar, bar_dist = sim.nearest_bar("right_hand")
    assert rung >= 0 and dist > 0.03 and bar_dist <= dist and bar in {b.name for b in ladder.bars}
    assert not sim.set_grasp("right_hand", True)
    assert sim.grasp_refusal["right_hand"] == f"{bar_dist:.3f} m from the nearest bar's axis > 0.03 m"
    assert sim.grasped() == {"right_hand": False, "left_hand": False}
    sim.attach("left_hand")  # no checks: welded where it is
    sim.forward()
    assert sim.grasped()["left_hand"] and sim.set_grasp("left_hand", True)
    assert not sim.set_grasp("left_hand", False) and not sim.grasped()["left_hand"]


def test_set_terrain_moves_the_rungs_and_refuses_another_scene(robot, ladder, flat):
    sim = Simulator(robot, ladder)
    other = load_terrain("ladder", seed=3)
    sim.set_terrain(other)
    assert sim.terrain is other
    np.testing.assert_array_equal(sim.model.geom_pos[sim.rung_geoms], [r.center for r in other.ladder.rungs])
    assert sim.surface_friction(sim.rung_geoms[0]) == pytest.approx(other.ladder.rungs[0].friction)
    assert sim.surface_friction(sim.floor_geom) == pytest.approx(ladder.ground_friction)
    with pytest.raises(ConfigError, match="a 'flat' terrain in a 'ladder' scene"):
        sim.set_terrain(flat)


def test_the_simulator_refuses_bad_arguments(robot, flat):
    with pytest.raises(ConfigError, match="actuation must be one of"):
        Simulator(robot, flat, actuation="torque")
    with pytest.raises(ConfigError, match="grasp_tolerance must be a finite number >= 0"):
        Simulator(robot, flat, grasp_tolerance=-1.0)
    sim = Simulator(robot, flat)  # position actuators: no torques
    with pytest.raises(ConfigError, match="apply_torques needs actuation='motor'"):
        sim.apply_torques(np.zeros(robot.n_joints))


def test_falls_are_detected(robot, flat):
    sim = Simulator(robot, flat, min_base_height=0.35, max_tilt_deg=60.0)
    q = robot.posture("half_sitting")
    sim.reset(q)
    assert sim.fall_reason() is None
    low = q.copy()
    low[2] = 0.2  # base below the fall height
    sim.reset(low)
    assert sim.fall_reason().startswith("base height 0.2")


def test_observation_structure_names_the_parts_of_the_observation():
    env = gym.make("natmo/FlatWalk-v0").unwrapped
    obs, _ = env.reset(seed=2)
    structure = env.observation_structure
    assert sum(structure.values()) == env.observation_space.shape[0] == obs.size
    parts = dict(zip(structure, np.split(obs, np.cumsum(list(structure.values()))[:-1]), strict=True))
    np.testing.assert_allclose(parts["base_position"], env.base_pose().translation)
    q, v = env.state()
    np.testing.assert_array_equal(parts["joint_positions"], q[7:])
    np.testing.assert_array_equal(parts["joint_velocities"], v[6:])
    assert parts["contact_states"].tolist() == [1.0, 1.0, 0.0, 0.0]  # both soles down, hands open
    env.close()


def test_segment_distance():
    c = np.array([0.0, 0.0, 1.0])
    assert segment_distance(np.array([0.1, 0.2, 1.0]), c, 0.5) == pytest.approx(0.1)  # beside the segment
    assert segment_distance(np.array([0.0, 0.8, 1.0]), c, 0.5) == pytest.approx(0.3)  # beyond its end
