"""The posture that costs least to hold (natmo.robot.holding) and the climbing moves' ends built on it."""

from __future__ import annotations

import numpy as np
import pytest

from natmo.primitives.climbing import ClimbingParams, move_configurations
from natmo.primitives.library import climbing_terrain
from natmo.primitives.spec import builtin_specs, load_spec
from natmo.robot import ContactDynamics, Equilibrium, Robot, Stance
from natmo.robot.holding import contact_error, lowest_torque_posture, static_torque_sq


@pytest.fixture(scope="module")
def robot():
    return Robot.load("hrp2")


@pytest.fixture(scope="module")
def crouch(robot):
    """Standing on both feet with the knees bent 80 deg (the soles kept flat, the base lowered)."""
    from natmo.robot import project

    q = robot.posture("half_sitting")
    stance = Stance.from_configuration(robot, q, ["left_foot", "right_foot"])
    qc = q.copy()
    for side in ("R", "L"):
        qc[7 + robot.joint_index(f"{side}LEG_JOINT3")] = np.radians(80.0)
        qc[7 + robot.joint_index(f"{side}LEG_JOINT2")] = -np.radians(40.0)
        qc[7 + robot.joint_index(f"{side}LEG_JOINT4")] = -np.radians(40.0)
    qc[2] -= 0.1
    return stance, project(robot, qc, stance, max_iter=200).q


def test_static_torque_is_the_contact_inverse_dynamics_at_rest(robot, crouch):
    stance, q = crouch
    z = np.zeros(robot.nv)
    tau = ContactDynamics(robot, stance).inverse_dynamics(q, z, z).tau
    assert static_torque_sq(robot, q, stance) == pytest.approx(float(tau @ tau), rel=1e-9)
    # bent knees cost more to hold than half sitting's
    assert static_torque_sq(robot, q, stance) > 2.0 * static_torque_sq(robot, robot.posture("half_sitting"), stance)


def test_a_crouch_is_raised_toward_straighter_knees_at_lower_torque(robot, crouch):
    stance, q = crouch
    eq = Equilibrium(robot, stance)
    best, cost = lowest_torque_posture(robot, q, stance, accept=lambda c: eq.check(c).margin >= 0.0)
    assert best is not None
    assert contact_error(robot, best, stance) < 1e-6  # in the stance
    assert cost == pytest.approx(static_torque_sq(robot, best, stance))
    assert cost < 0.5 * static_torque_sq(robot, q, stance)
    knee = 7 + robot.joint_index("RLEG_JOINT3")
    assert best[knee] < q[knee] - np.radians(10.0)
    assert robot.com(best)[2] > robot.com(q)[2] + 0.02


def test_the_search_keeps_to_what_the_caller_accepts(robot, crouch):
    stance, q = crouch
    z0 = robot.com(q)[2]
    low = lambda c: robot.com(c)[2] <= z0 + 1e-3  # noqa: E731  nothing higher than the crouch
    best, cost = lowest_torque_posture(robot, q, stance, accept=low)
    assert best is not None and robot.com(best)[2] <= z0 + 1e-3
    assert lowest_torque_posture(robot, q, stance, accept=lambda c: False) == (None, float("inf"))


@pytest.fixture(scope="module")
def move(robot):
    spec = load_spec(next(p for p in builtin_specs() if p.stem == "ladder_right_hand_up"), robot=robot)
    terrain, _ = climbing_terrain(spec)
    return spec, terrain


def test_a_hand_move_ends_near_where_it_started_and_holds_cheaper(robot, move):
    spec, terrain = move
    params = spec.climbing_params()
    st0, q0, st1, q1, _ = move_configurations(robot, terrain.ladder, limb="right_hand", params=params, terrain=terrain)
    plain = move_configurations(
        robot, terrain.ladder, limb="right_hand", params=ClimbingParams(**{**params.__dict__, "hold_torque": False}),
        terrain=terrain,
    )  # fmt: skip
    moving = st0.without("right_hand")
    # the ends cost less to hold on the three holding limbs than the first collision-free projections'
    assert static_torque_sq(robot, q0, moving) < 0.5 * static_torque_sq(robot, plain[1], moving)
    # the body stays where it started: the other joints change less than between the plain ends
    arm = robot.joint_indices("right_arm")
    others = 7 + np.setdiff1d(np.arange(robot.n_joints), arm)
    kept = np.abs(q1[others] - q0[others]).sum()
    assert kept < 0.5 * np.abs(plain[3][others] - plain[1][others]).sum()
    # both balanced on the three holding limbs within 80 % of their bounds
    eq = Equilibrium(robot, moving, bound_scale=0.8)
    assert min(eq.check(q0).margin, eq.check(q1).margin) >= 0.05


