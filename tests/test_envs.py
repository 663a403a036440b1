"""The Gymnasium environments: registration, API checks, determinism, geometry, physics, bad input."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pinocchio as pin
import pytest

import natmo.envs  # noqa: F401  (registers the environments)
from natmo.envs.config import SimulatorConfig
from natmo.envs.render import rendering_available
from natmo.errors import ConfigError, ConfigurationError
from natmo.robot import CoM, CoordinateSet, Stance, make_contact, project
from natmo.world.terrain import load_terrain

EPISODE_STEPS = {"natmo/LadderClimb-v0": 1000, "natmo/FlatWalk-v0": 1000, "natmo/Course-v0": 2000}
IDS = list(EPISODE_STEPS)


@pytest.fixture(scope="module", params=IDS)
def env(request):
    e = gym.make(request.param)
    yield e
    e.close()


def test_ids_are_registered_with_episode_limits():
    for env_id, steps in EPISODE_STEPS.items():
        spec = gym.spec(env_id)
        assert spec.max_episode_steps == steps
    e = gym.make("natmo.envs:LadderClimb-v0")  # the module:id form imports natmo.envs itself
    assert e.unwrapped.terrain.kind == "ladder"
    e.close()


def test_gymnasium_check_env(env):
    from gymnasium.utils.env_checker import check_env

    check_env(env.unwrapped, skip_render_check=True)
    if rendering_available()[0]:  # and with rendering, each render mode included (human degrades to a warning)
        small = SimulatorConfig(width=64, height=48)
        rendered = gym.make(env.spec.id, render_mode="rgb_array", simulator=small).unwrapped
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # human mode without a display
            check_env(rendered)
        rendered.close()


def test_stable_baselines3_check_env(env):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker", reason="stable-baselines3 not installed")
    sb3_checker.check_env(env.unwrapped, warn=True)


def _rollout(env, seed: int, n: int = 40):
    obs0, _ = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    obs, rewards = [obs0], []
    for _ in range(n):
        a = (0.1 * rng.uniform(-1, 1, env.action_space.shape)).astype(np.float32)
        o, r, term, trunc, _ = env.step(a)
        obs.append(o)
        rewards.append(r)
        if term or trunc:
            break
    return np.array(obs), np.array(rewards)


def test_same_seed_same_observations_and_rollouts(env):
    o1, r1 = _rollout(env, 7)
    o2, r2 = _rollout(env, 7)
    assert o1.shape == o2.shape and np.array_equal(o1, o2) and np.array_equal(r1, r2)
    o3, _ = _rollout(env, 8, n=0)
    assert not np.array_equal(o1[0], o3[0])  # another seed, another initial state


def test_rung_geometry_equals_the_planner_terrain():
    env = gym.make("natmo/LadderClimb-v0").unwrapped
    for seed in (3, 11):
        _, info = env.reset(seed=seed)
        planner = load_terrain("ladder", seed=seed)
        assert info["terrain_fingerprint"] == planner.fingerprint
        m, d = env.model, env.data
        for name, rung in zip(env.names.rungs, planner.ladder.rungs, strict=True):
            gid = m.geom(name).id
            assert np.allclose(d.geom_xpos[gid], rung.center, atol=1e-12)
            assert np.allclose(np.abs(d.geom_xmat[gid].reshape(3, 3)[:, 2]), [0, 1, 0], atol=1e-12)  # axis along y
            assert m.geom_size[gid][0] == pytest.approx(rung.radius) and m.geom_size[gid][1] == pytest.approx(
                rung.length / 2
            )
            assert m.geom_friction[gid][0] == pytest.approx(rung.friction)
    offsets = [0.01, -0.02, 0.0, 0.03, -0.01, 0.02, -0.03, 0.0]
    env.reset(seed=0, options={"offsets": offsets})
    given = load_terrain("ladder", offsets=offsets)
    assert np.allclose(env.data.geom_xpos[env.model.geom("rung_3").id], given.ladder.rungs[3].center)
    env.reset()  # no seed: offsets from the env's np_random, still inside the configured range
    assert np.all(np.abs(env.terrain.ladder.offsets) <= 0.05)
    env.close()


def test_standing_with_zero_action_stays_up_for_10_s():
    env = gym.make("natmo/FlatWalk-v0")
    _, info0 = env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, np.float32)
    steps = int(round(10.0 / env.unwrapped.dt))
    for _ in range(steps):
        _, _, term, trunc, info = env.step(zero)
        assert not term and not trunc, info["fall_reason"]
    assert env.unwrapped.data.time == pytest.approx(10.0)
    assert abs(info["base_height"] - info0["base_height"]) < 0.02
    assert all(info["foot_contacts"].values())
    env.close()


def test_a_push_makes_a_detected_fall():
    env = gym.make("natmo/FlatWalk-v0")
    env.reset(seed=0)
    u = env.unwrapped
    zero = np.zeros(env.action_space.shape, np.float32)
    for k in range(150):
        u.apply_base_force([0.0, 600.0, 0.0] if k < 15 else 0.0)  # 600 N sideways for 0.3 s
        _, reward, term, _, info = env.step(zero)
        if term:
            break
    assert term and info["fallen"] and not info["success"]
    assert info["fall_reason"]
    assert info["reward_alive"] == 0.0
    env.close()


def _reach_posture(env, rung_index: int = 2):
    """A configuration with the right hand's grasp frame on a rung's axis, feet flat, CoM between them."""
    r = env.robot
    q0 = r.posture("half_sitting")
    rung = env.terrain.ladder.rungs[rung_index]
    feet = Stance.from_configuration(r, q0, ["left_foot", "right_foot"])
    target = pin.SE3(pin.utils.rpyToMatrix(0, -np.pi / 2, 0), rung.center + np.array([0, -0.15, 0]))
    q = q0.copy()
    q[7 + r.joint_index("RARM_JOINT0")] = -1.5
    stance = feet.with_contact(make_contact(r, "right_hand", target))
    return project(r, q, stance, coordinates=CoordinateSet(r, [CoM("xy")]), targets=np.zeros(2), max_iter=200).q


def _hold(env, q):
    """The normalized action whose joint targets are q's joints."""
    nom, lo, hi = env.q_nominal[7:], env.robot.lower, env.robot.upper
    t = q[7:]
    a = np.where(t >= nom, (t - nom) / np.maximum(hi - nom, 1e-9), (t - nom) / np.maximum(nom - lo, 1e-9))
    return np.concatenate([a, np.zeros(len(env.grasps))]).astype(np.float32)


