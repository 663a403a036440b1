"""Trajectory optimization over via points (eqs. 7-9), the 1-DOF arm, reaching, and Table I."""

from __future__ import annotations

import numpy as np
import pytest

from natmo.errors import ConfigError
from natmo.primitives.arm1dof import optimize_arm
from natmo.primitives.reaching import compare_reaching, reaching_problem
from natmo.primitives.sensitivity import choose_coordinates, sensitivity_table
from natmo.primitives.trajopt import TrajectoryOptimizer, TrajectoryProblem
from natmo.primitives.viapoints import ViaPointTrajectory
from natmo.robot import Stance, coordinates_for


def test_via_point_spline_passes_through_its_points_at_rest_ends():
    traj = ViaPointTrajectory(2.0, 5, samples=401)
    via = np.random.default_rng(0).normal(size=(5, 3))
    e, ed, edd = traj.evaluate(via)
    on_via = np.searchsorted(traj.times, traj.via_times)
    assert np.allclose(e[on_via], via, atol=1e-12)
    assert np.allclose(ed[[0, -1]], 0.0, atol=1e-12)
    assert traj.acceleration_energy(via) == pytest.approx(float(traj.weights @ np.sum(edd**2, axis=1)), rel=1e-3)
    with pytest.raises(ConfigError, match="at least 2 via points"):
        ViaPointTrajectory(1.0, 1)
    with pytest.raises(ConfigError, match="duration must be > 0"):
        ViaPointTrajectory(0.0, 3)


def test_one_dof_arm_moves_straight_without_gravity_and_sags_with_it():
    free, grav = optimize_arm(gravity=False), optimize_arm(gravity=True)
    assert free.overshoot < 1e-6  # stays between 90 and 45 deg
    assert np.all(np.diff(free.theta) <= 1e-9)  # monotonic toward the goal
    assert grav.overshoot > np.radians(5)  # dips below 45 deg toward hanging down
    assert grav.lowest < np.radians(40)
    assert grav.cost > free.cost
    with pytest.raises(ConfigError, match="n_via must be >= 3"):
        optimize_arm(gravity=True, n_via=2)


@pytest.fixture(scope="module")
def reach(robot):
    return reaching_problem(robot, samples=8)


@pytest.mark.parametrize("objective", ["torque", "torque_gc", "joint_accel", "os_accel"])
def test_trajectory_gradient_matches_whole_problem_finite_differences(reach, objective):
    problem, q_end, _ = reach
    opt = TrajectoryOptimizer(problem, objective=objective)
    x0 = opt.initial_guess(q_end)
    rng = np.random.default_rng(1)
    lo = np.array([-np.inf if b[0] is None else b[0] for b in opt.bounds])
    hi = np.array([np.inf if b[1] is None else b[1] for b in opt.bounds])
    x = np.clip(x0 + rng.normal(scale=0.01, size=x0.size), lo + 1e-3, hi - 1e-3)
    grad = opt.evaluate(x).grad.copy()
    fd = np.empty_like(grad)
    h = 1e-6
    for i in range(len(x)):
        e = np.zeros_like(x)
        e[i] = h
        fd[i] = (opt.evaluate(x + e, gradient=False).cost - opt.evaluate(x - e, gradient=False).cost) / (2 * h)
    assert np.linalg.norm(grad - fd) < 0.01 * np.linalg.norm(fd)


def test_reaching_os_acceleration_twists_the_chest_least(robot):
    """Fig. 6: minimizing operational-space acceleration keeps the chest still and the hand straight."""
    out = compare_reaching(robot, objectives=("torque_gc", "os_accel"), maxiter=25, samples=8)
    (tq, m_tq), (os_, m_os) = out["torque_gc"], out["os_accel"]
    for res, m in ((tq, m_tq), (os_, m_os)):
        assert m.reached < 1e-6 and res.balanced and res.min_joint_margin > -1e-3
    assert m_os.chest_twist < 0.5 * m_tq.chest_twist
    assert m_os.hand_deviation < 0.5 * m_tq.hand_deviation
    # Each optimum is best under its own objective.
    assert os_.costs["os_accel"] < tq.costs["os_accel"]
    assert tq.costs["torque_gc"] < os_.costs["torque_gc"]


def test_trajectory_problem_refuses_bad_input(robot, reach):
    problem, _, _ = reach
    with pytest.raises(ConfigError, match="unknown objective 'jerk'"):
        TrajectoryOptimizer(problem, objective="jerk")
    with pytest.raises(ConfigError, match=r"end: unknown coordinate\(s\) \['hand_x'\]"):
        TrajectoryProblem(robot, problem.stance, problem.coords, problem.q0, {"hand_x": 0.3})
    with pytest.raises(ConfigError, match="fixed coordinates"):
        TrajectoryProblem(robot, problem.stance, problem.coords, problem.q0, {"com_x": 0.1})


def test_table1_the_vertical_cog_dominates_the_torque(robot, q_half, double_support):
    coords = coordinates_for(robot, double_support, arms="joints")
    table = sensitivity_table(robot, double_support, coords, q_half)
    tau = dict(zip(table.names, np.abs(table.torque), strict=True))
    assert max(tau, key=tau.get) == "com_z"
    # Symmetric posture: raising the CoG creates no roll or yaw momentum; turning the body only yaw.
    _, lx, ly, lz = table.column("com_z")
    assert abs(lx) < 1e-9 and abs(lz) < 1e-9 and abs(ly) > 0.1
    _, lx, ly, lz = table.column("body_yaw")
    assert abs(lz) > 10 * max(abs(lx), abs(ly))
    cands = [n for n in coords.names if n not in ("com_x", "com_y")]
    tau_choice, l_choice = choose_coordinates(table, candidates=cands)
    assert tau_choice.names == ("com_z",) and "com_z" not in l_choice.names
    assert {"body_roll", "body_pitch"} <= set(l_choice.names)
    with pytest.raises(ConfigError, match="unknown coordinate"):
        choose_coordinates(table, candidates=["waist"])
    with pytest.raises(ConfigError, match="must equal nv"):
        sensitivity_table(robot, Stance([double_support["left_foot"]]), coords, q_half)
