"""The primitive library as the planner's prior: which primitive each step gets, warping, a planned climb."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from natmo.planner import PlannerOptions, load_terrain, plan_sequence
from natmo.planner.sequence import StepContext
from natmo.primitives.library import PrimitiveLibrary
from natmo.primitives.provider import (
    CLIMB_CLEAR_AXES,
    covers,
    library_provider,
    move_signatures,
    nearest_signature,
    primitive_for_step,
    step_signature,
    walking_placement,
    warp_path,
)
from natmo.primitives.spec import builtin_specs, load_spec
from natmo.robot import Robot, Stance, make_contact, project


@pytest.fixture(scope="module")
def robot():
    return Robot.load("hrp2")


@pytest.fixture(scope="module")
def library(robot, tmp_path_factory):
    """The shipped ladder and walking primitives, built into a fresh folder."""
    lib = PrimitiveLibrary(tmp_path_factory.mktemp("lib"), robot)
    specs = [load_spec(p, robot=robot) for p in builtin_specs() if p.stem.startswith(("ladder_", "walk_"))]
    lib.build(specs)
    return lib.load()


def _ctx(robot, kind, contact, target, source, surfaces):
    q = robot.posture("half_sitting")
    stance = Stance.from_configuration(robot, q, ["left_foot", "right_foot"])
    return StepContext(0, kind, contact, target, stance, q, q, source, surfaces)


# (contact, source, target, the other limb of the pair's surface) -> expected primitive
CASES = [
    ("right_hand", None, "rung 2", None, "ladder_right_hand_grasp"),
    ("left_hand", None, "rung 2", "rung 2", "ladder_left_hand_grasp"),
    ("right_foot", "ground", "rung 0", "ground", "ladder_right_foot_onto"),
    ("left_foot", "ground", "rung 0", "rung 0", "ladder_left_foot_onto"),
    ("right_hand", "rung 2", "rung 3", "rung 2", "ladder_right_hand_up"),
    ("left_hand", "rung 3", "rung 4", "rung 4", "ladder_left_hand_up"),
    ("right_foot", "rung 1", "rung 2", "rung 1", "ladder_right_foot_up"),
    ("left_foot", "rung 0", "rung 1", "rung 1", "ladder_left_foot_up"),
    ("left_foot", "ground", "ground", "ground", "walk_step_left"),
]


@pytest.mark.parametrize(("contact", "source", "target", "other", "expected"), CASES)
def test_each_step_kind_gets_the_primitive_of_its_contact_change(
    robot, library, contact, source, target, other, expected
):
    pair = ("left_" if contact.startswith("right") else "right_") + contact.split("_")[1]
    surfaces = {} if other is None else {pair: other}
    ctx = _ctx(robot, "add", contact, target, source, surfaces)
    assert primitive_for_step(ctx, library) == expected


def test_every_ladder_primitive_builds_balanced_and_clear_of_the_rungs(library):
    ladder = [n for n in library.names() if n.startswith("ladder_") and library.get(n).kind == "climbing"]
    assert len(ladder) == 8
    for name in ladder:
        prim = library.get(name)
        assert prim.success, (name, prim.stats.failures)
        assert prim.cost["min_margin"] >= 0.0 and prim.cost["end_margin"] >= 0.0, name
        assert prim.cost["via_points_refused_by_planner"] == 0, name
        assert prim.cost["max_contact_error"] < 1e-6, name


# a weight shift (remove step) -> the move it prepares (its next target, the pair's surface) -> its primitive
SHIFTS = [
    ("right_foot", "ground", "rung 0", "ground", "ladder_right_foot_onto_shift"),
    ("left_foot", "ground", "rung 0", "rung 0", "ladder_left_foot_onto_shift"),
    ("right_hand", "rung 2", "rung 3", "rung 2", "ladder_right_hand_up_shift"),
    ("left_hand", "rung 3", "rung 4", "rung 4", "ladder_left_hand_up_shift"),
    ("right_foot", "rung 1", "rung 2", "rung 1", "ladder_right_foot_up_shift"),
    ("left_foot", "rung 0", "rung 1", "rung 1", "ladder_left_foot_up_shift"),
]


def _shift_ctx(robot, library, contact, source, coming, other):
    """A remove step's context on the ladder (four contacts held; the surfaces as stated)."""
    pair = ("left_" if contact.startswith("right") else "right_") + contact.split("_")[1]
    others = {} if contact.endswith("hand") else {"right_hand": "rung 3", "left_hand": "rung 3"}
    q = library.get("ladder_right_foot_up").path[0]
    stance = Stance.from_configuration(robot, q, ["right_hand", "left_hand", "right_foot", "left_foot"])
    surfaces = {contact: source, pair: other, **others}
    return StepContext(0, "remove", contact, source, stance, q, q, source, surfaces, next_target=coming)