def test_grasp_attaches_only_within_tolerance_and_releases():
    env = gym.make("natmo/LadderClimb-v0").unwrapped
    env.reset(seed=0)
    q = _reach_posture(env)
    hand = env.grasps.index("right_hand")
    # out of tolerance: the same posture with the rung moved 5 cm up (tolerance 3 cm)
    offsets = env.terrain.ladder.offsets.copy()
    offsets[2] += 0.05
    env.reset(seed=0, options={"q": q, "offsets": offsets})
    assert env.nearest_rung("right_hand")[1] > env.grasp_tolerance
    a = _hold(env, q)
    a[env.n_joints + hand] = 1.0
    _, _, _, _, info = env.step(a)
    assert not info["grasped"]["right_hand"] and info["grasp_refused"] == ["right_hand"]
    assert not env.data.eq_active.any()
    # within tolerance: attaches and holds the hand where it closed
    env.reset(seed=0, options={"q": q})
    p0 = env.site_position("right_hand")
    for _ in range(25):
        obs, _, term, _, info = env.step(a)
    assert info["grasped"]["right_hand"] and not term
    assert np.linalg.norm(env.site_position("right_hand") - p0) < 0.005
    k = 7 + env.n_joints + 6 + env.n_joints + list(env.robot.contact_names).index("right_hand")
    assert obs[k] == 1.0
    a[env.n_joints + hand] = -1.0
    _, _, _, _, info = env.step(a)
    assert not info["grasped"]["right_hand"]


@pytest.mark.parametrize(
    "bad, match",
    [
        (np.full(32, np.nan, np.float32), "non-finite"),
        (np.r_[np.zeros(31), np.inf].astype(np.float32), "non-finite entries at indices \\[31\\]"),
        (np.zeros(31, np.float32), "expected shape \\(32,\\)"),
        (np.zeros((2, 32), np.float32), "expected shape"),
        ("left", "not a numeric array|expected shape"),
    ],
)
def test_bad_actions_raise_and_write_nothing(bad, match):
    env = gym.make("natmo/LadderClimb-v0").unwrapped
    env.reset(seed=1)
    before = (env.data.qpos.copy(), env.data.qvel.copy(), env.data.ctrl.copy(), env.data.time)
    with pytest.raises(ConfigurationError, match=match):
        env.step(bad)
    assert np.array_equal(env.data.qpos, before[0]) and np.array_equal(env.data.qvel, before[1])
    assert np.array_equal(env.data.ctrl, before[2]) and env.data.time == before[3]


def test_unknown_option_key_is_refused():
    env = gym.make("natmo/FlatWalk-v0").unwrapped
    with pytest.raises(ConfigError, match="unknown key\\(s\\) \\['offset'\\]"):
        env.reset(seed=0, options={"offset": [0.0]})
    with pytest.raises(ConfigError, match="offsets"):
        gym.make("natmo/LadderClimb-v0").unwrapped.reset(seed=0, options={"offsets": [0.0, 1.0]})
    with pytest.raises(ConfigError, match="ladder terrain"):
        gym.make("natmo/LadderClimb-v0", terrain="flat")


def test_rgb_array_rendering_from_the_fixed_cameras():
    ok, why = rendering_available()
    if not ok:
        pytest.skip(f"no OpenGL backend: {why}")
    frames = SimulatorConfig(width=160, height=120, camera="oblique")
    env = gym.make("natmo/LadderClimb-v0", render_mode="rgb_array", simulator=frames)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8 and frame.std() > 5  # not a blank image
    env.close()


