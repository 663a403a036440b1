"""A second humanoid with no code: hrp2-small (configs/robot/hrp2-small.{xml,yaml}) plans, and
every user-facing entry point takes the robot as a parameter."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from natmo.errors import ConfigError, LibraryError
from natmo.planner import Plan, load_terrain, plan_sequence, verify_plan
from natmo.robot import Robot

SHORT_FLAT = {"format": 1, "type": "flat", "ground": {"friction": 0.8}, "goal": {"distance": 0.4, "tolerance": 0.1}}


@pytest.fixture(scope="module")
def small():
    return Robot.load("hrp2-small")


def test_hrp2_small_plans_a_short_flat_course_that_verifies(small):
    from dataclasses import replace

    from natmo.planner import PlannerOptions

    options = replace(PlannerOptions(), max_samples=300)
    kw = dict(robot="hrp2-small", sampler="interpolated", time_limit=600.0, total_time=3000.0, seed=0, options=options)
    plan = plan_sequence(load_terrain(SHORT_FLAT), **kw)
    assert plan.stats.success and plan.robot_hash == small.model_hash
    assert len(plan.steps) >= 4 and {s.change.name for s in plan.steps} == {"left_foot", "right_foot"}
    feet = {s.change.name: s.change.pose.translation for s in plan.steps if s.change.kind == "add"}
    assert abs((feet["left_foot"][0] + feet["right_foot"][0]) / 2 - 0.4) <= 0.1
    assert verify_plan(plan, small) == []
    again = plan_sequence(load_terrain(SHORT_FLAT), **kw)  # deterministic for the seed
    assert all(np.array_equal(a.path, b.path) for a, b in zip(plan.steps, again.steps, strict=True))


def test_plan_sequence_refuses_an_unknown_robot():
    with pytest.raises(ConfigError, match="unknown robot 'hrp3'"):
        plan_sequence(load_terrain(SHORT_FLAT), robot="hrp3", sampler="uniform")


def test_cli_plan_takes_the_robot(tmp_path, capsys):
    from natmo.cli import main

    assert main(["plan", "--robot", "hrp3", "--terrain", "flat", "--out", str(tmp_path / "p.json")]) == 2
    assert "unknown robot 'hrp3'" in capsys.readouterr().err
    assert not (tmp_path / "p.json").exists()
    out = tmp_path / "small.json"
    argv = ["plan", "--robot", "hrp2-small", "--terrain", "flat", "--prior", "interpolated", "--max-samples", "300"]
    clock = ["--time-limit", "600", "--total-time", "3000"]  # far off: the sample budget binds
    assert main([*argv, *clock, "--out", str(out)]) == 0
    assert "for robot 'hrp2-small' with sampler 'interpolated'" in capsys.readouterr().out
    loaded = Plan.load(out)
    assert loaded.robot == "hrp2-small" and loaded.load_robot().model_hash == loaded.robot_hash  # it names its robot
    assert verify_plan(loaded, loaded.load_robot()) == []
    loaded.robot = "hrp2"  # a Plan naming another robot than the one it was made for is refused
    with pytest.raises(LibraryError, match="not the shipped 'hrp2'"):
        loaded.load_robot()


def test_suite_robot_key(tmp_path):
    from natmo.bench.suite import load_suite

    raw = {"format": 1, "name": "s", "terrain": "flat", "samplers": ["uniform"]}
    (tmp_path / "a.yaml").write_text(yaml.safe_dump(raw))
    assert load_suite(tmp_path / "a.yaml").robot == "hrp2"
    (tmp_path / "b.yaml").write_text(yaml.safe_dump({**raw, "robot": "hrp2-small"}))
    suite = load_suite(tmp_path / "b.yaml")
    assert suite.robot == "hrp2-small" and all(t.robot == "hrp2-small" for t in suite.tasks())
    (tmp_path / "c.yaml").write_text(yaml.safe_dump({**raw, "robot": "hrp3"}))
    with pytest.raises(ConfigError, match=r"c.yaml: robot: unknown robot 'hrp3'"):
        load_suite(tmp_path / "c.yaml")


def test_walking_metrics_use_the_roles(small):
    """The walking primitive's figures read the knee, shoulders and waist through joint_roles."""
    from natmo.primitives.walking import (
        DEFAULT_MOMENTUM_VARS,
        WalkingParams,
        walking_metrics,
        walking_step,
        with_params,
    )
    from natmo.robot.roles import resolve_roles

    assert "CHEST_JOINT0" not in DEFAULT_MOMENTUM_VARS
    assert resolve_roles(small, DEFAULT_MOMENTUM_VARS)[2:] == (
        "CHEST_JOINT0",
        "RARM_JOINT0",
        "RARM_JOINT3",
        "LARM_JOINT0",
        "LARM_JOINT3",
    )
    step = walking_step(small, side="left", params=with_params(WalkingParams(), via_points=7), optimize=False)
    m = walking_metrics(small, step)
    knee = np.degrees(step.result.q[:, 7 + small.joint_index("RLEG_JOINT3")])
    assert m["knee_mean_deg"] == pytest.approx(knee.mean()) and m["knee_mean_deg"] > 10


def test_gymnasium_env_takes_the_robot(small):
    import gymnasium

    import natmo.envs  # noqa: F401 -- registers the environments

    env = gymnasium.make("natmo/FlatWalk-v0", robot="hrp2-small")
    env.reset(seed=0)
    assert env.unwrapped.robot.model_hash == small.model_hash
    assert float(env.unwrapped.model.body_subtreemass[0]) == pytest.approx(small.mass)
    env.close()


def test_validate_and_retime_load_the_robot_the_plan_names(tmp_path, capsys):
    from natmo.cli import main
    from natmo.envs import plans

    plan = plans.stand_plan(Robot.load("hrp2-small"), load_terrain("flat"), duration=0.5)
    assert plan.robot == "hrp2-small"
    path = plan.save(tmp_path / "stand.json")
    assert main(["retime", str(path), "--out", str(tmp_path / "r.json")]) == 0  # no --robot: the Plan's
    assert Plan.load(tmp_path / "r.json").robot_hash == Robot.load("hrp2-small").model_hash
    assert main(["retime", str(path), "--robot", "hrp2", "--out", str(tmp_path / "x.json")]) == 2
    assert "made for robot model" in capsys.readouterr().err
