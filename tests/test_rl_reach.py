"""LadderReach's approach shaping and joint-target filter, and the grasp speed rule it keeps.

Hand-made states and commands only (no training): the approach cost charges a fast hand near the
rung and not a slow one; the filter cannot move a target further than its rate limit in a step;
the environment still refuses the grasp of a hand that moves fast at the rung and accepts a still one.
"""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import pytest

import natmo.rl  # noqa: F401  (registers natmo/LadderReach-v0)
from natmo.errors import ConfigError
from natmo.rl.envs import REACH_ENV_ID, LadderReachEnv, TargetFilter


@pytest.fixture(scope="module")
def reach():
    env = LadderReachEnv()
    env.reset(seed=3)
    yield env
    env.close()


# ---------------------------------------------------------------------------------------- the approach cost
def test_approach_cost_charges_a_fast_hand_near_the_rung_and_not_a_slow_one(reach):
    u = reach
    assert (u.approach_speed_weight, u.approach_speed_floor, u.approach_speed_gain) == (4.0, 0.05, 2.5)
    assert u.approach_speed_limit(0.0) == pytest.approx(0.05)
    assert u.approach_speed_limit(0.4) == pytest.approx(1.05)
    fast_near = u.approach_terms(0.02, 1.4, closing=True)  # the 400k policy's pass at the rung
    assert fast_near["reward_approach"] == pytest.approx(-4.0 * (1.4 - 0.05 - 2.5 * 0.02))
    slow_near = u.approach_terms(0.02, 0.08, closing=True)  # under v_lim(0.02) = 0.1 m/s
    assert slow_near["reward_approach"] == 0.0
    # the same speed is free far from the rung and charged close to it: the limit falls smoothly
    assert u.approach_terms(0.5, 1.0, closing=False)["reward_approach"] == 0.0
    charges = [-u.approach_terms(d, 1.0, closing=False)["reward_approach"] for d in np.linspace(0.4, 0.0, 41)]
    assert charges[0] == 0.0 and charges[-1] == pytest.approx(4.0 * 0.95)
    assert all(b >= a for a, b in zip(charges, charges[1:], strict=False))
    assert max(np.diff(charges)) <= 4.0 * 2.5 * 0.01 + 1e-12  # no jump: Lipschitz in the distance
    # faster than the limit costs more than the progress it earns (progress weight 2 per m/s)
    assert -fast_near["reward_approach"] > 2.0 * 1.4 - 2.0 * u.approach_speed_limit(0.02)


def test_closing_bonus_only_near_the_rung_and_arrival_cost_as_before(reach):
    u = reach
    assert u.approach_terms(0.05, 0.0, closing=True)["reward_closing"] == pytest.approx(0.05)
    assert u.approach_terms(0.05, 0.0, closing=False)["reward_closing"] == 0.0
    assert u.approach_terms(0.3, 0.0, closing=True)["reward_closing"] == 0.0
    assert u.approach_terms(0.05, 1.0, closing=True)["reward_arrival"] == 0.0  # off by default
    env = LadderReachEnv(arrival_speed_weight=1.0, approach_speed_weight=0.0, closing_reward=0.0, proximity_reward=0.0)
    terms = env.approach_terms(0.05, 1.0, closing=True)
    assert terms == {
        "reward_arrival": pytest.approx(-0.9),
        "reward_approach": 0.0,
        "reward_closing": 0.0,
        "reward_proximity": 0.0,
    }
    assert env.approach_terms(0.15, 1.0, closing=True)["reward_arrival"] == 0.0  # outside arrival_radius
    env.close()


def test_proximity_bonus_pays_per_step_and_grasping_beats_hovering(reach):
    u = reach
    assert (u.proximity_reward, u.proximity_radius) == (2.0, 0.1)
    bonus = [u.approach_terms(d, 0.0, closing=False)["reward_proximity"] for d in (0.2, 0.1, 0.05, 0.0)]
    assert bonus == pytest.approx([0.0, 0.0, 1.0, 2.0])
    # coming 1 cm closer pays more per step (2 / 0.1 m) than the approach cost charges for the same
    # speed over the limit there (4 * 2.5 /s per m): exploration noise does not make stopping short pay
    noisy = [u.approach_terms(d, 0.3, closing=False) for d in (0.06, 0.05)]
    per_step = [t["reward_proximity"] + t["reward_approach"] for t in noisy]
    assert per_step[1] > per_step[0]
    # the success step pays the bonus for the rest of the episode: hovering at the rung never beats it
    hold = u.approach_terms(0.0, 0.0, closing=True, success=True, remaining_steps=100)["reward_proximity"]
    assert hold == pytest.approx(2.0 * 101)
    u.reset(seed=3)
    assert u.remaining_steps() == 150


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"approach_speed_weight": -1.0}, "approach_speed_weight must be a finite number >= 0"),
        ({"approach_speed_gain": math.nan}, "approach_speed_gain"),
        ({"closing_reward": True}, "closing_reward"),
        ({"target_time_constant": -0.1}, "target_time_constant"),
        ({"max_target_rate": 0.0}, "max_target_rate must be > 0"),
        ({"max_target_rate": -math.inf}, "max_target_rate"),
        ({"proximity_radius": 0.0}, "proximity_radius must be > 0"),
    ],
)
def test_reach_refuses_bad_shaping_arguments(kwargs, needle):
    with pytest.raises(ConfigError, match=needle):
        LadderReachEnv(**kwargs)