def test_human_mode_without_a_display_degrades_to_a_warning(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = gym.make("natmo/FlatWalk-v0", render_mode="human")
    with pytest.warns(RuntimeWarning, match="needs a display"):
        env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape, np.float32))  # keeps running, no window
    env.close()


def test_envs_pickle_with_their_constructor_arguments():
    import pickle

    env = gym.make("natmo/LadderClimb-v0", n_target_rungs=2, simulator=SimulatorConfig(grasp_tolerance=0.02)).unwrapped
    clone = pickle.loads(pickle.dumps(env))
    assert clone.n_targets == 2 and clone.grasp_tolerance == 0.02
    assert clone.observation_space.shape == env.observation_space.shape == (83,)


def test_the_simulators_physics_api_steps_and_measures_the_simulation():
    """What the Plan validator uses (``env.sim``): physics steps, contact forces, the base, the robot's geoms."""
    env = gym.make("natmo/FlatWalk-v0").unwrapped
    env.reset(seed=0)
    for _ in range(25):
        env.step(np.zeros(env.action_space.shape, np.float32))
    sim = env.sim
    t0 = sim.time
    sim.step_physics(3)
    assert sim.time == pytest.approx(t0 + 3 * sim.physics_dt) and sim.physics_dt == pytest.approx(0.002)
    cops = sim.centers_of_pressure()
    assert set(cops) == {"right_foot", "left_foot"}
    assert sum(fn for _, fn in cops.values()) == pytest.approx(env.robot.mass * 9.81, rel=0.02)  # carries its weight
    weight = env.robot.mass * 9.81
    light = sim.friction_ratio(0.05 * weight)
    assert sim.friction_ratio() >= light > 0 and sim.friction_ratio(10 * weight) == 0.0  # no contact carries 10x
    assert sim.base_height() == pytest.approx(sim.base_pose().translation[2])
    assert 0 <= sim.base_tilt() < np.radians(2.0)
    assert np.allclose(sim.site_pose("left_foot").translation, sim.site_position("left_foot"))
    soles = {sim.foot_of_geom(g) for g in np.flatnonzero(sim.robot_geoms)} - {None}
    assert soles == {"right_foot", "left_foot"} and sim.foot_of_geom(sim.floor_geom) is None
    assert not sim.robot_geoms[sim.floor_geom] and not sim.robot_geoms.flags.writeable
    with pytest.raises(ConfigError, match="actuation='motor'"):
        env.apply_torques(np.zeros(env.n_joints))
    env.close()


def test_grasp_wrenches_are_reported_while_a_hand_is_attached():
    env = gym.make("natmo/LadderClimb-v0", simulator=SimulatorConfig(reset_noise_scale=0.0)).unwrapped
    q = _reach_posture(env)
    env.reset(seed=0, options={"q": q})
    assert env.sim.grasp_wrenches() == {}
    assert env.set_grasp("right_hand", True)
    action = _hold(env, q)
    action[env.n_joints + env.grasps.index("right_hand")] = 1.0  # keep the right hand closed
    for _ in range(5):
        env.step(action)
    w = env.sim.grasp_wrenches()
    assert set(w) == {"right_hand"} and w["right_hand"].shape == (6,) and np.linalg.norm(w["right_hand"]) > 0.1
    env.set_grasp("right_hand", False)
    env.step_physics()
    assert env.sim.grasp_wrenches() == {}
    env.close()


def test_the_env_takes_the_simulations_settings_in_one_simulator_config():
    """As Gymnasium's MuJoCo environments: at most 16 task and reward keywords, the simulation's
    settings in one typed value (``simulator=SimulatorConfig(...)``)."""
    import inspect

    from natmo.envs.base import HumanoidEnv

    params = inspect.signature(HumanoidEnv.__init__).parameters
    keywords = [p for p in params.values() if p.kind == inspect.Parameter.KEYWORD_ONLY]
    assert len(keywords) <= 16 and all(p.kind != inspect.Parameter.VAR_KEYWORD for p in params.values())
    env = gym.make("natmo/FlatWalk-v0", simulator=SimulatorConfig(frame_skip=5, actuation="motor")).unwrapped
    assert env.frame_skip == 5 and env.dt == pytest.approx(0.01) and env.actuation == "motor"
    assert env.simulator_config == SimulatorConfig(frame_skip=5, actuation="motor")
    env.close()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"frame_skip": 0}, "frame_skip must be an integer >= 1, got 0"),
        ({"reset_noise_scale": -0.1}, "reset_noise_scale must be a finite number >= 0, got -0.1"),
        ({"grasp_speed": float("nan")}, "grasp_speed must be a finite number >= 0, got nan"),
        ({"actuation": "torque"}, "actuation must be one of"),
    ],
)
def test_a_bad_simulator_setting_is_refused_when_made(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        SimulatorConfig(**kwargs)
    with pytest.raises(ConfigError, match="simulator must be a SimulatorConfig or None, got dict"):
        gym.make("natmo/FlatWalk-v0", simulator=kwargs)
