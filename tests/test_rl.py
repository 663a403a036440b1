"""The RL baseline: motion metrics on arrays, the LadderReach task, a PPO smoke run, and bad input."""

from __future__ import annotations

import importlib.util
import json
import shutil

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import natmo.rl  # noqa: F401  (registers natmo/LadderReach-v0)
from natmo.cli import main
from natmo.errors import ConfigError, LibraryError
from natmo.io import json_bytes
from natmo.metrics import RESULT_COLUMNS, RL_EPISODE_COLUMNS, ResultRow, result_row
from natmo.rl.envs import REACH_ENV_ID, LadderReachEnv

HAVE_SB3 = importlib.util.find_spec("stable_baselines3") is not None
SB3_MISSING = "stable-baselines3 not installed (pip install torch==2.13.0 natmo[rl])"
needs_sb3 = pytest.mark.skipif(not HAVE_SB3, reason=SB3_MISSING)


# ---------------------------------------------------------------------------------------- metrics
def test_result_columns_are_the_benchmark_columns():
    from natmo.rl.metrics import RESULT_COLUMNS as rl_columns

    assert rl_columns is RESULT_COLUMNS
    assert RESULT_COLUMNS == (
        "method",
        "success",
        "time_s",
        "samples",
        "joint_travel_arms",
        "joint_travel_legs",
        "joint_travel_torso",
        "torque_integral",
        "ang_mom_peak",
        "ang_mom_mean",
        "budget",
    )
    row = result_row(method="rl-ppo", success=True, time_s=1.0, samples=10, budget="b", torque_integral=2.0, extra=3)
    assert list(row)[: len(RESULT_COLUMNS)] == list(RESULT_COLUMNS)
    assert row["torque_integral"] == 2.0 and np.isnan(row["ang_mom_peak"]) and row["extra"] == 3
    with pytest.raises(ConfigError, match="method"):
        result_row(method="", success=True, time_s=1.0, samples=1, budget="")


# ---------------------------------------------------------------------------------------- the reach task
def test_ladder_reach_env_passes_the_gymnasium_checker():
    env = gymnasium.make(REACH_ENV_ID)
    assert env.action_space.shape == (9,)  # chest 2 + right arm 6 + right grasp
    assert env.spec.max_episode_steps == 150
    check_env(env.unwrapped, skip_render_check=True)
    with pytest.raises(ConfigError, match="target_rung"):
        LadderReachEnv(target_rung=17)
    with pytest.raises(ConfigError, match="hand"):
        LadderReachEnv(hand="left_foot")


def test_ladder_reach_is_feasible_with_a_scripted_reach():
    """Joint targets from IK on the seeded rung, ramped in: the hand grasps the rung (success)."""
    from scipy.optimize import minimize

    env = gymnasium.make(REACH_ENV_ID, arrival_speed_weight=1.0)
    u = env.unwrapped
    env.reset(seed=3)
    robot = u.robot
    q0 = u.q_nominal.copy()
    idx = np.r_[robot.joint_indices("torso"), robot.joint_indices("right_arm")]
    rung = u.terrain.ladder.rungs[u.target_rung]
    target = np.asarray(rung.center) + [0.0, -0.3, 0.0]

    def cost(x):
        q = q0.copy()
        q[7 + idx] = x
        return float(np.sum((robot.frame_placement(q, "r_grasp").translation - target) ** 2))

    x = minimize(cost, q0[7 + idx], bounds=list(zip(robot.lower[idx], robot.upper[idx], strict=True))).x
    nom, lo, hi = q0[7 + idx], robot.lower[idx], robot.upper[idx]
    a = np.where(x >= nom, (x - nom) / (hi - nom), (x - nom) / (nom - lo))
    start = u.hand_distance()
    arrival = []
    for k in range(150):
        _, _, terminated, truncated, info = env.step(np.r_[min(1.0, (k + 1) / 50) * a, 1.0])
        near, fast = u.hand_distance() <= u.arrival_radius, u.grasp_speed_of(u.hand) > u.grasp_speed
        arrival.append((info["reward_arrival"], near and fast))
        if terminated or truncated:
            break
    assert start > 0.4
    assert info["success"] and not info["fallen"], (u.hand_distance(), info)
    # the arrival cost: paid only near the rung and faster than the grasp speed rule allows
    assert all((r < 0) == costly for r, costly in arrival), arrival
    assert any(costly for _, costly in arrival)  # the ramped IK reach does arrive fast at first