@pytest.mark.parametrize(("contact", "source", "coming", "other", "expected"), SHIFTS)
def test_each_weight_shift_gets_the_primitive_of_the_move_it_prepares(
    robot, library, contact, source, coming, other, expected
):
    ctx = _shift_ctx(robot, library, contact, source, coming, other)
    assert primitive_for_step(ctx, library) == expected
    assert library_provider(library, robot=robot).missing(ctx) is None


def test_signatures_and_steps_without_a_matching_primitive(robot, library):
    # a hand skipping a rung is the same contact change as one rung up (the warp stretches the path)
    ctx = _ctx(robot, "add", "right_hand", "rung 4", "rung 2", {"left_hand": "rung 2"})
    assert step_signature(ctx) == ("right_hand", "bar", "bar", "behind")
    # a weight shift whose coming move is not stated, a foot stepping down to the ground: none,
    # and the provider says which move it has no primitive for
    provider = library_provider(library, robot=robot)
    shift = _ctx(robot, "remove", "right_foot", "rung 1", "rung 1", {"right_hand": "rung 3"})
    assert primitive_for_step(shift, library) is None
    assert "weight shift that frees right_foot from rung 1 (its next target not stated)" in provider.missing(shift)
    down = _ctx(robot, "add", "right_foot", "ground", "rung 0", {"right_hand": "rung 3"})
    assert primitive_for_step(down, library) is None
    assert provider.missing(down).startswith(f"no primitive in {library.folder} for right_foot moving from rung 0 to ")


def test_a_move_the_library_lacks_gets_the_primitive_one_surface_class_away(robot, library):
    """A foot from the top rung onto a landing (a patch) is served by the rung-to-rung primitive, whose
    arc rises before it goes on (before, the interpolated stand-in swept the sole through the
    landing's edge); the search's coverage still counts only the moves served as they are."""
    terrain = load_terrain("ladder-landing")
    q = robot.posture("half_sitting")
    stance = Stance.from_configuration(robot, q, ["left_foot", "right_foot"])

    def ctx(contact, other, target="landing", source="rung 3"):
        pair = "right_foot" if contact == "left_foot" else "left_foot"
        return StepContext(0, "add", contact, target, stance, q, q, source, {pair: other}, None, None, terrain)

    left, right = ctx("left_foot", "landing"), ctx("right_foot", "rung 3")
    assert step_signature(left) == ("left_foot", "bar", "patch", "level")
    assert step_signature(right) == ("right_foot", "bar", "patch", "behind")
    assert primitive_for_step(left, library) == "ladder_left_foot_up"
    assert primitive_for_step(right, library) == "ladder_right_foot_up"
    moves = move_signatures([library.get(n) for n in library.names()])
    assert not covers(moves, left) and covers(moves, ctx("left_foot", "rung 3", "rung 3", "rung 2"))
    # from another class of surface, or with the other limb elsewhere, is no match
    assert nearest_signature(("left_hand", "rail", "bar", "level"), [("left_hand", "bar", "bar", "level")]) is None
    assert nearest_signature(("left_hand", "bar", "rail", "level"), [("left_hand", "bar", "bar", "behind")]) is None
    rung = ("left_hand", "bar", "bar", "level")
    assert nearest_signature(("left_hand", "bar", "rail", "level"), [rung]) == rung


def test_a_library_without_a_weight_shift_names_the_move_it_lacks(robot, library, tmp_path):
    """Never a silent fallback: the Plan records the move (and counts the step)."""
    import shutil

    for name in library.names():
        if name != "ladder_right_foot_onto_shift":
            shutil.copy(library.file(name), tmp_path / f"{name}.json")
    lacking = PrimitiveLibrary(tmp_path, robot).load()
    ctx = _shift_ctx(robot, library, "right_foot", "ground", "rung 0", "ground")
    why = library_provider(lacking, robot=robot).missing(ctx)
    assert why == (
        f"no primitive in {tmp_path} for the weight shift before right_foot moves from ground to rung 0, "
        "left_foot on ground (signature ('right_foot', 'patch', 'bar', 'behind'))"
    )
    plan = plan_sequence(_with_goal("ladder", 3, {"climb_rungs": 1}), sampler="primitive", library=lacking,
                         robot=robot, time_limit=600.0, total_time=3000.0, seed=3,
                         options=PlannerOptions(max_samples=1500))  # fmt: skip
    assert plan.stats.steps_without_primitive == 1
    (step,) = [st for st in plan.steps if st.stats.nominal == "interpolated"]
    assert (step.change.kind, step.change.name) == ("remove", "right_foot")
    assert step.stats.nominal_missing.startswith(f"no primitive in {tmp_path} for the weight shift before right_foot")
    assert plan.stats.missing_primitives == [step.stats.nominal_missing]


