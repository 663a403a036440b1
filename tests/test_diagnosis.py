"""Failures that name their cause: what binds an equilibrium (the LP's multipliers, checked by
relaxing one group at a time), Failure records counted by the validity test, impossible ladders
(goals) refused before the search, and one source of a contact's friction (the too slippery ladder's
search: tests/test_friction.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from natmo.envs.timing import _controller_stance
from natmo.envs.wbc import WBCSettings
from natmo.errors import ConfigError, InfeasibleError
from natmo.planner import check_terrain, load_terrain, plan_sequence
from natmo.primitives.climbing import ClimbingParams, ladder_stance
from natmo.robot import Equilibrium, Robot, Stance, project
from natmo.robot.contacts import FootContact, HandGrasp, make_contact
from natmo.robot.coordinates import CoM, CoordinateSet
from natmo.world.plan import ContactChange, PlanStep
from natmo.world.terrain import terrain_from_dict, with_friction
from natmo.world.types import GROUND_LEVEL, Failure
from natmo.world.validity import CollisionChecker, StepValidity

CLOCK = {"time_limit": 600.0, "total_time": 3000.0}  # never binds: the sample budgets do


@pytest.fixture(scope="module")
def robot():
    return Robot.load("hrp2")


def _ladder(friction=None, *, seed=3, climb=1, ground=None, **ladder):
    """The shipped ladder (seed 3) with its ladder keys changed; ``friction`` for rungs and ground."""
    t = load_terrain("ladder", seed=seed)
    src = {**t.source, "goal": {"climb_rungs": climb}, "ladder": {**t.source["ladder"], **ladder}}
    if friction is not None:
        src["ladder"]["friction"] = friction
        src["ground"] = {"friction": friction if ground is None else ground}
    return terrain_from_dict({**t.to_dict(), "source": src})


def _com_at(robot, q, stance, xy):
    return project(robot, q, stance, coordinates=CoordinateSet(robot, [CoM("xy")]), targets=np.array(xy)).q


def _slippery_stance(robot):
    """Both hands on rung 2, the left foot on the ground, the right lifted, friction 0.05 (as the
    planner's weight shift before the right foot's first step on the slippery ladder)."""
    t = _ladder(0.05)
    rungs = {"right_hand": 2, "left_hand": 2, "right_foot": GROUND_LEVEL, "left_foot": GROUND_LEVEL}
    four = ladder_stance(robot, t.ladder, rungs, params=ClimbingParams(), terrain=t)
    q = robot.posture("half_sitting")
    q[7 + robot.joint_indices(["RARM_JOINT0", "LARM_JOINT0"])] = -1.6
    q = project(robot, q, four, coordinates=CoordinateSet(robot, [CoM("xy")]), targets=np.zeros(2)).q
    return four.without("right_foot"), q


def _stances(robot):
    """(name, robot, stance, q, binding kind, where) of stances each limited by one kind."""
    q0 = robot.posture("half_sitting")
    feet = Stance.from_configuration(robot, q0, ["left_foot", "right_foot"])
    up = q0.copy()
    up[7 + robot.joint_indices(["RARM_JOINT0", "LARM_JOINT0"])] = -np.pi
    hands = Stance.from_configuration(robot, up, ["left_hand", "right_hand"])
    mid = 0.5 * (hands["left_hand"].pose.translation + hands["right_hand"].pose.translation)
    weak = Robot.load("hrp2")
    weak.torque_limit[weak.joint_indices(["LLEG_JOINT3", "RLEG_JOINT3"])] = 5.0  # knees: 5 N m
    slippery, q_slip = _slippery_stance(robot)
    both = "left_foot, right_foot"
    return [
        ("CoM beyond the toes", robot, feet, _com_at(robot, q0, feet, [0.14, 0.03]), "sole edge", both),
        (
            "hanging from one hand",
            robot,
            Stance([hands["left_hand"]]),
            _com_at(robot, up, hands, mid[:2]),
            "grasp bound",
            "left_hand",
        ),  # fmt: skip
        ("weak knees", weak, feet, q0, "torque limit", "LLEG_JOINT3, RLEG_JOINT3"),
        ("slippery ladder", robot, slippery, q_slip, "friction", "left_foot"),
    ]


# ---------------------------------------------------------------------------- what binds
def test_binding_group_from_multipliers_agrees_with_relaxing_each_group(robot):
    """Each group's share of the multipliers is the margin's rise per unit of relaxing that group
    alone, and the named cause is the kind that binds."""
    delta = 1e-4
    for name, rob, stance, q, kind, where in _stances(robot):
        eq = Equilibrium(rob, stance)
        res = eq.check(q)
        shares = {(x.kind, x.where): x.share for x in res.limits}
        assert abs(sum(shares.values()) - 1.0) < 1e-9, name
        for group_kind, group_where in eq._groups:
            gain = (eq.relaxed_margin(q, group_kind, group_where, delta=delta) - res.margin) / delta
            assert gain == pytest.approx(shares.get((group_kind, group_where), 0.0), abs=0.02), (name, group_where)
        assert (res.cause.kind, res.cause.where) == (kind, where), (name, res.cause)
        assert res.limiting == f"{kind} {where}"
        # without multipliers (a qpsolvers back end) the shares come from relaxing each group
        by_relaxation = replace(res, duals=None)
        assert np.allclose(by_relaxation.shares, res.shares, atol=0.02), name
        assert (by_relaxation.binding.kind, by_relaxation.binding.where) == (res.binding.kind, res.binding.where)
        if name == "CoM beyond the toes":  # OSQP's multipliers say the same (it stalls on the others)
            osqp = Equilibrium(rob, stance, solver="osqp").check(q)
            assert (osqp.binding.kind, osqp.binding.where) == (res.binding.kind, res.binding.where)


def test_the_slippery_ladder_stance_is_limited_by_friction_not_by_the_grasps(robot):
    """The issue's measurement: at friction 0.05, restoring friction raises the margin far more than
    ten times the grasp bounds; the multipliers say friction (the smallest slack said grasp bound)."""
    stance, q = _slippery_stance(robot)
    res = Equilibrium(robot, stance).check(q)
    assert 0.0 < res.margin < 0.02  # below the planner's 0.02 for a weight shift

    def margin(change):
        return Equilibrium(robot, Stance([change(c) for c in stance.contacts])).check(q).margin - res.margin

    friction = margin(lambda c: replace(c, friction=0.8) if isinstance(c, FootContact) else c)
    grasps = margin(
        lambda c: (
            replace(c, force_limit=10 * c.force_limit, moment_limit=10 * c.moment_limit)
            if isinstance(c, HandGrasp)
            else c
        )
    )
    assert friction > 0.1 and friction > 20 * grasps
    assert res.cause.kind == "friction" and res.limits[0].share > 0.99


def test_a_tie_heavy_stance_names_the_same_group_under_small_perturbations(robot):
    """Half sitting on two feet: all 32 pyramid rows tie at the optimum and the feet are alike; weak
    knees: both knee limits tie. The named cause does not move with 1e-7 of noise."""
    for _name, rob, stance, q, kind, where in [
        (
            "half sitting",
            robot,
            Stance.from_configuration(robot, robot.posture("half_sitting"), ["left_foot", "right_foot"]),
            robot.posture("half_sitting"),
            "friction",
            "left_foot, right_foot",
        ),  # fmt: skip
        _stances(robot)[2],
    ]:
        eq = Equilibrium(rob, stance)
        rng = np.random.default_rng(0)
        for _ in range(20):
            qq = pin.integrate(rob.model, q, rng.normal(scale=1e-7, size=rob.nv))
            res = eq.check(qq)
            assert (res.cause.kind, res.cause.where) == (kind, where)


def test_validity_failures_are_records_counted_by_kind(robot):
    terrain = _ladder()
    q = robot.posture("half_sitting")
    stance = Stance.from_configuration(robot, q, ["left_foot", "right_foot"])
    check = StepValidity(
        robot, CollisionChecker(robot, terrain), stance, surfaces=dict.fromkeys(stance.names, "ground")
    )
    crossed = q.copy()
    crossed[7 + robot.joint_index("RLEG_JOINT1")] = 0.349
    crossed[7 + robot.joint_index("LLEG_JOINT1")] = -0.349
    assert check.check(crossed).failure == Failure("collision", "r_thigh-l_thigh")
    lean = _com_at(robot, q, stance, [0.16, 0.0])
    for _ in range(3):
        r = check.check(lean)
    assert r.failure.kind == "friction" and r.failure.where == "left_foot, right_foot"  # the feet's pyramid rows
    assert r.failure.value == pytest.approx(r.margin) and r.margin < 0
    assert r.equilibrium.cause.kind == "sole edge"  # tested physically: a larger sole helps, more friction not
    assert check.failures == {("collision", "r_thigh-l_thigh"): 1, ("friction", "left_foot, right_foot"): 3}
    top, n = check.top()
    assert (top.kind, top.where, n) == ("sole edge", "left_foot, right_foot", 3)


# ---------------------------------------------------------------------------- impossible goals
def test_a_rung_out_of_reach_is_refused_before_search_naming_the_way(robot):
    with pytest.raises(InfeasibleError, match=r"^this goal cannot be reached: no foothold way links the start") as err:
        plan_sequence(_ladder(first_height=1.8), robot=robot, sampler="interpolated", seed=3, **CLOCK)
    (cause,) = err.value.causes
    assert cause.kind == "unreachable" and cause.where == "rung 0"
    assert "reach 'ground' at best" in str(err.value) and err.value.plan is None


def test_a_rung_narrower_than_a_sole_holds_no_foothold(robot):
    with pytest.raises(InfeasibleError, match="no foothold on 'rung 0' lies within 0.5 m of the goal") as err:
        plan_sequence(_ladder(width=0.1), robot=robot, sampler="interpolated", seed=3, **CLOCK)
    assert [(c.kind, c.where) for c in err.value.causes] == [("unreachable", "rung 0")]
    check_terrain(robot, _ladder(width=0.6))  # the shipped width passes


def test_a_climb_to_the_top_is_refused_naming_the_handhold(robot):
    """Soles on a rung stand only with both hands 0.6 m above them: the top rung of the shipped ladder
    has nothing so high to hold (its rails end one spacing above it)."""
    n = len(load_terrain("ladder").ladder.rungs)
    expect = rf"the feet are to end on 'rung {n - 1}'.*the highest is 0.28 m above"
    with pytest.raises(InfeasibleError, match=expect) as err:
        plan_sequence(_ladder(climb=n), robot=robot, sampler="interpolated", seed=3, **CLOCK)
    assert [(c.kind, c.where) for c in err.value.causes] == [("handhold", f"rung {n - 1}")]
    check_terrain(robot, _ladder(climb=n - 2))


def test_overlapping_rungs_are_refused_naming_the_rungs():
    raw = load_terrain("ladder").source
    close = {**raw, "ladder": {**raw["ladder"], "spacing": 0.03, "uneven": 0.0}}  # 3 cm apart, 2 cm radius
    with pytest.raises(ConfigError, match=r"^terrain: ladder: rungs 0 and 1 overlap: their axes are 0.031 m apart"):
        load_terrain(close)
    with pytest.raises(ConfigError, match="rungs 2 and 3 overlap") as err:
        load_terrain(
            raw, offsets=[0.0, 0.0, 0.14, -0.14] + [0.0] * (raw["ladder"]["rungs"] - 4)
        )  # rungs 2, 3 at 1.04, 1.06 m
    (cause,) = err.value.causes
    assert (cause.kind, cause.where) == ("rung overlap", "rung 2, rung 3") and cause.value < 0.04


def test_reachable_goals_are_not_refused(robot):
    """The checks are necessary conditions: the shipped ladder and every shipped suite's terrains pass."""
    from natmo.bench.suite import builtin_suites, load_suite

    for seed in range(10):
        check_terrain(robot, _ladder(seed=seed, climb=4))
    for name in builtin_suites():
        for task in load_suite(name).tasks()[:4]:
            check_terrain(robot, load_terrain(task.terrain, seed=task.seed))


