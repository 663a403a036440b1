"""Validation of Plans in physics: hand-made Plans that hold up, infeasible ones that fail, refusals."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from natmo.cli import main
from natmo.envs import plans
from natmo.envs.config import SimulatorConfig
from natmo.envs.control import Trajectory
from natmo.envs.render import rendering_available
from natmo.envs.validation import ValidateOptions, validate
from natmo.errors import ConfigError, LibraryError
from natmo.world.plan import Plan
from natmo.world.terrain import load_terrain


@pytest.fixture(scope="module")
def step_plan(robot, flat):
    return plans.foot_step_plan(robot, flat)


def test_a_foot_step_holds_up_in_physics(robot, step_plan):
    rep = validate(step_plan, robot=robot, print_report=False)
    assert rep.success, rep.failures
    assert [s.contact_made for s in rep.steps[:2]] == [None, True]  # remove, then add of the right foot
    assert max(rep.tracking_error) < 0.02  # rad
    assert rep.foot_slip < 0.005  # m
    assert all(p <= lim + 1e-9 for p, lim in rep.peak_torques.values())
    assert 0 < max(s.peak_torque_ratio for s in rep.steps) < 1
    assert rep.simulated_time == pytest.approx(step_plan.duration + 0.5, abs=0.01)
    # the swing foot really moved forward in physics (not a replay): 10 cm
    start = robot.frame_placement(step_plan.steps[0].path[0], "r_sole").translation
    assert rep.final_positions["right_foot"][0] - start[0] == pytest.approx(0.10, abs=0.01)
    assert "SUCCESS" in str(rep)


def test_a_hand_reaches_a_rung_and_grasps(robot, ladder):
    plan = plans.reach_grasp_plan(robot, ladder, rung=2)
    rep = validate(plan, robot=robot, print_report=False)
    assert rep.success, rep.failures
    assert rep.steps[0].contact_made is True  # the weld switched on within tolerance
    assert rep.steps[1].max_grasp_force > 1.0  # and carried load while held


def test_a_com_outside_the_feet_falls(robot, flat):
    plan = plans.com_shift_plan(robot, flat, fraction=2.5)  # kinematically valid, dynamically not
    rep = validate(plan, robot=robot, print_report=False)
    assert not rep.success and rep.fell
    assert any("fell during step" in f for f in rep.failures)


def test_a_climb_that_does_not_happen_is_reported(robot, ladder):
    """A plan that claims the right foot on rung 0 while its motion only lifts it 4 cm."""
    plan = plans.foot_step_plan(robot, ladder, forward=0.0)
    rung_top = ladder.ladder.rungs[0].top_pose()
    last = plan.steps[-1]
    claimed = dataclasses.replace(last.change, pose=rung_top.copy(), target="rung 0")
    plan.steps[-1] = dataclasses.replace(last, change=claimed)
    rep = validate(plan, robot=robot, print_report=False)
    assert not rep.success
    assert rep.steps[1].contact_made is False
    assert any("planned contact not made" in f for f in rep.failures)
    assert any("the base rose" in f for f in rep.failures)
    assert rep.climb_required > 0.1


def test_a_hand_made_one_rung_climb_completes(robot, ladder):
    """Both hands on rung 3, both feet onto rung 0, executed by the whole-body controller."""
    plan = plans.climb_rung_plan(robot, ladder)
    rep = validate(plan, robot=robot, print_report=False)
    assert rep.success, rep.failures
    assert rep.climb_required == pytest.approx(ladder.ladder.rungs[0].height + ladder.ladder.rungs[0].radius, abs=1e-6)
    assert rep.base_rise >= rep.climb_required - 0.05  # the base really rose by the rung's height
    assert [s.contact_made for s in rep.steps[:6]] == [True, True, None, True, None, True]
    assert all(s.grasp_margin > 0 for s in rep.steps[1:])  # every grasp within its bounds
    assert rep.foot_slip < 0.02


def test_the_hand_made_climb_keeps_its_legs_off_the_next_rung(robot, ladder):
    """The Plan's configurations, put into the MuJoCo scene, touch the ladder with the soles only."""
    import mujoco

    from natmo.envs.ladder import LadderClimbEnv

    plan = plans.climb_rung_plan(robot, ladder)
    env = LadderClimbEnv(robot=robot, terrain=ladder, simulator=SimulatorConfig(reset_noise_scale=0.0))
    m, d = env.model, env.data
    worst = 0.0
    for step in plan.steps:
        for q in step.path[::2]:
            robot.to_mujoco(q, d)
            mujoco.mj_forward(m, d)
            for c in d.contact[: d.ncon]:
                g0, g1 = int(c.geom[0]), int(c.geom[1])
                robot_terrain = env.sim.robot_geoms[g0] != env.sim.robot_geoms[g1]
                if robot_terrain and env.sim.foot_of_geom(g0) is None and env.sim.foot_of_geom(g1) is None:
                    worst = min(worst, float(c.dist))
    env.close()
    assert worst > -0.002  # m: no penetration of the ladder or the floor