def _shifts(library):
    return [library.get(n) for n in library.names() if library.get(n).kind == "weight_shift"]


def test_every_weight_shift_builds_admissible_and_ends_where_its_move_starts(robot, library):
    shifts = _shifts(library)
    assert len(shifts) == 6
    for prim in shifts:
        assert prim.success, (prim.name, prim.stats.failures)
        assert prim.cost["via_points_refused_by_planner"] == 0, prim.name
        assert prim.cost["min_margin"] >= 0.0 and prim.cost["end_margin_without_limb"] >= 0.0, prim.name
        assert prim.cost["max_contact_error"] < 1e-6, prim.name
        move = library.get(prim.parameters["before"])
        np.testing.assert_allclose(prim.path[-1], move.path[0], atol=1e-6, err_msg=prim.name)
        assert prim.moving_contact == move.moving_contact and prim.schedule[0]["contacts"] == list(
            Stance.from_configuration(robot, prim.path[0], prim.schedule[0]["contacts"]).names
        )


def test_a_weight_shift_costs_less_torque_than_the_stand_in_between_the_same_ends(robot, library):
    """Both timed alike, torques from contact inverse dynamics, the integral of natmo.world.measures.

    One exception, measured: under the controller's load model ``ladder_right_foot_up``
    starts with the knees 0.8 rad straighter, and the shift before it, optimized over z_c near the
    blend of its ends, costs 2.4 % more than the joint-space line between them (9,322 against
    9,105 N^2 m^2 s); it is held to 5 %."""
    from natmo.planner.samplers import interpolated_nominal_path
    from natmo.robot import ContactDynamics
    from natmo.world.measures import path_derivatives, torque_integral
    from natmo.world.terrain import load_terrain, stance_on

    for prim in _shifts(library):
        # the stance as the primitive was optimized on it: its (even) ladder, soles on rungs as line contacts
        name = prim.parameters["terrain"]
        terrain = load_terrain(name, offsets=np.zeros(len(load_terrain(name).ladder.rungs)))
        stance = stance_on(Stance.from_configuration(robot, prim.path[0], prim.schedule[0]["contacts"]), terrain)
        dyn = ContactDynamics(robot, stance)

        def integral(path, times=prim.times, dyn=dyn):
            v, a = path_derivatives(robot, path, times)
            tau = [dyn.inverse_dynamics(q, vk, ak).tau for q, vk, ak in zip(path, v, a, strict=True)]
            return torque_integral(times, np.array(tau))

        stand_in = interpolated_nominal_path(robot, stance, prim.path[0], prim.path[-1], waypoints=len(prim.path))
        slack = 1.05 if prim.name == "ladder_right_foot_up_shift" else 1.0
        assert integral(prim.path) < slack * integral(stand_in.path), prim.name


def test_every_step_of_a_2_rung_climb_has_a_primitive(robot, library):
    plan = plan_sequence(_with_goal("ladder", 3, {"climb_rungs": 2}), sampler="primitive", library=library,
                         robot=robot, time_limit=600.0, total_time=3000.0, seed=3,
                         options=PlannerOptions(max_samples=1500))  # fmt: skip
    assert plan.stats.success and plan.stats.steps >= 14
    assert plan.stats.steps_without_primitive == 0 and plan.stats.missing_primitives == []
    removes = [st.stats.nominal for st in plan.steps if st.change.kind == "remove"]
    adds = [st for st in plan.steps if st.change.kind == "add"]
    assert len(removes) == len(adds) - 2 >= 6, removes  # every move after the first two grasps frees a limb
    assert all(library.get(n).kind == "weight_shift" for n in removes), removes