# ---------------------------------------------------------------------------------------- training
@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    if not HAVE_SB3:
        pytest.skip(SB3_MISSING)
    from natmo.rl.training import train

    out = tmp_path_factory.mktemp("rl") / "reach"
    res = train(REACH_ENV_ID, steps=1024, seed=3, out=out, n_envs=2, eval_freq=512, eval_episodes=1, progress=False)
    return res


@needs_sb3
def test_ppo_smoke_trains_saves_loads_and_evaluates(trained):
    from natmo.rl.evaluation import evaluate, load_model

    for f in (
        "model.zip",
        "model.json",
        "learning_curve.png",
        "eval/evaluations.npz",
        "best/best_model.zip",
        "best/best_model.json",
    ):
        assert (trained.out / f).is_file(), f
    assert list((trained.out / "checkpoints").glob("ppo_*_steps.zip"))
    side = json.loads(trained.sidecar_path.read_text())
    assert side["format"] == "natmo-rl-model" and side["version"] == 1
    assert side["env_id"] == REACH_ENV_ID and side["algo"] == "ppo" and side["seed"] == 3
    assert side["observation_shape"] == [83] and side["action_shape"] == [9]
    assert side["steps"] == 1024 and side["timesteps"] >= 1024 and side["wall_time_s"] > 0
    assert side["robot_hash"] == gymnasium.make(REACH_ENV_ID).unwrapped.robot.model_hash
    assert trained.curve_path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    lm = load_model(trained.out)
    best = load_model(trained.out / "best" / "best_model.zip")
    assert best.sidecar["best_at_timesteps"] in (512, 1024)
    a = evaluate(lm, episodes=2, seed=11)
    b = evaluate(trained.model_path, episodes=2, seed=11)
    assert len(a.episodes) == 2
    assert list(a.summary)[: len(RESULT_COLUMNS)] == list(RESULT_COLUMNS)
    assert all(isinstance(r, ResultRow) and r.method == "rl-ppo" and r.env == REACH_ENV_ID for r in a.episodes)
    assert a.summary["method"] == "rl-ppo" and a.summary["samples"] == side["timesteps"]
    assert 0.0 <= a.summary["success"] <= 1.0
    assert a.summary["joint_travel_arms"] > 0  # the policy moves the arm it drives
    assert [r.episode_return for r in a.episodes] == [r.episode_return for r in b.episodes]  # seeded
    assert [r.seed for r in a.episodes] == [11, 12]


