"""Consecutive steps timed as one (natmo.world.pace_join.time_optimal_joined, natmo.world.pace_blend,
PaceOptions.join): known answers at a junction, a corner that stops, the blend that rounds one, and a
joined Plan that keeps its checks and executes."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from natmo.errors import ConfigError
from natmo.robot.contacts import Stance, make_contact
from natmo.world.pace import PaceLimits, time_optimal
from natmo.world.pace_blend import blend_junction
from natmo.world.pace_join import MAX_TURN, junction_turn, time_optimal_joined
from natmo.world.pacing import PaceOptions, time_plan

LIMITS = PaceLimits(accel_cap=20.0, grid_step=0.01)


@pytest.fixture(scope="module")
def standing(robot):
    q = robot.posture("half_sitting")
    return q, Stance([make_contact(robot, n, q=q) for n in ("left_foot", "right_foot")])


def _head(robot, q, yaw, pitch) -> np.ndarray:
    """The head moving through the (yaw, pitch) points given [rad], everything else still."""
    path = np.repeat(q[None], len(yaw), axis=0)
    path[:, 7 + robot.joint_index("HEAD_JOINT0")] = yaw
    path[:, 7 + robot.joint_index("HEAD_JOINT1")] = pitch
    return path


def test_two_paths_along_one_line_pass_their_junction_at_the_velocity_limit(robot, standing):
    """A 1 rad head turn cut in two halves: the joined timing is the whole path's trapezoid, length / v
    + v / a, and it crosses the junction (at 0.5 rad, mid-cruise) at the velocity limit v."""
    q, stance = standing
    v = robot.velocity_limit[robot.joint_index("HEAD_JOINT0")]  # 2 rad/s
    yaw = np.linspace(-0.5, 0.5, 41)
    path = _head(robot, q, yaw, np.zeros(41))
    joined = time_optimal_joined(robot, [path[:21], path[20:]], [stance, stance], limits=LIMITS)
    assert sum(p.duration for p in joined.parts) == pytest.approx(1.0 / v + v / 20.0, rel=0.01)
    assert joined.speeds[0] == pytest.approx(v, rel=0.01)  # the path's chord length is the head's angle
    assert joined.junctions[0] == "velocity of HEAD_JOINT0"
    whole = time_optimal(robot, path, stance, limits=LIMITS)
    assert joined.parts[0].duration == pytest.approx(whole.times[20], rel=1e-6)
    # at comfort 0.8 every speed is 0.8 of it, every stamp divided by 0.8
    slow = time_optimal_joined(robot, [path[:21], path[20:]], [stance, stance], comfort=0.8, limits=LIMITS)
    assert slow.speeds[0] == pytest.approx(0.8 * v, rel=0.01)
    assert slow.parts[1].duration == pytest.approx(joined.parts[1].duration / 0.8, rel=1e-9)


def test_a_corner_between_two_paths_stops_the_profile_there(robot, standing):
    """The head yaws 0.5 rad, then pitches 0.5 rad: a 90 deg corner, passed at rest; each half is then
    its own rest-to-rest profile (0.5 / 2 + 2 / 20 = 0.35 s)."""
    q, stance = standing
    n = 21
    first = _head(robot, q, np.linspace(0.0, 0.5, n), np.zeros(n))
    second = _head(robot, q, np.full(n, 0.5), np.linspace(0.0, 0.5, n))
    assert junction_turn(robot, first, second) == pytest.approx(90.0, abs=1e-6)
    joined = time_optimal_joined(robot, [first, second], [stance, stance], limits=LIMITS)
    assert joined.speeds == (0.0,) and "corner of 90 deg" in joined.junctions[0]
    for part, path in zip(joined.parts, (first, second), strict=True):
        assert part.duration == pytest.approx(time_optimal(robot, path, stance, limits=LIMITS).duration, rel=1e-9)
        assert part.duration == pytest.approx(0.5 / 2.0 + 2.0 / 20.0, rel=0.01)


def test_the_blend_rounds_the_corner_and_the_junction_is_then_passed_at_speed(robot, standing):
    q, stance = standing
    n = 21
    first = _head(robot, q, np.linspace(0.0, 0.5, n), np.zeros(n))
    second = _head(robot, q, np.full(n, 0.5), np.linspace(0.0, 0.5, n))
    for inside in ("second", "first"):
        blend = blend_junction(robot, first, second, stance, lambda _q: True, inside=inside)
        assert blend.tail > 0 and blend.head > 0 and blend.reason == ""
        assert np.array_equal(blend.first[0], first[0]) and np.array_equal(blend.second[-1], second[-1])  # ends kept
        assert np.allclose(blend.first[-1], blend.second[0])  # the steps still meet
        if inside == "second":  # the first path shortened, ending on its own configuration
            assert np.array_equal(blend.first, first[: len(first) - blend.tail])
        else:  # the second path starts on its own configuration
            assert np.array_equal(blend.second, second[blend.head :])
        assert junction_turn(robot, blend.first, blend.second) < MAX_TURN  # no corner left at the junction
        joined = time_optimal_joined(robot, [blend.first, blend.second], [stance, stance], limits=LIMITS)
        assert joined.speeds[0] > 0.5
        corner = time_optimal_joined(robot, [first, second], [stance, stance], limits=LIMITS)
        assert sum(p.duration for p in joined.parts) < sum(p.duration for p in corner.parts)
    # a stance that holds none of the configurations beside the junction: no blend, the paths as they were
    none = blend_junction(robot, first, second, stance, lambda _q: False)
    assert none.tail == 0 and np.array_equal(none.first, first) and "does not hold" in none.reason


def test_paths_that_do_not_meet_and_a_bad_join_are_refused(robot, standing):
    q, stance = standing
    a = _head(robot, q, np.linspace(0.0, 0.2, 5), np.zeros(5))
    b = _head(robot, q, np.linspace(0.3, 0.5, 5), np.zeros(5))
    with pytest.raises(ConfigError, match="does not start where path 0 ends"):
        time_optimal_joined(robot, [a, b], [stance, stance])
    with pytest.raises(ConfigError, match="join must be one of"):
        PaceOptions(join="always")
    assert PaceOptions().join == "none"  # rest to rest unless asked


@pytest.fixture(scope="module")
def step_plan(robot, flat):
    from natmo.envs import plans

    return plans.foot_step_plan(robot, flat)


def test_a_weight_shift_and_its_swing_timed_as_one_keep_the_plans_checks_and_execute(robot, step_plan):
    from natmo.envs import validate
    from natmo.envs.control import step_trajectories
    from natmo.planner.verify import verify_plan

    apart = time_plan(step_plan, robot, options=PaceOptions(join="none"))  # the law before: rest at each boundary
    assert all(s.stats.end_speed == 0.0 and s.stats.hold > 0 for s in apart.steps)
    joined = time_plan(step_plan, robot, options=PaceOptions(join="swing"))
    assert time_plan(step_plan, robot).duration == pytest.approx(apart.duration)  # the default: apart
    shift, swing = joined.steps
    assert shift.stats.end_speed > 0 and shift.stats.hold == 0.0  # no stop, no hold at the junction
    assert swing.stats.end_speed == 0.0 and swing.stats.hold == pytest.approx(apart.steps[1].stats.hold)
    assert "into step 1 at path speed" in shift.stats.binding and "from step 0" in swing.stats.binding
    assert [s.change for s in joined.steps] == [s.change for s in step_plan.steps]  # contacts and changes kept
    assert [s.contacts.keys() for s in joined.steps] == [s.contacts.keys() for s in step_plan.steps]
    assert np.array_equal(shift.path[-1], swing.path[0])
    assert joined.duration < apart.duration
    assert verify_plan(joined, robot) == []  # every configuration on its stance, valid, balanced
    # the reference: the velocity continuous and nonzero across the boundary (each step in its own coordinates)
    refs = step_trajectories(robot, joined.steps)
    end, start = refs[0](refs[0].duration), refs[1](0.0)
    assert np.allclose(end.q, start.q) and np.abs(end.v).max() > 0.1
    v_end = pin.dDifference(robot.model, shift.path[0], shift.path[-1], pin.ARG1)
    assert np.allclose(np.linalg.solve(v_end, end.v), start.v, atol=1e-9)  # the same velocity at the boundary
    before = refs[0](refs[0].duration - 1e-3)  # no jump: the velocity just before is the velocity there
    assert np.abs(before.v - end.v).max() < 0.05 * np.abs(end.v).max()
    assert np.abs(refs[1](refs[1].duration).v).max() == 0.0  # at rest at the end of the run
    # the joined Plan, executed in physics
    rep = validate(joined, robot=robot, print_report=False)
    assert rep.success, rep.failures
    assert rep.steps[1].contact_made is True


def test_the_planned_velocity_at_a_joined_boundary_is_the_motions_not_rest(robot, standing):
    """A head turning at a constant 1 rad/s, cut in two steps: the finite-difference velocity at the cut is
    1 rad/s on both sides when the motion passes it (a step at rest there: 0)."""
    from natmo.world.measures import path_derivatives

    q, _ = standing
    j = 6 + robot.joint_index("HEAD_JOINT0")
    path = _head(robot, q, np.linspace(0.0, 0.4, 9), np.zeros(9))
    t = np.linspace(0.0, 0.4, 9)
    first, second = (path[:5], t[:5]), (path[4:], t[4:] - t[4])
    v_rest, _ = path_derivatives(robot, *first)
    assert v_rest[-1, j] == 0.0
    v1, a1 = path_derivatives(robot, *first, after=(second[0][1:3], first[1][-1] + second[1][1:3]))
    v2, a2 = path_derivatives(robot, *second, before=(first[0][-3:-1], first[1][-3:-1] - first[1][-1]))
    assert v1[-1, j] == pytest.approx(1.0) and v2[0, j] == pytest.approx(1.0) and v1[2, j] == pytest.approx(1.0)
    assert np.allclose(a1[2:, j], 0.0, atol=1e-9) and np.allclose(a2[:-2, j], 0.0, atol=1e-9)  # no braking at the cut