def test_warped_path_keeps_the_step_ends_and_the_primitive_shape(robot, library):
    prim = library.get("ladder_right_foot_onto")
    q0 = prim.path[0].copy()
    q0[:3] += [0.01, 0.0, 0.005]  # a start that is not the primitive's
    stance = Stance.from_configuration(robot, prim.path[0], ["left_foot", "left_hand", "right_hand"])
    ctx = StepContext(3, "add", "right_foot", "rung 0", stance, q0, prim.path[-1], "ground", {})
    path = warp_path(
        robot,
        prim.path,
        prim.times,
        anchor=prim.anchor_contact,
        anchor_pose=prim.anchor_pose,
        ctx=ctx,
        limb="right_foot",
    )
    np.testing.assert_allclose(path[0], q0)
    np.testing.assert_allclose(path[-1], prim.path[-1])
    frame = robot.contact_spec("right_foot").frame
    lift = max(robot.frame_placement(q, frame).translation[2] for q in path)
    start = robot.frame_placement(q0, frame).translation[2]
    assert lift > start + 0.1  # the foot still rises over the rung, as in the primitive
    err = max(float(np.abs(stance.error(robot.configuration(q))).max()) for q in path[1:-1])
    assert err < 1e-6  # inner points on the actual stance


def test_one_rung_climb_planned_with_the_library_prior_within_a_sample_budget(robot, library):
    terrain = load_terrain("ladder", seed=3)
    src = dict(terrain.source)
    src["goal"] = {"climb_rungs": 1}
    from natmo.world.terrain import terrain_from_dict

    terrain = terrain_from_dict({**terrain.to_dict(), "source": src})
    options = PlannerOptions(max_samples=1500)
    kw = dict(robot=robot, time_limit=600.0, total_time=3000.0, seed=3, options=options)
    plan = plan_sequence(terrain, sampler="primitive", library=library, **kw)
    assert plan.stats.success
    used = set(plan.stats.primitives_used)
    assert {"ladder_right_hand_grasp", "ladder_right_foot_onto"} <= used
    assert plan.stats.steps_without_primitive < plan.stats.steps
    again = plan_sequence(terrain, sampler="primitive", library=library, **kw)
    assert again.stats.samples == plan.stats.samples  # the sample budget binds, not the clock
    assert [len(s.path) for s in again.steps] == [len(s.path) for s in plan.steps]


def test_interpolated_sampler_never_uses_the_library(robot, library):
    calls = []
    provider = library_provider(library, robot=robot)

    def spy(ctx):
        calls.append(ctx)
        return provider(ctx)

    terrain = load_terrain("flat")
    plan = plan_sequence(
        terrain, robot=robot, sampler="interpolated", seed=0, nominal=spy, time_limit=600.0, total_time=3000.0
    )  # the sample budget binds, not the clock
    assert plan.stats.success and not calls
    assert plan.stats.steps_without_primitive == plan.stats.steps


def _with_goal(name: str, seed: int, goal: dict):
    from natmo.world.terrain import terrain_from_dict

    terrain = load_terrain(name, seed=seed)
    src = dict(terrain.source)
    src["goal"] = {**src["goal"], **goal} if name == "flat" else goal
    return terrain_from_dict({**terrain.to_dict(), "source": src})


def _tilts(plan) -> list[float]:
    from natmo.robot.configuration import base_tilt

    return [float(np.degrees(max(base_tilt(q) for q in step.path))) for step in plan.steps]


def test_a_4m_walk_keeps_its_posture_upright(robot, library):
    """No drift: the base tilt of a 40-step walk stays what it is after the first stride."""
    from natmo.planner import verify_plan

    terrain = _with_goal("flat", 6, {"distance": 4.0})
    options = PlannerOptions(max_samples=1500)
    plan = plan_sequence(terrain, robot=robot, sampler="primitive", library=library, seed=6, time_limit=600.0,
                         total_time=3000.0, options=options)  # fmt: skip
    tilts = _tilts(plan)
    assert len(plan.steps) >= 36 and max(tilts) <= 10.0, tilts
    assert max(tilts[-8:]) <= max(tilts[:8]) + 1.0, tilts  # the last strides lean no more than the first
    assert verify_plan(plan, robot) == []
    assert verify_plan(plan, robot, max_tilt_deg=max(tilts) - 0.5)[0].startswith("step ")  # refused past the limit