# ---------------------------------------------------------------------------------------- the target filter
def test_rate_limited_targets_move_at_most_the_limit_per_step():
    f = TargetFilter(0.02, max_rate=1.0)
    f.reset(np.zeros(3))
    commanded = np.array([2.0, -0.5, 0.01])
    seen = [f.targets.copy()]
    for _ in range(30):
        seen.append(f(commanded))
    steps = np.abs(np.diff(seen, axis=0))
    assert steps.max() <= 0.02 + 1e-12  # 1 rad/s * 0.02 s
    assert steps[0] == pytest.approx([0.02, 0.02, 0.01])  # a small command is reached at once
    assert seen[-1] == pytest.approx([0.6, -0.5, 0.01])
    low = TargetFilter(0.02, time_constant=0.2)
    low.reset(np.zeros(1))
    assert low(np.ones(1))[0] == pytest.approx(1.0 - math.exp(-0.1))
    off = TargetFilter(0.02)
    off.reset(np.zeros(2))
    assert not off.active and list(off(np.array([3.0, -3.0]))) == [3.0, -3.0]


def test_the_env_applies_filtered_targets(reach):
    env = gymnasium.make(REACH_ENV_ID, max_target_rate=1.0, target_time_constant=0.0)
    u = env.unwrapped
    env.reset(seed=5)
    n = u.n_joints
    before = u.data.ctrl[:n].copy()
    action = np.ones(9, dtype=np.float32)  # every driven joint to its upper limit, at once
    for _ in range(3):
        env.step(action)
        after = u.data.ctrl[:n].copy()
        assert np.abs(after - before).max() <= 1.0 * u.dt + 1e-9
        assert np.abs(after - before).max() > 0.5 * u.dt  # and it does move
        before = after
    env.reset(seed=5)  # the filter restarts from the reset's targets
    assert np.allclose(u.target_filter.targets, u.data.ctrl[:n])
    env.close()


# ---------------------------------------------------------------------------------------- the grasp speed rule
def _hand_at_the_rung(u):
    """A configuration (reset's ``q``) with the reaching hand's grasp frame on the rung's axis."""
    from scipy.optimize import minimize

    robot, q0 = u.robot, u.q_nominal.copy()
    idx = np.r_[robot.joint_indices("torso"), robot.joint_indices("right_arm")]
    rung = u.terrain.ladder.rungs[u.target_rung]
    target = np.asarray(rung.center) + [0.0, -0.3, 0.0]

    def cost(x):
        q = q0.copy()
        q[7 + idx] = x
        return float(np.sum((robot.frame_placement(q, "r_grasp").translation - target) ** 2))

    x = minimize(cost, q0[7 + idx], bounds=list(zip(robot.lower[idx], robot.upper[idx], strict=True))).x
    q = q0.copy()
    q[7 + idx] = x
    return q, idx


def test_the_env_still_refuses_a_fast_grasp_and_accepts_a_still_one():
    env = gymnasium.make(REACH_ENV_ID)
    u = env.unwrapped
    env.reset(seed=3)
    q, idx = _hand_at_the_rung(u)
    hold = np.zeros(9, dtype=np.float32)
    nom, lo, hi = u.q_nominal[7 + idx], u.robot.lower[idx], u.robot.upper[idx]
    hold[:8] = np.where(q[7 + idx] >= nom, (q[7 + idx] - nom) / (hi - nom), (q[7 + idx] - nom) / (nom - lo))
    hold[8] = 1.0  # close the hand
    v = np.zeros(u.robot.nv)
    v[6 + idx[-4]] = 4.0  # an elbow-ish joint of the right arm swinging at 4 rad/s
    env.reset(seed=3, options={"q": q, "v": v})
    assert u.hand_distance() <= u.grasp_tolerance
    assert u.grasp_speed_of(u.hand) > u.grasp_speed
    _, _, terminated, _, info = env.step(hold)
    assert info["grasp_refused"] == [u.hand] and not info["grasped"][u.hand] and not info["success"]
    assert "m/s" in u.grasp_refusal[u.hand]  # refused for its speed, not its distance
    assert info["reward_approach"] < 0 and info["reward_closing"] > 0  # charged, and the command was closed
    env.reset(seed=3, options={"q": q})  # the same pose, still
    assert u.hand_distance() <= u.grasp_tolerance and u.grasp_speed_of(u.hand) <= u.grasp_speed
    _, reward, terminated, _, info = env.step(hold)
    assert info["grasped"][u.hand] and info["success"] and terminated
    assert info["reward_success"] == 50.0
    assert info["reward_proximity"] == pytest.approx(u.proximity_reward * (1 - u.hand_distance() / 0.1 + 149), abs=0.01)
    env.close()


# ---------------------------------------------------------------------------------------- the CLI's overrides
@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[1]", "--hyperparameters: must be a JSON object"),
        ("{use_sde: 1}", "--hyperparameters: not JSON"),
        ('{"bogus": 1}', r"hyperparameters: unknown for ppo: \['bogus'\]"),
    ],
)
def test_cli_train_refuses_bad_hyperparameters_before_training(text, needle, capsys, tmp_path):
    import re

    from natmo.cli import main

    pytest.importorskip("stable_baselines3")
    out = tmp_path / "run"
    argv = ["rl", "train", "--env", REACH_ENV_ID, "--steps", "10", "--out", str(out), "--hyperparameters", text]
    assert main(argv) == 2
    assert re.search(needle, capsys.readouterr().err)
    assert not out.exists()
