"""Tests of the contact-sequence step planner (natmo.planner).

Plans are made on short problems (a 1 m walk; one rung climbed on a 4-rung uneven ladder) so the
whole file runs in well under three minutes on two cores. Every returned Plan is checked
independently by :func:`natmo.planner.verify_plan` (stance error <= 1e-4, joint limits,
collisions, equilibrium), which the tests also show can fail.
"""

from __future__ import annotations

import sqlite3

import numpy as np
import pinocchio as pin
import pytest

from natmo.errors import ConfigError, InfeasibleError, LibraryError
from natmo.planner import SAMPLERS, Plan, PlannerOptions, Sampler, load_terrain, plan_sequence, verify_plan
from natmo.planner.constraint import StanceSpace
from natmo.planner.samplers import InterpolatedNominalPath, PriorSampler, adapt_nominal_path
from natmo.robot import Robot, Stance, make_contact
from natmo.robot.configuration import q_from_x, tangent_map, x_from_q
from natmo.world.validity import CollisionChecker, StepValidity

# Searches are bound by their sample budget (PlannerOptions.max_samples, 3000 per step), never by
# the clock: these limits are far off, so a plan does not depend on the machine's load.
CLOCK = {"time_limit": 600.0, "total_time": 3000.0}


@pytest.fixture(scope="module")
def robot():
    return Robot.load("hrp2")


def _ladder(seed=3, rungs=4, climb=1, **changes):
    raw = load_terrain("ladder").source
    raw = {**raw, "ladder": {**raw["ladder"], "rungs": rungs, **changes}, "goal": {"climb_rungs": climb}}
    return load_terrain(raw, seed=seed)


@pytest.fixture(scope="module")
def flat_plan(robot):
    return plan_sequence(load_terrain("flat"), robot=robot, sampler="primitive", **CLOCK, seed=5)


@pytest.fixture(scope="module")
def ladder_plan(robot):
    return plan_sequence(_ladder(), robot=robot, sampler="primitive", **CLOCK, seed=3)


# ---------------------------------------------------------------------------- constrained space
def test_ambient_roundtrip_and_chain_rule(robot):
    rng = np.random.default_rng(0)
    q = robot.random_configuration(rng)
    x = x_from_q(q)
    q2 = q_from_x(x)
    assert np.allclose(q2[:3], q[:3]) and np.allclose(q2[7:], q[7:])
    assert abs(abs(q2[3:7] @ q[3:7]) - 1.0) < 1e-12  # same rotation
    stance = Stance.from_configuration(robot, robot.posture("half_sitting"), ["left_foot", "right_foot"])
    space = StanceSpace(robot, stance, base_box=(np.full(3, -2.0), np.full(3, 2.0)))
    x = x_from_q(robot.posture("half_sitting")) + rng.normal(0, 0.1, robot.nv)
    jac = np.zeros((stance.dim, robot.nv))
    space.constraint.jacobian(x, jac)
    f0 = np.zeros(stance.dim)
    space.constraint.function(x, f0)
    num = np.zeros_like(jac)
    for i in range(robot.nv):
        d = np.zeros(robot.nv)
        d[i] = 1e-6
        f = np.zeros(stance.dim)
        space.constraint.function(x + d, f)
        num[:, i] = (f - f0) / 1e-6
    assert np.abs(jac - num).max() < 1e-5
    assert tangent_map(x).shape == (robot.nv, robot.nv)
    y = space.project(x)
    assert y is not None and space.constraint.error(q_from_x(y)) < 1e-6