def test_plans_for_another_robot_or_terrain_are_refused(robot, step_plan, ladder, tmp_path):
    other = dataclasses.replace(step_plan, robot_hash="0123456789abcdef")
    with pytest.raises(LibraryError, match="robot model '0123456789abcdef'"):
        validate(other, robot=robot, print_report=False)
    path = other.save(tmp_path / "other_robot.json")
    with pytest.raises(LibraryError, match="made for robot model"):
        validate(path, robot=robot, print_report=False)
    with pytest.raises(LibraryError, match="terrain"):
        validate(step_plan, robot=robot, terrain=ladder, print_report=False)
    path = step_plan.save(tmp_path / "flat.json")
    with pytest.raises(LibraryError, match="terrain"):
        validate(path, robot=robot, terrain=load_terrain("ladder", seed=1), print_report=False)
    with pytest.raises(ConfigError, match="expected a Plan"):
        validate({"steps": []}, robot=robot, print_report=False)


def test_cli_validate(robot, step_plan, ladder, tmp_path, capsys):
    path = step_plan.save(tmp_path / "step.json")
    assert main(["validate", str(path), "--settle", "0.2"]) == 0
    assert "validation: SUCCESS" in capsys.readouterr().out
    bad = plans.com_shift_plan(robot, load_terrain("flat"), fraction=2.5).save(tmp_path / "bad.json")
    assert main(["validate", str(bad)]) == 1
    assert "validation: FAILED" in capsys.readouterr().out
    dataclasses.replace(step_plan, robot_hash="0123456789abcdef").save(tmp_path / "other.json")
    assert main(["validate", str(tmp_path / "other.json")]) == 2
    assert "made for robot model" in capsys.readouterr().err
    assert main(["validate", str(path), "--terrain", "ladder", "--seed", "1"]) == 2
    assert "planned on terrain" in capsys.readouterr().err


def test_trajectory_interpolates_through_the_samples(robot, step_plan):
    s = step_plan.steps[1]
    traj = Trajectory(robot, s.times, s.path)
    for i in (0, 10, len(s.times) - 1):
        assert np.allclose(traj(s.times[i]).q, s.path[i], atol=1e-9)
    assert np.allclose(traj(0.0).v, 0.0) and np.allclose(traj(s.times[-1]).v, 0.0)
    with pytest.raises(ConfigError, match="strictly increasing"):
        Trajectory(robot, s.times[::-1], s.path)


def test_video_is_written_where_rendering_is_available(robot, flat, tmp_path):
    ok, why = rendering_available()
    if not ok:
        pytest.skip(f"no OpenGL backend: {why}")
    plan = plans.stand_plan(robot, flat, duration=0.4)
    rep = validate(
        plan, robot=robot, video=tmp_path / "stand.mp4", width=160, height=120, settle=0.0, print_report=False
    )
    assert rep.success and rep.video is not None and rep.video.stat().st_size > 1000
    import imageio.v2 as imageio

    frames = imageio.mimread(rep.video)
    assert len(frames) >= 8 and frames[0].shape[:2] == (120, 160)


def test_plan_file_round_trip_keeps_the_terrain(robot, ladder, tmp_path):
    plan = plans.reach_grasp_plan(robot, ladder)
    path = plan.save(tmp_path / "reach.json")
    loaded = Plan.load(path, robot=robot, terrain=ladder)
    assert loaded.terrain_fingerprint == ladder.fingerprint


def test_natmo_envs_validate_is_the_function_even_after_its_module_is_imported():
    import natmo.envs
    import natmo.envs.validation  # noqa: F401 -- importing the module must not shadow the function

    assert callable(natmo.envs.validate) and natmo.envs.validate is validate


def test_options_and_keywords_are_the_same_settings(robot, flat):
    plan = plans.stand_plan(robot, flat, duration=0.4)
    by_options = validate(plan, robot=robot, options=ValidateOptions(settle=0.1, ramp=0.1), print_report=False)
    by_keywords = validate(plan, robot=robot, settle=0.1, ramp=0.1, print_report=False)
    a, b = by_options.to_dict(), by_keywords.to_dict()
    for d in (a, b):
        del d["wall_time"], d["real_time_factor"]
    assert a == b and by_options.success
    assert by_options.simulated_time == pytest.approx(0.5, abs=0.003)
    # keywords override the options
    longer = validate(plan, robot=robot, options=ValidateOptions(settle=0.3), settle=0.0, print_report=False)
    assert longer.simulated_time == pytest.approx(0.4, abs=0.003) and len(longer.steps) == len(plan.steps)
    with pytest.raises(TypeError, match="unexpected keyword argument.*'setle'"):
        validate(plan, robot=robot, setle=0.1, print_report=False)
    with pytest.raises(ConfigError, match="options must be a ValidateOptions"):
        validate(plan, robot=robot, options={"settle": 0.1}, print_report=False)
    with pytest.raises(ConfigError, match="ramp must be a number > 0"):
        validate(plan, robot=robot, options=ValidateOptions(ramp=0.0), print_report=False)
    for name in ("fps", "width", "height"):  # refused before any frame is drawn (fps 0 divided by zero)
        with pytest.raises(ConfigError, match=f"validate: {name}"):
            validate(plan, robot=robot, print_report=False, **{name: 0})