# ---------------------------------------------------------------------------- friction
def test_one_source_gives_every_contact_its_surface_friction(robot):
    """Ground 0.3, rungs 0.05: the planner's stance (by surface name), a Plan step's stance (by name
    and by position), the controller's stance and the climbing primitives' agree."""
    t = _ladder(0.05, ground=0.3)
    q0 = robot.posture("half_sitting")
    on_ground = make_contact(robot, "left_foot", q=q0)
    on_rung = make_contact(robot, "right_foot", pin.SE3(np.eye(3), t.ladder.rungs[0].top_pose().translation))
    assert with_friction(on_ground, t).friction == 0.3 and with_friction(on_rung, t).friction == 0.05
    assert with_friction(on_rung, t, "ground").friction == 0.3  # a named surface wins
    grasp = make_contact(robot, "left_hand", q=q0)
    assert with_friction(grasp, t) is grasp
    step = PlanStep(
        {"left_foot": on_ground.pose, "right_foot": on_rung.pose},
        ContactChange("remove", "left_foot", None, "ground"),
        np.array([q0, q0]),
        np.array([0.0, 1.0]),
    )
    expected = {"left_foot": 0.3, "right_foot": 0.05}
    for stance in (
        step.stance(robot, t),
        step.stance(robot, t, {"left_foot": "ground", "right_foot": "rung 0"}),
        _controller_stance(robot, step, t, WBCSettings()),
    ):
        assert {c.name: c.friction for c in stance.contacts} == expected
    rungs = {"left_foot": GROUND_LEVEL, "right_foot": 0, "left_hand": 2}
    prim = ladder_stance(robot, t.ladder, rungs, params=ClimbingParams(), terrain=t)
    assert {c.name: c.friction for c in prim.contacts if isinstance(c, FootContact)} == expected
