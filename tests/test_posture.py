"""Instantaneous posture optimization: the walking step (Fig. 7) and the climbing primitives (Fig. 8).

The walking figures are asserted against the same step without the objectives (com_z held at the
half-sitting height, the momentum set at nominal): knees straighter, arms swinging, |L| lower. The
tests use fewer via points than the library (30 instead of 70) to stay fast.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from natmo.errors import ConfigError, InfeasibleError
from natmo.primitives.climbing import (
    CLIMB_ORDER,
    ClimbingParams,
    check_feasibility,
    climbing_step,
    cycle_configurations,
)
from natmo.primitives.posture import ViaPoint, optimize_postures
from natmo.primitives.walking import WalkingParams, walking_metrics, walking_step, walking_via_points
from natmo.world.terrain import load_terrain

N_VIA = 30


@pytest.fixture(scope="module")
def walk_pair(robot):
    params = WalkingParams(via_points=N_VIA)
    opt = walking_step(robot, side="left", params=params)
    base = walking_step(robot, side="left", params=params, optimize=False)
    return opt, base, walking_metrics(robot, opt), walking_metrics(robot, base)


def test_walking_step_solves_every_via_point(walk_pair):
    opt, base, _, _ = walk_pair
    assert opt.result.success, opt.result.failures
    assert base.result.success, base.result.failures
    assert opt.result.q.shape == (N_VIA, 37)
    # quasi-static step: every via point could be held at rest (friction, CoP and torque limits)
    assert walking_metrics(opt.via_points[0].coords.robot, opt)["min_static_margin"] >= 0.0


def test_walking_step_stretches_the_knees(walk_pair):
    _, _, m_opt, m_base = walk_pair
    # half sitting bends the knees 50 deg; torque minimization over z_c straightens the stance leg
    assert m_base["knee_mean_deg"] > 40.0
    assert m_opt["knee_mean_deg"] < m_base["knee_mean_deg"] - 15.0
    assert m_opt["com_z_mean"] > m_base["com_z_mean"] + 0.02
    assert m_opt["torque_integral"] < 0.8 * m_base["torque_integral"]


def test_walking_step_swings_the_arms_and_lowers_L(walk_pair):
    _, _, m_opt, m_base = walk_pair
    assert m_base["arm_swing_right_deg"] == pytest.approx(0.0, abs=1e-6)
    assert max(m_opt["arm_swing_right_deg"], m_opt["arm_swing_left_deg"]) > 2.0
    assert m_opt["waist_yaw_ptp_deg"] > 1.0
    assert m_opt["L_peak"] < 0.2 * m_base["L_peak"]
    assert m_opt["L_mean"] < 0.2 * m_base["L_mean"]


def test_walking_step_keeps_the_feet(robot, walk_pair):
    opt, _, _, _ = walk_pair
    for vp, q in zip(opt.via_points, opt.result.q, strict=True):
        assert np.max(np.abs(vp.stance.error(robot.configuration(q)))) < 1e-6
        assert np.all(q[7:] >= robot.lower - 1e-9) and np.all(q[7:] <= robot.upper + 1e-9)
    swing = robot.frame_placement(opt.result.q[-1], "l_sole").translation
    start = robot.frame_placement(opt.result.q[0], "l_sole").translation
    assert swing[0] - start[0] == pytest.approx(0.25, abs=1e-6)


def test_right_step_mirrors_left(robot):
    params = WalkingParams(via_points=12)
    right = walking_step(robot, side="right", params=params)
    assert right.result.success
    assert right.stance_foot == "left_foot" and right.swing_foot == "right_foot"


@pytest.fixture(scope="module")
def ladder():
    return load_terrain("ladder", offsets=np.zeros(len(load_terrain("ladder").ladder.rungs))).ladder


@pytest.mark.parametrize("limb", CLIMB_ORDER)
def test_climbing_primitive_feasible_at_every_via_point(robot, ladder, limb):
    step = climbing_step(robot, ladder, limb=limb, params=ClimbingParams(via_points=12))
    assert step.result.success, step.result.failures
    f = check_feasibility(robot, step)
    assert f["min_margin"] >= 0.0
    assert f["end_margin"] >= 0.0
    assert f["max_contact_error"] < 1e-6
    assert f["max_limit_violation"] == 0.0
    # the moving limb really moved up one rung (rung spacing 0.3 m)
    frame = robot.contact_spec(limb).frame
    dz = robot.frame_placement(step.result.q[-1], frame).translation[2] - step.start_stance[limb].pose.translation[2]
    assert dz == pytest.approx(ladder.spacing, abs=1e-6)


def test_climbing_cycle_chains_one_rung_up(robot, ladder):
    cycle = cycle_configurations(robot, ladder, params=ClimbingParams())
    first, last = cycle[0][0], cycle[-1][0]
    lower, upper = ladder.rungs[0].center, ladder.rungs[1].center
    for name in first.names:
        shift = last[name].pose.translation - first[name].pose.translation
        np.testing.assert_allclose(shift, upper - lower, atol=1e-9)


def test_unknown_coordinate_name_is_a_config_error(robot):
    vps, q0, _ = walking_via_points(robot, side="left", params=WalkingParams(via_points=5))
    with pytest.raises(ConfigError, match="com_w"):
        optimize_postures(robot, vps, q_init=q0, torque_vars=["com_w"])


def test_no_via_points_is_a_config_error(robot):
    with pytest.raises(ConfigError, match="at least one"):
        optimize_postures(robot, [], q_init=robot.posture("half_sitting"))
    with pytest.raises(ConfigError, match="via_points"):
        WalkingParams(via_points=0)


def test_target_out_of_reach_is_reported(robot):
    vps, q0, _ = walking_via_points(robot, side="left", params=WalkingParams(via_points=5))
    vp = vps[2]
    eta = vp.targets.copy()
    eta[vp.coords.indices(["com_z"])] = 2.0  # the CoM 2 m up: out of reach
    bad = [*vps[:2], ViaPoint(vp.time, vp.stance, vp.coords, eta, vp.phase), *vps[3:]]
    res = optimize_postures(robot, bad, q_init=q0)
    assert not res.success
    assert res.failures[0][0] == 2 and "out of reach" in res.failures[0][1]
    with pytest.raises(InfeasibleError):  # a stride the legs cannot make: the start stance is unreachable
        walking_step(robot, side="left", params=WalkingParams(via_points=5, stride=2.0))


@pytest.fixture(scope="module")
def stair_up(robot):
    """The shipped step up a flight (``stair_up_left``), with fewer via points."""
    from dataclasses import replace

    from natmo.primitives.spec import builtin_specs, load_spec

    spec = load_spec(next(p for p in builtin_specs() if p.stem == "stair_up_left"), robot=robot)
    params = replace(spec.walking_params(), via_points=N_VIA)
    return params, walking_step(robot, side="left", params=params)


def test_a_step_up_a_flight_climbs_a_riser_per_step_balanced(robot, stair_up):
    params, step = stair_up
    assert step.result.success, step.result.failures
    assert walking_metrics(robot, step)["min_static_margin"] >= 0.0
    for vp, q in zip(step.via_points, step.result.q, strict=True):
        assert np.max(np.abs(vp.stance.error(robot.configuration(q)))) < 1e-6
    q0, q1 = step.result.q[0], step.result.q[-1]
    stance = step.anchor_pose.translation
    start, end = (robot.frame_placement(q, "l_sole").translation - stance for q in (q0, q1))
    # from a riser below and half a stride behind the stance foot to a riser above, half a stride ahead
    np.testing.assert_allclose([start[0], start[2]], [-params.stride / 2, -params.rise], atol=1e-6)
    np.testing.assert_allclose([end[0], end[2]], [params.stride / 2, params.rise], atol=1e-6)
    # the CoM rises by one riser over the step (the torque solve moves it within its bounds)
    assert robot.com(q1)[2] - robot.com(q0)[2] == pytest.approx(params.rise, abs=0.03)


def test_a_step_up_keeps_the_sole_above_every_tread_it_passes(robot, stair_up):
    params, step = stair_up
    run = params.stride / 2
    stance = step.anchor_pose.translation

    def tread(x):  # the treads of a flight of run ``run``, the stance foot at the middle of its own
        return params.rise * np.floor((x + run / 2) / run)

    foot = next(c for c in step.via_points[0].stance.contacts if c.name == "left_foot")
    lowest = np.inf
    for vp, q in zip(step.via_points, step.result.q, strict=True):
        if vp.phase != "single_support":
            continue
        sole = robot.frame_placement(q, "l_sole")
        for x, y in foot.corners:
            p = sole.act(np.array([x, y, 0.0])) - stance
            lowest = min(lowest, p[2] - tread(p[0]))
    assert lowest >= -1e-6  # no corner of the sole inside a tread (touching the start and end ones)


def test_steps_up_down_and_turning_parameters_are_checked(robot):
    with pytest.raises(ConfigError, match="rise must be within"):
        WalkingParams(rise=0.5)
    with pytest.raises(ConfigError, match="turn must be within"):
        WalkingParams(turn=-1.0)
    with pytest.raises(ConfigError, match="com_reach must be >= 0"):
        WalkingParams(com_reach=-0.1)
    assert WalkingParams(rise=0.1).start_height == -0.1
    assert WalkingParams(rise=0.1, start_rise=0.0).start_height == 0.0


def test_a_turning_step_turns_the_swing_foot_and_the_body(robot):
    turn = 0.3
    step = walking_step(robot, side="left", params=WalkingParams(via_points=12, turn=turn))
    assert step.result.success, step.result.failures
    yaw = [float(np.arctan2(*robot.frame_placement(q, "l_sole").rotation[[1, 0], 0])) for q in step.result.q[[0, -1]]]
    assert yaw == pytest.approx([-turn, turn], abs=1e-6)
    base = [float(np.arctan2(*pin.XYZQUATToSE3(q[:7]).rotation[[1, 0], 0])) for q in step.result.q[[0, -1]]]
    assert base[1] - base[0] == pytest.approx(turn, abs=0.05)