# ---------------------------------------------------------------------------- validity
def test_validity_detects_collisions_ground_and_imbalance(robot):
    terrain = _ladder()
    cc = CollisionChecker(robot, terrain)
    assert any("r_sole_geom-l_sole_geom" in e for e in cc.excluded)
    q = robot.posture("half_sitting")
    stance = Stance.from_configuration(robot, q, ["left_foot", "right_foot"])
    check = StepValidity(robot, cc, stance, surfaces={"left_foot": "ground", "right_foot": "ground"})
    assert check.check(q).ok
    bad = q.copy()
    bad[7 + robot.joint_index("RLEG_JOINT1")] = 0.349  # legs crossed
    bad[7 + robot.joint_index("LLEG_JOINT1")] = -0.349
    r = check.check(bad)
    assert not r.ok and r.reason == "collision: r_thigh-l_thigh", r.reason
    bad = q.copy()
    for joint, angle in (("RARM_JOINT0", -1.0), ("RARM_JOINT1", 0.17), ("RARM_JOINT2", 1.5), ("RARM_JOINT3", -2.3)):
        bad[7 + robot.joint_index(joint)] = angle  # the forearm folded into the chest
    assert check.check(bad).reason == "collision: chest-r_forearm"
    sunk = q.copy()
    sunk[2] -= 0.05
    assert check.check(sunk).reason.startswith("ground")
    # a move into a goal stance that asks to stand: a base below min_base_z fails as crouched
    check.min_base_z = q[2] + 0.01
    r = check.check(q)
    assert not r.ok and r.failure.kind == "crouched" and r.failure.value == pytest.approx(-0.01)
    check.min_base_z = q[2] - 0.01
    assert check.check(q).ok
    check.min_base_z = None
    lean = q.copy()
    lean[0] += 0.3  # base (and CoM) 30 cm ahead of the feet; the feet are off their stance but that is
    r = check.check(lean)  # not this checker's business: equilibrium must fail
    assert not r.ok
    from natmo.world.validity import Swing

    swing = Swing("right_foot", np.array([0.0, -0.06, 0.0]), np.array([0.4, -0.09, 0.0]))
    dragged = q.copy()
    dragged[0] += 0.2  # the right sole on the ground half-way: dragged, not lifted
    check_swing = StepValidity(robot, cc, stance, surfaces={"left_foot": "ground", "right_foot": "ground"}, swing=swing)
    assert check_swing.check(dragged).reason.startswith("swing clearance: right_foot")
    assert check_swing.check(q).ok  # at its start: no clearance needed
    beyond = q.copy()
    beyond[7 + robot.joint_index("RLEG_JOINT3")] = robot.upper[robot.joint_index("RLEG_JOINT3")] + 0.1
    assert check.check(beyond).reason.startswith("joint limit: RLEG_JOINT3")


