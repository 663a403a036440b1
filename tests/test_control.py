"""The whole-body controller (natmo.envs.wbc) in MuJoCo: standing postures, a planned walk, pushes,
model errors, the grasp rules and bad input."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from natmo.envs import plans
from natmo.envs.config import SimulatorConfig
from natmo.envs.validation import Push, validate
from natmo.envs.wbc import ContactLoad, WBCSettings, WholeBodyController
from natmo.errors import ConfigError
from natmo.robot import Stance
from natmo.world.plan import ContactChange, Plan, PlanStep


@pytest.fixture(scope="module")
def climb(robot, ladder):
    return plans.climb_rung_plan(robot, ladder)


def _hold(robot, terrain, contacts: dict, q, keep: str, duration: float = 2.0) -> Plan:
    """A one-step Plan holding configuration q in the given stance (the change re-adds a held contact)."""
    times = np.linspace(0.0, duration, 11)
    path = np.repeat(np.asarray(q)[None, :], len(times), axis=0)
    change = ContactChange("add", keep, contacts[keep], "hold")
    return Plan(robot.model_hash, terrain.to_dict(), [PlanStep(dict(contacts), change, path, times)], sampler="test")


def _assert_held(rep, *, slip=0.005, com=0.01):
    assert rep.success, rep.failures
    assert not rep.fell
    assert rep.foot_slip < slip
    assert rep.com_error < com
    assert all(s.qp_failures == 0 for s in rep.steps)


def test_wbc_holds_two_feet(robot, flat):
    q = robot.posture("half_sitting")
    st = Stance.from_configuration(robot, q, ["left_foot", "right_foot"])
    rep = validate(
        _hold(robot, flat, {c.name: c.pose for c in st.contacts}, q, "right_foot"), robot=robot, print_report=False
    )
    _assert_held(rep, slip=0.002, com=0.002)
    assert max(s.max_tilt_deg for s in rep.steps) < 1.0
    assert 0 < min(s.cop_margin for s in rep.steps) < 0.2  # CoP inside both soles


def test_wbc_holds_two_feet_and_two_hands(robot, ladder, climb):
    step = climb.steps[2]  # both hands on rung 3, both feet on the ground
    assert set(step.contacts) == {"left_foot", "right_foot", "right_hand", "left_hand"}
    rep = validate(_hold(robot, ladder, step.contacts, step.path[0], "right_hand"), robot=robot, print_report=False)
    _assert_held(rep)
    assert rep.steps[0].grasp_margin > 0 and rep.steps[0].max_grasp_force > 1.0  # the hands carry load, in bounds


def test_wbc_holds_one_foot_and_two_hands(robot, ladder, climb):
    step = climb.steps[3]  # the right foot in the air, above the ground on its way to rung 0
    assert set(step.contacts) == {"left_foot", "right_hand", "left_hand"}
    q = step.path[len(step.path) // 2]
    assert robot.frame_placement(q, "r_sole").translation[2] > 0.05
    rep = validate(_hold(robot, ladder, step.contacts, q, "left_hand"), robot=robot, print_report=False)
    _assert_held(rep, slip=0.01)  # measured 5 mm over 2.5 s
    assert rep.steps[0].grasp_margin > 0


def test_a_planned_flat_walk_completes_at_its_planned_timing(robot, flat):
    from natmo.planner import plan_sequence

    plan = plan_sequence(flat, robot=robot, sampler="primitive", seed=3)
    rep = validate(plan, robot=robot, print_report=False)
    assert rep.success, rep.failures
    adds = [s for s, p in zip(rep.steps, plan.steps, strict=False) if p.change.kind == "add"]
    assert adds and all(s.contact_made for s in adds)  # every foot placed and touching
    assert [s.duration for s in rep.steps[: len(plan.steps)]] == pytest.approx([p.duration for p in plan.steps])
    assert rep.foot_slip < 0.01 and rep.com_error < 0.05
    assert max(s.peak_torque_ratio for s in rep.steps) < 1.0
    # the robot really walked: both soles end near the planned final placements (not a replay)
    final = plan.steps[-1].change.pose.translation
    assert np.linalg.norm(np.asarray(rep.final_positions[plan.steps[-1].change.name]) - final) < 0.03


def test_standing_survives_a_push_and_a_large_one_topples_it(robot, flat):
    plan = plans.stand_plan(robot, flat, duration=2.0)
    ok = validate(plan, robot=robot, push=Push(0.5, (15.0, 0.0, 0.0), 0.1), print_report=False)
    assert ok.success, ok.failures
    assert ok.steps[0].max_com_error > 0.005  # the push did move the robot
    bad = validate(plan, robot=robot, push=Push(0.5, (200.0, 0.0, 0.0), 0.1), print_report=False)
    assert not bad.success and bad.fell


@pytest.mark.parametrize("scale, noise", [(1.2, 0.0), (0.8, 0.0), (1.0, 0.2)])
def test_a_foot_step_survives_link_mass_errors(robot, flat, scale, noise):
    plan = plans.foot_step_plan(robot, flat)
    rep = validate(plan, robot=robot, mass_scale=scale, mass_noise=noise, print_report=False)
    assert rep.success, rep.failures


def test_a_torque_weight_spreads_the_load_for_less_torque(robot, climb):
    step = climb.steps[2]  # both hands on rung 3, both feet on the ground: the load can be shared
    q = step.path[0]
    st = Stance.from_configuration(robot, q, list(step.contacts))
    z = np.zeros(robot.nv)
    out = {}
    for name, kw in (("default", {}), ("torque", {"torque_weight": 1.0}), ("weight", {"grasp_bound_scaling": False})):
        res = WholeBodyController(robot, settings=WBCSettings(**kw)).compute(
            q, z, q, z, z, [ContactLoad(c, 1.0) for c in st.contacts]
        )
        assert res.ok and np.abs(res.a).max() < 1e-3  # standing still either way
        moments = sum(np.abs(res.forces[h][3:]).sum() for h in ("left_hand", "right_hand"))
        out[name] = (float(res.tau @ res.tau), moments)
    assert out["torque"][0] < 0.85 * out["default"][0]  # measured 1369 against 1775 N^2 m^2
    # in units of their bounds the grasps' moments are dear; in units of the weight they are not
    assert out["default"][1] < 0.1 < 1.0 < out["weight"][1]


def test_the_planner_shares_the_load_as_the_controller_does(robot, ladder, climb):
    """``ContactDynamics`` (the planner's torques, the primitives' objective) and the controller's QP
    find the same contact forces for the same motion: each force variable in its contact's
    ``force_units`` (a grasp moment in units of its bound), on two feet and two hands and on one
    sole on rung 0 (a line) and two hands."""
    from natmo.robot import ContactDynamics

    z = np.zeros(robot.nv)
    wbc = WholeBodyController(robot, settings=WBCSettings(cop_margin=0.0, line_cop_margin=0.0))  # the planner's soles
    for k in (2, 5):
        step = climb.steps[k]
        st = step.stance(robot, ladder)
        q = step.path[len(step.path) // 2]
        res = wbc.compute(q, z, q, z, z, [ContactLoad(c, 1.0) for c in st.contacts])
        assert res.ok and not res.relaxed
        planned = ContactDynamics(robot, st).inverse_dynamics(q, z, res.a).wrenches
        for c in st.contacts:
            executed = wbc._block(c).g @ res.forces[c.name]
            assert np.abs(executed - planned[c.name]).max() < 1.0, (k, c.name)  # N, N m
        grasp_moments = [np.abs(planned[h][3:]).max() for h in ("left_hand", "right_hand") if h in planned]
        assert max(grasp_moments) < 1.0  # N m, of 20 N m bounds


def test_the_torque_limits_are_relaxed_not_broken(fresh_robot):
    r = fresh_robot
    r.torque_limit = r.torque_limit * 0.0  # no torque and unloaded feet: no motion is consistent with the contacts
    q = r.posture("half_sitting")
    st = Stance.from_configuration(r, q, ["left_foot", "right_foot"])
    wbc = WholeBodyController(r)
    z = np.zeros(r.nv)
    res = wbc.compute(q, z, q, z, z, [ContactLoad(c, 0.0) for c in st.contacts])
    assert res.ok and res.relaxed and wbc.relaxations == 1
    assert np.all(np.abs(res.tau) <= r.torque_limit + 1e-9)  # clipped to the limits


def test_load_ramp_moves_the_weight_to_the_other_foot(robot):
    q = robot.posture("half_sitting")
    st = Stance.from_configuration(robot, q, ["left_foot", "right_foot"])
    wbc = WholeBodyController(robot)
    z = np.zeros(robot.nv)
    full = wbc.compute(q, z, q, z, z, [ContactLoad(c, 1.0) for c in st.contacts])
    half = wbc.compute(q, z, q, z, z, [ContactLoad(st["left_foot"], 1.0), ContactLoad(st["right_foot"], 0.0)])
    assert full.ok and half.ok
    assert full.forces["right_foot"].reshape(-1, 3)[:, 2].sum() > 100.0
    assert np.allclose(half.forces["right_foot"], 0.0, atol=1e-3)  # unloaded: no force (the QP's tolerance: < 1 mN)


def test_the_controller_shrinks_a_flat_sole_by_its_margin_and_a_line_on_a_bar_by_the_line_margin(robot, ladder):
    from natmo.envs.wbc import shrunk_contact
    from natmo.robot.contacts import make_contact
    from natmo.world.terrain import with_friction

    s = WBCSettings(cop_margin=0.005, line_cop_margin=0.015)
    flat_sole = make_contact(robot, "right_foot", pin.SE3.Identity())
    rung = ladder.ladder.rungs[1]
    top = np.asarray(rung.center, float) + [0.0, 0.0, rung.radius]
    on_rung = with_friction(make_contact(robot, "right_foot", pin.SE3(np.eye(3), top)),
                            ladder, "rung 1")  # fmt: skip
    assert s.sole_margin(flat_sole) == 0.005 and s.sole_margin(on_rung) == 0.015
    size = lambda c: np.ptp(np.asarray(c.corners, float), axis=0)  # noqa: E731
    assert size(shrunk_contact(flat_sole, s.sole_margin(flat_sole))) == pytest.approx(size(flat_sole) - 0.01)
    line = size(on_rung)
    assert min(line) == 0.0  # a line: zero width across the bar
    assert size(shrunk_contact(on_rung, s.sole_margin(on_rung))) == pytest.approx(np.where(line > 0, line - 0.03, 0.0))


def test_unknown_solver_and_bad_settings_are_refused(robot):
    with pytest.raises(ConfigError, match="unknown QP solver"):
        WholeBodyController(robot, solver="nope")
    with pytest.raises(ConfigError, match="com_kp"):
        WBCSettings(com_kp=-1.0)


def test_a_stance_that_cannot_hold_the_robot_is_named_not_raised(robot, flat):
    q = plans.com_shift_plan(robot, flat, fraction=1.0).steps[0].path[-1]  # CoM over the left sole
    st = Stance.from_configuration(robot, q, ["right_foot"])  # ... but only the right foot is claimed
    plan = _hold(robot, flat, {c.name: c.pose for c in st.contacts}, q, "right_foot", duration=1.0)
    rep = validate(plan, robot=robot, print_report=False)
    assert not rep.success
    assert any("step 0: the stance ['right_foot'] cannot hold the robot" in f for f in rep.failures)


def test_a_hand_attaches_only_near_a_rung_and_slow(robot, ladder):
    from natmo.envs.ladder import LadderClimbEnv

    plan = plans.reach_grasp_plan(robot, ladder, rung=2)
    q = plan.steps[0].path[-1]  # the grasp frame on the rung's axis
    env = LadderClimbEnv(robot=robot, terrain=ladder, simulator=SimulatorConfig(reset_noise_scale=0.0))
    v = np.zeros(robot.nv)
    v[0] = 0.5  # the whole robot moving at 0.5 m/s: the hand slams onto the rung
    env.reset(seed=0, options={"q": q, "v": v})
    assert not env.set_grasp("right_hand", True)
    assert "moving at 0.5" in env.grasp_refusal["right_hand"]
    env.reset(seed=0, options={"q": q})
    assert env.set_grasp("right_hand", True)  # at rest it closes
    far = q.copy()
    far[0] -= 0.1
    env.reset(seed=0, options={"q": far})
    assert not env.set_grasp("left_hand", True) and "from the nearest bar" in env.grasp_refusal["left_hand"]
    env.close()


def test_a_plan_too_fast_for_the_controller_completes_once_retimed(robot, flat, tmp_path):
    from natmo.envs.timing import retime

    fast = plans.foot_step_plan(robot, flat, duration=0.18)  # a 10 cm step in 0.18 s
    assert not validate(fast, robot=robot, print_report=False).success
    slow, verdicts = retime(fast, robot, timing="plan")  # the Plan's stamps, only stretched
    assert all(v.feasible and v.factor > 1 for v in verdicts)
    assert [s.stats.retime_factor for s in slow.steps] == [v.factor for v in verdicts]  # stored in the Plan
    assert slow.duration == pytest.approx(sum(v.duration for v in verdicts))
    assert validate(slow, robot=robot, print_report=False).success
    paced, again = retime(fast, robot, join="none")  # timed anew, time-optimally at 80 %: feasible as it is
    assert all(v.feasible and v.factor == 1.0 for v in again) and paced.steps[0].stats.timing == "toppra"
    assert validate(paced, robot=robot, print_report=False).success
    joined, run = retime(fast, robot, join="swing")  # the weight shift and the swing as one run: stretched as one
    assert joined.steps[0].stats.end_speed > 0 and all(v.feasible for v in run)
    assert run[0].factor == run[1].factor
    assert validate(joined, robot=robot, print_report=False).success
    from natmo.cli import main

    path = fast.save(tmp_path / "fast.json")
    assert main(["retime", str(path), "--timing", "plan", "--out", str(tmp_path / "slow.json")]) == 0
    assert Plan.load(tmp_path / "slow.json").steps[0].stats.retime_factor == verdicts[0].factor


def test_retiming_respects_the_torque_limits(robot, fresh_robot, flat):
    """A step whose contact forces exist but whose joints would need more than their limits is no
    feasible timing: with the knees limited below their static torque, no stretch helps."""
    from natmo.envs.timing import timing_feasibility

    step = plans.foot_step_plan(robot, flat, duration=1.0)
    assert all(v.feasible for v in timing_feasibility(step, robot))
    knees = fresh_robot.joint_indices(["LLEG_JOINT3", "RLEG_JOINT3"])
    fresh_robot.torque_limit[knees] = 5.0  # the half-sitting knee holds ~40 N m
    weak = timing_feasibility(step, fresh_robot)
    assert not any(v.feasible for v in weak) and all(v.worst_time is not None for v in weak)