@needs_sb3
def test_cli_eval_writes_rows(trained, capsys, tmp_path):
    out = tmp_path / "rows.json"
    assert main(["rl", "eval", str(trained.model_path), "--episodes", "1", "--seed", "5", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["format"] == "natmo-rl-eval" and doc["columns"] == list(RESULT_COLUMNS)
    assert len(doc["episodes"]) == 1 and doc["summary"]["episodes"] == 1
    assert "success rate" in capsys.readouterr().out
    from natmo.rl.evaluation import read_eval

    back = read_eval(out)
    assert back.summary["method"] == "rl-ppo" and len(back.episodes) == 1
    assert json.loads(json_bytes(back.episodes[0].to_dict(RL_EPISODE_COLUMNS))) == doc["episodes"][0]  # exactly
    doc["summary"].pop("torque_integral")
    out.write_text(json.dumps(doc))
    with pytest.raises(LibraryError, match=r"summary lacks column\(s\) \['torque_integral'\]"):
        read_eval(out)


@needs_sb3
def test_sac_smoke():
    import tempfile

    from natmo.rl.training import train

    with tempfile.TemporaryDirectory() as d:
        hp = {"learning_starts": 100, "batch_size": 32, "policy_kwargs": {"net_arch": [32, 32]}}
        res = train(
            REACH_ENV_ID, algo="sac", steps=150, seed=0, out=d, eval_freq=10_000, hyperparameters=hp, progress=False
        )
        assert res.timesteps >= 150 and res.model_path.is_file()
        assert json.loads(res.sidecar_path.read_text())["hyperparameters"]["batch_size"] == 32
    with pytest.raises(ConfigError, match="unknown for sac"):
        train(REACH_ENV_ID, algo="sac", steps=10, hyperparameters={"n_epochs": 3}, progress=False)


# ---------------------------------------------------------------------------------------- bad input
@needs_sb3
@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"algo": "a2c"}, "unknown algorithm 'a2c'"),
        ({"env": "natmo/LadderClimb-v9"}, "unknown environment id 'natmo/LadderClimb-v9'"),
        ({"steps": 0}, "steps must be an integer >= 1, got 0"),
        ({"steps": -50}, "got -50"),
        ({"n_envs": 0}, "n_envs"),
        ({"vec_env": "threads"}, "unknown vectorization 'threads'"),
    ],
)
def test_train_refuses_bad_input_at_once(kwargs, needle, tmp_path):
    from natmo.rl.training import train

    env = kwargs.pop("env", "natmo/FlatWalk-v0")
    kwargs.setdefault("steps", 100)
    with pytest.raises(ConfigError, match=needle):
        train(env, out=tmp_path / "x", progress=False, **kwargs)
    assert not (tmp_path / "x").exists()  # refused before anything was written


@needs_sb3
def test_cli_train_refuses_unknown_algorithm(capsys):
    assert main(["rl", "train", "--env", "natmo/FlatWalk-v0", "--algo", "dqn", "--steps", "10"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("natmo: error: --algo") and "'dqn'" in err and "ppo" in err


@needs_sb3
def test_model_for_another_env_or_space_is_refused(trained, tmp_path):
    from natmo.io import write_versioned_json
    from natmo.rl.evaluation import evaluate, load_model

    with pytest.raises(ConfigError, match=f"a model for {REACH_ENV_ID}, not for natmo/FlatWalk-v0"):
        load_model(trained.model_path, env_id="natmo/FlatWalk-v0")
    with pytest.raises(ConfigError, match="episodes"):
        evaluate(trained.model_path, episodes=0)

    def copy(name):
        d = tmp_path / name
        shutil.copytree(trained.out, d, ignore=shutil.ignore_patterns("checkpoints", "best", "monitor"))
        return d, json.loads((d / "model.json").read_text())

    def rewrite(d, doc):
        fmt, version, robot_hash = (doc.pop(k) for k in ("format", "version", "robot_hash"))
        write_versioned_json(d / "model.json", fmt=fmt, version=version, robot_hash=robot_hash, body=doc)

    d, doc = copy("space")
    doc["observation_shape"] = [80]
    rewrite(d, doc)
    with pytest.raises(LibraryError, match=r"trained on observation shape \(80,\).*has observation shape \(83,\)"):
        load_model(d)

    d, doc = copy("robot")
    doc["robot_hash"] = "0123456789abcdef"
    rewrite(d, doc)
    with pytest.raises(LibraryError, match="trained for robot model '0123456789abcdef'"):
        load_model(d)

    d, doc = copy("zip")
    (d / "model.zip").write_bytes(b"PK\x03\x04 not the model")
    with pytest.raises(LibraryError, match="SHA-256 differs"):
        load_model(d)

    d, _ = copy("nosidecar")
    (d / "model.json").unlink()
    with pytest.raises(LibraryError, match="no sidecar model.json"):
        load_model(d / "model.zip")
    with pytest.raises(LibraryError, match="not found"):
        load_model(tmp_path / "nothing.zip")