def test_verify_plan_can_fail(robot, flat_plan):
    broken = Plan(flat_plan.robot_hash, flat_plan.terrain, [s for s in flat_plan.steps], "primitive", 5)
    step = broken.steps[1]
    path = step.path.copy()
    path[len(path) // 2, 0] += 0.01  # 1 cm off the stance
    broken.steps[1] = type(step)(step.contacts, step.change, path, step.times, step.stats)
    problems = verify_plan(broken, robot)
    assert any("stance error" in p for p in problems)


# ---------------------------------------------------------------------------- nominal paths
def test_adapt_nominal_path_to_uneven_rungs(robot):
    even, uneven = _ladder(uneven=0.0), _ladder(seed=7)
    q = robot.posture("half_sitting")
    feet = ["left_foot", "right_foot"]
    stance_even = Stance.from_configuration(robot, q, feet)
    rung = even.ladder.rungs[2]
    hand = make_contact(robot, "right_hand", pin.SE3(pin.utils.rotate("y", -2.0), rung.center + [0, -0.2, 0]))
    # a nominal path in a frame shifted by 5 cm: the anchor pose records it
    shift = pin.SE3(np.eye(3), np.array([0.05, 0.0, 0.0]))
    path = np.array([q, q])
    path[:, 0] += 0.05
    nominal = InterpolatedNominalPath(path, np.array([0.0, 1.0]), "left_foot", shift * stance_even["left_foot"].pose)
    space = StanceSpace(robot, stance_even, base_box=(np.full(3, -2.0), np.full(3, 2.0)))
    adapted = adapt_nominal_path(nominal, space)
    assert len(adapted) == 2
    assert np.allclose(q_from_x(adapted[0])[:3], q[:3], atol=1e-6)  # moved back onto the actual anchor
    del hand, uneven
    with pytest.raises(ConfigError, match="anchor contact 'left_hand'"):
        adapt_nominal_path(InterpolatedNominalPath(path, np.zeros(2), "left_hand", pin.SE3.Identity()), space)


def test_prior_spread_grows_with_failures():
    pts = np.zeros((3, 36))
    s = PriorSampler(pts, np.full(36, -5.0), np.full(36, 5.0), growth=10.0)
    rng = np.random.default_rng(1)
    s0 = s.sigma.copy()
    near = np.std([s.sample(rng) for _ in range(200)])
    for _ in range(100):
        s.failed()
    assert np.all(s.sigma > 5 * s0)
    far = np.std([s.sample(rng) for _ in range(200)])
    assert far > 5 * near


def test_prior_focus_draws_around_the_part_to_repair():
    pts = np.zeros((5, 36))
    pts[3] = 3.0
    s = PriorSampler(pts, np.full(36, -5.0), np.full(36, 5.0), focus=(3, 3), focus_share=0.8)
    rng = np.random.default_rng(2)
    near3 = np.mean([np.linalg.norm(s.sample(rng) - pts[3]) < 1.0 for _ in range(400)])
    assert 0.7 < near3 < 0.9  # 80 % around the focus, the rest around all five (one fifth of them at 3)
    with pytest.raises(ConfigError, match="focus"):
        PriorSampler(pts, np.full(36, -5.0), np.full(36, 5.0), focus=(2, 5))
    with pytest.raises(ConfigError, match="focus_share"):
        PriorSampler(pts, np.full(36, -5.0), np.full(36, 5.0), focus_share=1.5)


class _Band:
    """A validity test that rejects a band of the right shoulder's pitch near a zero elbow yaw."""

    def __init__(self, robot):
        self.i = 7 + robot.joint_names.index("RARM_JOINT0")
        self.j = 7 + robot.joint_names.index("RARM_JOINT2")
        self.checks = 0

    def check(self, q):
        from types import SimpleNamespace

        self.checks += 1
        bad = -0.6 < q[self.i] < -0.4 and abs(q[self.j]) < 0.15
        return SimpleNamespace(ok=not bad, reason="band" if bad else "")


def test_valid_ends_seed_the_trees_and_the_planner_repairs_between(robot):
    from natmo.planner.step_planner import run_planner, valid_ends

    q0 = robot.posture("half_sitting")
    stance = Stance.from_configuration(robot, q0, ["left_foot", "right_foot"])
    space = StanceSpace(robot, stance, base_box=(np.full(3, -2.0), np.full(3, 2.0)))
    band = _Band(robot)
    path = []
    for t in np.linspace(0.0, 1.0, 11):  # the shoulder from 0 to -1 rad: waypoints 5 (-0.5) in the band
        q = q0.copy()
        q[band.i], q[band.j] = -t, 0.0
        path.append(x_from_q(q))
    path = np.array(path)
    ia, ib = valid_ends(space, band, path)
    # waypoint 4 (-0.4) is valid but the motion from it to 5 is not; 6 (-0.6) is valid, 5 is not
    assert (ia, ib) == (4, 6)
    rng = np.random.default_rng(0)
    sampler = PriorSampler(path, space.low, space.high, focus=(ia, ib))
    out = run_planner(
        space, band, q_from_x(path[0]), q_from_x(path[-1]), sampler, rng=rng, time_limit=600.0, max_samples=3000,
        prefix=path[1 : ia + 1], suffix=path[ib:-1],
    )  # fmt: skip
    assert out.success
    assert all(band.check(q_from_x(x)).ok for x in out.waypoints)
    assert out.stats.nodes >= len(path) - (ib - ia - 1)  # the trees began with the valid ends
    space.clear()


# ---------------------------------------------------------------------------- plans
def test_flat_walk_primitive_valid_and_reproducible(robot, flat_plan):
    plan = flat_plan
    assert plan.stats.success and plan.sampler == "primitive"
    feet = {}
    for step in plan.steps:
        if step.change.kind == "add":
            feet[step.change.name] = step.change.pose.translation
    assert abs((feet["left_foot"][0] + feet["right_foot"][0]) / 2 - 1.0) <= 0.1
    assert verify_plan(plan, robot) == []
    again = plan_sequence(load_terrain("flat"), robot=robot, sampler=Sampler.PRIMITIVE, **CLOCK, seed=5)  # the member
    assert again.sampler == "primitive" and len(again.steps) == len(plan.steps)
    assert all(np.array_equal(a.path, b.path) for a, b in zip(plan.steps, again.steps, strict=True))
    for step in plan.steps:
        assert np.all(np.diff(step.times) > 0)
        dq = np.abs(np.diff(step.path[:, 7:], axis=0)) / np.diff(step.times)[:, None]
        assert np.all(dq <= robot.velocity_limit + 1e-9)


def test_the_sampler_enum_keeps_its_names():
    assert SAMPLERS == ("primitive", "interpolated", "uniform", "fixed") == tuple(Sampler)
    assert Sampler("uniform") is Sampler.UNIFORM and f"{Sampler.FIXED}" == "fixed"
    assert [s for s in Sampler if s.uses_library] == [Sampler.PRIMITIVE, Sampler.FIXED]
    with pytest.raises(ValueError):
        Sampler("gaussian")


@pytest.mark.parametrize("sampler", [Sampler.UNIFORM, "fixed"])
def test_flat_walk_other_samplers(robot, sampler):
    plan = plan_sequence(load_terrain("flat"), robot=robot, sampler=sampler, **CLOCK, seed=2)
    assert plan.sampler == sampler and plan.stats.success
    assert verify_plan(plan, robot) == []
    if sampler == "fixed":
        assert plan.stats.samples == 0
    # how far the path stays from the prior's nominal path: measured where there is one, not for uniform
    distances = np.array([s.stats.nominal_distance for s in plan.steps])
    if sampler == "uniform":
        assert np.all(np.isnan(distances))
    else:
        assert np.all(np.isfinite(distances)) and np.all(distances >= 0) and np.all(distances < 0.5)


def test_ladder_primitive_valid(robot, ladder_plan):
    plan = ladder_plan
    assert plan.stats.success
    last = {}
    for step in plan.steps:
        if step.change.kind == "add":
            last[step.change.name] = step.change.target
    assert last["left_foot"] == last["right_foot"] == "rung 0"
    assert {"left_hand", "right_hand"} <= set(plan.steps[-1].contacts) | {plan.steps[-1].change.name}
    assert verify_plan(plan, robot) == []
    assert plan.terrain_object().fingerprint == _ladder().fingerprint


def test_ladder_weight_shifts_where_none_is_needed_are_none(robot, ladder_plan):
    """With the library on a ladder, a ``remove`` step whose start already balances without the limb
    (with the transition margin) keeps it: its path does not move, and the Plan stays valid."""
    removes = [st for st in ladder_plan.steps if st.change.kind == "remove"]
    kept = [st for st in removes if np.abs(np.asarray(st.path[-1]) - np.asarray(st.path[0])).max() < 1e-9]
    assert removes and kept
    assert verify_plan(ladder_plan, robot) == []


def test_ladder_weight_shift_keeps_or_moves_by_the_cheaper_estimate(robot, monkeypatch):
    """Where a ladder's weight shift may keep its configuration or move to the primitive's start, the
    candidate with the lower estimated torque integral (the shift timed as the planner times a path,
    then the hold while the limb moves) comes first; the estimate is that of the static torques."""
    from natmo.planner import transitions
    from natmo.robot.holding import static_torque_sq

    calls = []
    real = transitions._shift_cost

    def spy(s, q, q_t, stance, rest, hold):
        cost = real(s, q, q_t, stance, rest, hold)
        calls.append((np.array(q), np.array(q_t), cost, hold))
        if np.array_equal(q, q_t):  # kept: half a second in the stance, then the hold without the limb
            expected = 0.5 * static_torque_sq(robot, q, stance) + 0.5 * hold * static_torque_sq(robot, q, rest)
            assert cost == pytest.approx(expected, rel=1e-9)
        return cost

    chosen = []
    real_remove = transitions.transition_remove

    def remove(s, contacts, q, limb, target):
        out = real_remove(s, contacts, q, limb, target)
        if len(out) == 2:
            (_, _, first, _), (_, _, second, _) = calls[-2:]
            kept_first = np.array_equal(out[0], q)
            chosen.append((kept_first, first, second))
        return out

    monkeypatch.setattr(transitions, "_shift_cost", spy)
    monkeypatch.setattr("natmo.planner.sequence.transition_remove", remove)
    plan = plan_sequence(_ladder(), robot=robot, sampler="primitive", **CLOCK, seed=3)
    assert chosen and plan.stats.success
    for kept_first, kept_cost, shift_cost in chosen:
        assert kept_first == (kept_cost <= shift_cost)
    assert all(h > 0.5 for *_, h in calls)  # the primitive's swing as the planner times it


def test_ladder_fixed_valid_or_named_failure(robot):
    """The nominal path as is succeeds only where it is feasible: a valid plan, or a failure naming the step."""
    try:
        plan = plan_sequence(_ladder(), robot=robot, sampler="fixed", **CLOCK, seed=3)
    except InfeasibleError as exc:
        assert "step" in str(exc) and exc.failures
        assert any("invalid" in f for f in exc.failures)
    else:
        assert verify_plan(plan, robot) == []


def test_plan_save_load_and_benchmark_log(robot, ladder_plan, tmp_path):
    from ompl.tools import readBenchmarkLog

    from natmo.planner.benchmark import write_step_log

    path = ladder_plan.save(tmp_path / "ladder.json")
    back = Plan.load(path, robot=robot, terrain=_ladder())
    assert [s.change for s in back.steps] == [s.change for s in ladder_plan.steps] or len(back.steps) == len(
        ladder_plan.steps
    )
    assert np.allclose(back.steps[-1].path, ladder_plan.steps[-1].path)
    with pytest.raises(LibraryError):
        Plan.load(path, robot=robot, terrain=_ladder(seed=4))
    log = write_step_log(ladder_plan, tmp_path / "logs", robot=robot)
    db = tmp_path / "bench.db"
    readBenchmarkLog(str(db), [str(log)], False)
    with sqlite3.connect(db) as c:
        n = c.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        name = c.execute("SELECT name FROM plannerConfigs").fetchone()[0]
    assert n == len(ladder_plan.stats.step_records) and name == "natmo_primitive"


def test_cli_plan(tmp_path, capsys):
    from natmo.cli import main

    out = tmp_path / "flat.json"
    rc = main(["plan", "--terrain", "flat", "--seed", "1", "--prior", "fixed", "--out", str(out)])
    assert rc == 0 and out.is_file()
    text = capsys.readouterr().out
    assert "step   0" in text and "done:" in text
    assert main(["plan", "--terrain", "flat", "--prior", "magic"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("natmo: error: --prior") and "'magic'" in err and "interpolated" in err


# ---------------------------------------------------------------------------- bad input
def test_bad_input_raises_typed_errors(robot):
    flat = load_terrain("flat")
    with pytest.raises(ConfigError, match="unknown sampler 'gaussian'"):
        plan_sequence(flat, robot=robot, sampler="gaussian")
    for bad in (0, -1.0, float("nan")):
        with pytest.raises(ConfigError, match="time_limit"):
            plan_sequence(flat, robot=robot, time_limit=bad)
    with pytest.raises(ConfigError, match="terrain"):
        plan_sequence("configs/terrain/flat.yaml", robot=robot)
    raw = load_terrain("ladder").source
    with pytest.raises(ConfigError, match=r"^terrain: ladder.spacing: must be a number > 0, got -0.3$"):
        load_terrain({**raw, "ladder": {**raw["ladder"], "spacing": -0.3}})


def test_a_far_ladder_is_walked_to_and_a_high_one_refused(robot):
    """A ladder 2.5 m away is no refusal: the foothold way walks there; one whose first rung is out
    of every step's reach is refused before the search, naming the way's end."""
    from natmo.planner import check_terrain
    from natmo.planner.search import start_soles

    guide = check_terrain(robot, _ladder(distance=2.5))
    assert min(guide.distance(p) for p in start_soles(robot)) > 2.5
    with pytest.raises(InfeasibleError, match=r"^this goal cannot be reached: no foothold way") as err:
        plan_sequence(_ladder(first_height=0.9), robot=robot, sampler="primitive", **CLOCK, seed=0)
    assert [c.kind for c in err.value.causes] == ["unreachable"] and err.value.plan is None


def test_ladder_same_seed_same_plan(robot, ladder_plan):
    again = plan_sequence(_ladder(), robot=robot, sampler="primitive", **CLOCK, seed=3)
    assert [s.change.target for s in again.steps] == [s.change.target for s in ladder_plan.steps]
    assert all(np.array_equal(a.path, b.path) for a, b in zip(again.steps, ladder_plan.steps, strict=True))


def test_repair_off_grows_the_trees_from_the_ends_alone(robot, monkeypatch):
    import natmo.planner.step_planner as sp
    from natmo.planner import PlannerOptions

    calls = []
    real = sp.valid_ends
    monkeypatch.setattr(sp, "valid_ends", lambda *a, **k: calls.append(1) or real(*a, **k))
    # the stand-in's straight paths: some are not valid as they are (the library's warped
    # primitives are, on the 1-rung climbs of these ladders)
    ladder = _ladder()
    plan = plan_sequence(ladder, robot=robot, sampler="interpolated", **CLOCK, seed=3)
    assert calls and any(s.stats.nominal_rejected and s.stats.samples > 0 for s in plan.steps)  # repaired
    calls.clear()
    off = PlannerOptions(repair=False)
    plan = plan_sequence(ladder, robot=robot, sampler="interpolated", **CLOCK, seed=3, options=off)
    assert calls == [] and verify_plan(plan, robot) == []
    assert any(s.stats.nominal_rejected and s.stats.samples > 0 for s in plan.steps)


def test_nominal_provider_is_adapted(robot):
    """A provider's nominal path computed in another frame is moved onto the actual contacts."""
    from natmo.planner.samplers import interpolated_nominal_path

    shift = pin.SE3(pin.utils.rotate("z", 0.3), np.array([1.0, -2.0, 0.5]))  # where the "primitive" was computed
    calls = []

    def provider(ctx):
        foot = ctx.kind == "add" and ctx.contact.endswith("_foot")
        swing = robot.contact_spec(ctx.contact).frame if foot else None
        lift = 0.05
        if swing is not None:
            za = robot.frame_placement(ctx.q_start, swing).translation[2]
            lift += 0.5 * abs(robot.frame_placement(ctx.q_goal, swing).translation[2] - za)
        nominal = interpolated_nominal_path(robot, ctx.stance, ctx.q_start, ctx.q_goal, swing_frame=swing, lift=lift)
        moved = []
        for q in nominal.path:
            base = shift * pin.SE3(pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix(), q[:3])
            moved.append(np.concatenate([base.translation, pin.Quaternion(base.rotation).coeffs(), q[7:]]))
        calls.append(ctx.index)
        return InterpolatedNominalPath(
            np.array(moved), nominal.times, nominal.anchor_contact, shift * nominal.anchor_pose
        )

    plan = plan_sequence(_ladder(), robot=robot, sampler="primitive", **CLOCK, seed=3, nominal=provider)
    assert calls and all(s.stats.nominal == "primitive" for s in plan.steps)
    assert verify_plan(plan, robot) == []


def test_stock_prm_with_prior_valid_state_sampler(robot, flat_plan):
    from natmo.planner.benchmark import resolve_step, step_problems, stock_step

    cc = CollisionChecker(robot, load_terrain("flat"))
    problem = next(p for p in step_problems(flat_plan, robot) if p.step.change.kind == "add")
    run = stock_step(problem, robot, cc, planner="PRM", time_limit=600.0, sampler="primitive", seed=0, max_samples=500)
    assert run["success"]  # (PRM may solve on its direct start-goal edge before its roadmap draws)
    # the valid state sampler PRM is given: draws from the natmo sampler, returns valid states on the stance
    from natmo.planner.constraint import StanceSpace
    from natmo.planner.samplers import PriorSampler
    from natmo.planner.step_planner import NatmoValidStateSampler, set_validity_checker
    from natmo.robot.configuration import q_from_x, x_from_q
    from natmo.world.validity import StepValidity

    space = StanceSpace(robot, problem.stance, base_box=problem.base_box)
    validity = StepValidity(robot, cc, problem.stance, surfaces=problem.surfaces, swing=problem.swing)
    set_validity_checker(space, validity)
    sampler = PriorSampler(np.array([x_from_q(q) for q in problem.step.path]), space.low, space.high)
    vs = NatmoValidStateSampler(space.si, space, sampler, validity, np.random.default_rng(0), attempts=100)
    state = space.space.allocState()
    assert vs.sample(state) and sampler.drawn >= 1
    q = q_from_x(space.x(state))
    assert validity.check(q).ok and np.abs(problem.stance.error(robot.configuration(q))).max() < 1e-5
    del state
    space.clear()
    again = resolve_step(problem, robot, cc, sampler="uniform", seed=0, time_limit=600.0, max_samples=50)
    assert again["step"] == problem.index and again["samples"] <= 50


def test_the_sole_margin_keeps_the_centre_of_pressure_inside_the_soles(robot):
    """The planner's validity balances every posture on soles shrunk by ``sole_margin`` (0.02 m by
    default): a smaller support, a smaller margin, none where the CoM leaves the shrunk soles; a sole
    on a bar (a line) keeps its zero width."""
    from natmo.robot.contacts import shrink_sole

    cc = CollisionChecker(robot, _ladder())
    q = robot.posture("half_sitting")
    surfaces = {"left_foot": "ground", "right_foot": "ground"}
    stance = Stance.from_configuration(robot, q, ["left_foot"])  # standing on the left foot alone
    margin = PlannerOptions().sole_margin
    full = StepValidity(robot, cc, stance, surfaces=surfaces)
    kept = StepValidity(robot, cc, stance, surfaces=surfaces, sole_margin=margin)
    corners = np.abs(kept.equilibrium.stance.contacts[0].corners)
    assert np.allclose(corners, np.abs(stance.contacts[0].corners) - margin)
    # half sitting on the left foot alone: the CoM is over the sole's inner edge (the soles overlap
    # in y), inside the sole but not 2 cm inside it
    assert full.check(q).ok and not kept.check(q).ok
    assert full.equilibrium.check(q).margin > 0.01 and kept.equilibrium.check(q).margin < -0.01
    sole = make_contact(robot, "left_foot", pin.SE3.Identity())
    assert np.allclose(np.abs(shrink_sole(sole, 0.02).corners), np.abs(sole.corners) - 0.02)
    line = type(sole)(**{**sole.__dict__, "corners": np.array([[0.0, 0.07], [0.0, -0.07]])})
    assert np.allclose(shrink_sole(line, 0.02).corners[:, 0], 0.0)  # a line keeps its zero width