def test_a_climbing_move_from_its_cheapest_ends_costs_less_torque_through_the_move(robot, move):
    """The primitive's mean static tau^T tau over its via points (the three holding limbs'
    stance), built from the cheapest ends and from the first collision-free projections."""
    from dataclasses import replace

    from natmo.primitives.climbing import climbing_step

    spec, terrain = move
    params = spec.climbing_params()
    held = climbing_step(robot, terrain.ladder, limb="right_hand", params=params, terrain=terrain)
    plain = climbing_step(
        robot, terrain.ladder, limb="right_hand", params=replace(params, hold_torque=False), terrain=terrain
    )
    assert held.result.success and plain.result.success
    assert held.result.tau_sq.mean() < 0.5 * plain.result.tau_sq.mean()


def test_a_holding_arm_does_not_turn_about_itself_from_via_point_to_via_point(robot):
    """``ladder_left_hand_grasp``: the right hand holds its rung with the arm nearly straight while
    the left hand reaches its rung. L^T L alone is blind to the straight arm turning about its own
    axis (shoulder and wrist yaw counter-rotating), and the via points jumped between two such
    postures; with the joints' speed weighted beside it the arms travel less than 2.5x a straight
    line between the move's ends, and the move is timed shorter."""
    from dataclasses import replace

    from natmo.planner.step_planner import time_parameterize
    from natmo.primitives.climbing import climbing_step
    from natmo.world.measures import group_travel

    spec = load_spec(next(p for p in builtin_specs() if p.stem == "ladder_left_hand_grasp"), robot=robot)
    terrain, _ = climbing_terrain(spec)
    params = spec.climbing_params()
    assert params.joint_velocity_weight > 0
    steps = {
        w: climbing_step(robot, terrain.ladder, limb="left_hand", params=replace(params, joint_velocity_weight=w),
                         terrain=terrain)
        for w in (params.joint_velocity_weight, 0.0)
    }  # fmt: skip

    def ratio(step):
        q = step.result.q
        return group_travel(robot, q)["joint_travel_arms"] / group_travel(robot, q[[0, -1]])["joint_travel_arms"]

    weighted, plain = steps[params.joint_velocity_weight], steps[0.0]
    assert weighted.result.success and plain.result.success
    assert ratio(weighted) < 2.5 < 4.0 < ratio(plain)
    assert time_parameterize(robot, weighted.result.q)[-1] < 0.6 * time_parameterize(robot, plain.result.q)[-1]


@pytest.mark.parametrize("name", ["ladder_right_foot_up", "ladder_left_foot_up"])
def test_a_foot_moves_ends_cost_less_to_hold_where_the_body_may_lean(robot, name, monkeypatch):
    """A foot's move starts and ends in the cheapest hold over the CoM's height and the base's
    pitch toward the ladder (``HOLD_PITCHES``); with the base level alone, both ends cost more
    (measured: 8-10 % at the start of both up moves)."""
    import natmo.primitives.holds as holds

    spec = load_spec(next(p for p in builtin_specs() if p.stem == name), robot=robot)
    terrain, _ = climbing_terrain(spec)
    limb, params = spec.parameters["limb"], spec.climbing_params()
    assert len(holds.HOLD_PITCHES) > 1 and 0.0 in holds.HOLD_PITCHES
    costs = []
    for pitches in (holds.HOLD_PITCHES, (0.0,)):
        monkeypatch.setattr(holds, "HOLD_PITCHES", pitches)
        st0, q0, _, q1, _ = move_configurations(robot, terrain.ladder, limb=limb, params=params, terrain=terrain)
        moving = st0.without(limb)
        costs.append([static_torque_sq(robot, q, moving) for q in (q0, q1)])
    (lean0, lean1), (level0, level1) = costs
    assert lean0 < 0.97 * level0 and lean1 < 0.99 * level1