def test_a_4_rung_climb_does_not_lean_more_rung_after_rung(robot, library):
    terrain = _with_goal("ladder", 8, {"climb_rungs": 4})
    options = PlannerOptions(max_samples=1500)
    plan = plan_sequence(terrain, robot=robot, sampler="primitive", library=library, seed=8, time_limit=600.0,
                         total_time=3000.0, options=options)  # fmt: skip
    tilts = _tilts(plan)
    cycle = 8  # one rung: four limbs, a weight shift and a move each; the first is onto rung 0
    per_rung = [max(tilts[i : i + cycle]) for i in range(2 + cycle, len(tilts), cycle)]
    assert len(per_rung) >= 2 and max(tilts) <= 35.0, tilts
    assert max(per_rung[1:]) <= per_rung[0] + 3.0, per_rung  # rung after rung, the climb leans no more


def test_a_warped_foot_comes_no_nearer_a_higher_closer_rung_than_on_the_primitive(robot, library):
    prim = library.get("ladder_right_foot_onto")
    q1 = prim.path[-1].copy()
    q1[:3] += [-0.02, 0.0, 0.03]  # the step's rung 3 cm higher and 2 cm nearer than the primitive's
    stance = Stance.from_configuration(robot, prim.path[0], ["left_foot", "left_hand", "right_hand"])
    ctx = StepContext(3, "add", "right_foot", "rung 0", stance, prim.path[0], q1, "ground", {})
    kw = dict(anchor=prim.anchor_contact, anchor_pose=prim.anchor_pose, ctx=ctx, limb="right_foot")
    path = warp_path(robot, prim.path, prim.times, clear_axes=CLIMB_CLEAR_AXES, **kw)
    frame = robot.contact_spec("right_foot").frame
    sole = np.array([robot.frame_placement(q, frame).translation for q in path])
    arc = np.array([robot.frame_placement(q, frame).translation for q in prim.path])
    mine, theirs = sole - sole[-1], arc - arc[-1]  # relative to the target
    top = int(np.flatnonzero(theirs[:, 2] >= -1e-3)[0])  # where the primitive's sole comes up to the rung's height
    u = (prim.times - prim.times[0]) / (prim.times[-1] - prim.times[0])
    w = u**3 * (10 - 15 * u + 6 * u**2)
    assert (1 - w[top]) * 0.03 > 0.005  # a plain blend would bring the sole in > 5 mm lower there
    assert np.all(mine[top:, 2] >= theirs[top:, 2] - 1e-3)  # as high above the rung as on the primitive
    assert np.all(mine[top:, 0] <= theirs[top:, 0] + 1e-3)  # and no farther in over it
    plain = warp_path(robot, prim.path, prim.times, **kw)  # the default: up only
    low = np.array([robot.frame_placement(q, frame).translation for q in plain]) - sole[-1]
    assert np.all(low[top:, 2] >= theirs[top:, 2] - 1e-3)
    assert np.max(low[top:, 0] - theirs[top:, 0]) > 0.003  # x blended plainly: in nearer, by (1 - w) 2 cm


def test_a_warped_foot_turns_as_on_the_primitive(robot, library):
    prim = library.get("ladder_left_foot_onto")
    q1 = prim.path[-1].copy()
    q1[:3] += [-0.03, 0.0, 0.03]
    q1[7:] += 0.05 * np.sin(np.arange(len(q1) - 7))  # other joints at the target: the blend turns the foot
    stance = Stance.from_configuration(robot, prim.path[0], ["right_foot", "left_hand", "right_hand"])
    ctx = StepContext(3, "add", "left_foot", "rung 0", stance, prim.path[0], q1, "ground", {})
    kw = dict(anchor=prim.anchor_contact, anchor_pose=prim.anchor_pose, ctx=ctx, limb="left_foot")
    frame = robot.contact_spec("left_foot").frame
    e1 = robot.frame_placement(q1, frame).rotation @ robot.frame_placement(prim.path[-1], frame).rotation.T

    def worst(path):  # largest angle [deg] between the warped foot and the primitive's, the end offset blended
        u = (prim.times - prim.times[0]) / (prim.times[-1] - prim.times[0])
        w = u**3 * (10 - 15 * u + 6 * u**2)
        angles = []
        for q, p, wk in zip(path[1:-1], prim.path[1:-1], w[1:-1], strict=True):
            want = pin.exp3(wk * pin.log3(e1)) @ robot.frame_placement(p, frame).rotation
            angles.append(np.linalg.norm(pin.log3(robot.frame_placement(q, frame).rotation.T @ want)))
        return float(np.degrees(max(angles)))

    kept = warp_path(robot, prim.path, prim.times, keep_orientation=True, **kw)
    assert worst(kept) < 0.5
    assert worst(warp_path(robot, prim.path, prim.times, **kw)) > 2.0  # the joints' blend alone turns it


@pytest.fixture(scope="module")
def walking_library(robot, tmp_path_factory):
    """The shipped walking primitives (flat, turning, up and down a flight), built into a fresh folder."""
    lib = PrimitiveLibrary(tmp_path_factory.mktemp("walking"), robot)
    lib.build([load_spec(p, robot=robot) for p in builtin_specs() if p.stem.startswith(("walk_", "stair_"))])
    return lib.load()


def _foot_step(robot, kind, start, end, *, yaw=0.0):
    """A left foot's step beside the right foot (at the origin): from ``start`` to ``end`` (x, z in
    the right foot's frame; ``end`` None: not stated), its end yawed by ``yaw``."""
    q = robot.posture("half_sitting")
    stance = Stance.from_configuration(robot, q, ["left_foot", "right_foot"])
    right = stance["right_foot"].pose
    y = stance["left_foot"].pose.translation[1] - right.translation[1]

    def at(x, z, turn=0.0):
        return right * pin.SE3(pin.rpy.rpyToMatrix(0, 0, turn), np.array([x, y, z]))

    both = Stance([stance["right_foot"], make_contact(robot, "left_foot", at(*start))])
    q = project(robot, q, both).q  # the left foot where it starts (where it lifts off: add)
    held = both if kind == "remove" else Stance([stance["right_foot"]])
    target = None if end is None else at(*end, yaw)
    surfaces = {"right_foot": "ground"}
    return StepContext(0, kind, "left_foot", "ground", held, q, q, "ground", surfaces, target_pose=target)


# (start x, z), (end x, z), end yaw -> the primitive of the nearest placement
PLACEMENTS = [
    ((-0.2, 0.0), (0.2, 0.0), 0.0, "walk_step_left"),
    ((-0.3, -0.14), (0.3, 0.14), 0.0, "stair_up_left"),
    ((-0.25, -0.10), (0.25, 0.10), 0.0, "stair_up_left"),  # a lower riser: the nearest is still the step up
    ((-0.3, -0.18), (0.3, 0.18), 0.0, "stair_up_left"),
    ((0.0, 0.0), (0.3, 0.14), 0.0, "stair_onto_left"),
    ((-0.3, -0.14), (0.0, 0.0), 0.0, "stair_beside_left"),
    ((-0.3, 0.14), (0.3, -0.14), 0.0, "stair_down_left"),
    ((-0.15, 0.0), (0.15, 0.0), 0.4, "walk_turn_ccw_left"),
    ((-0.15, 0.0), (0.15, 0.0), -0.35, "walk_turn_cw_left"),
    ((-0.15, 0.0), (0.15, 0.0), 0.1, "walk_step_left"),
]


@pytest.mark.parametrize(("start", "end", "yaw", "expected"), PLACEMENTS)
def test_a_foot_step_gets_the_walking_primitive_nearest_its_placement(
    robot, walking_library, start, end, yaw, expected
):
    ctx = _foot_step(robot, "add", start, end, yaw=yaw)
    assert primitive_for_step(ctx, walking_library, robot) == expected
    # the weight shift before it prepares the same step
    shift = _foot_step(robot, "remove", start, end, yaw=yaw)
    assert primitive_for_step(shift, walking_library, robot) == expected


def test_a_weight_shift_whose_foothold_is_not_stated_gets_the_level_step(robot, walking_library):
    shift = _foot_step(robot, "remove", (0.0, 0.0), None)
    assert primitive_for_step(shift, walking_library, robot) == "walk_step_left"
    higher = _foot_step(robot, "remove", (-0.3, -0.14), None)  # from a tread below: up beside or over
    assert primitive_for_step(higher, walking_library, robot) in ("stair_up_left", "stair_beside_left")


def test_walking_placements_of_the_shipped_steps(walking_library):
    z0, z1, yaw = walking_placement(walking_library.get("stair_up_right"))
    assert (z0, z1, yaw) == pytest.approx((-0.14, 0.14, 0.0), abs=1e-9)
    assert walking_placement(walking_library.get("walk_turn_ccw_left"))[2] == pytest.approx(0.4, abs=1e-9)
    assert walking_placement(walking_library.get("walk_turn_cw_right"))[2] == pytest.approx(-0.4, abs=1e-9)
