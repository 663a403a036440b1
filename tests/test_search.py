"""The contact search over surfaces: its costs decide a climb's order, it plans terrains no code was
written for, it refuses what no plan reaches, it stays within its budget, and it never asks which
kind of terrain it is on."""

from __future__ import annotations

import ast
import time
from pathlib import Path

import numpy as np
import pytest

from natmo.errors import InfeasibleError
from natmo.planner import PlannerOptions, load_terrain, plan_sequence, verify_plan
from natmo.planner.candidates import stance_cost
from natmo.planner.moves import FEET, Held, Search
from natmo.planner.search import check_terrain, stance_search
from natmo.robot import Robot, make_contact
from natmo.world.terrain import with_friction

CLOCK = {"time_limit": 600.0, "total_time": 3000.0}  # far off: the sample budgets bind
PLANNER = Path(__file__).resolve().parents[1] / "planner"


@pytest.fixture(scope="module")
def robot():
    return Robot.load("hrp2")


def _search(robot, terrain, options=None) -> Search:
    o = PlannerOptions() if options is None else options
    guide = check_terrain(robot, terrain, o)
    return Search(robot, terrain, "interpolated", 1.0, 0, o, None, None, None, time.perf_counter() + 60, guide)


def _on(s: Search, limb: str, surface: str, y: float) -> Held:
    """A limb on a bar at lateral offset ``y`` (feet on top, hands on the axis, facing it)."""
    import pinocchio as pin

    bar = s.terrain.surface(surface)
    point = bar.closest([bar.center[0], y, bar.center[2]])
    if limb in FEET:
        pose = pin.SE3(np.eye(3), point + [0.0, 0.0, bar.radius])
    else:
        pose = pin.SE3(pin.utils.rotate("y", -2.0), point)
    contact = with_friction(make_contact(s.robot, limb, pose), s.terrain, surface)
    return Held(contact, surface, float(pose.translation[2]))


def _climbing(s: Search, feet: tuple[int, int], hands: tuple[int, int]) -> dict[str, Held]:
    """Right and left foot on rungs ``feet``, right and left hand on rungs ``hands``."""
    return {
        "right_foot": _on(s, "right_foot", f"rung {feet[0]}", -0.09),
        "left_foot": _on(s, "left_foot", f"rung {feet[1]}", 0.09),
        "right_hand": _on(s, "right_hand", f"rung {hands[0]}", -0.25),
        "left_hand": _on(s, "left_hand", f"rung {hands[1]}", 0.25),
    }


def test_hands_low_over_the_next_rung_move_up_before_a_foot_by_their_cost(robot):
    """Both feet on rung 0, both hands on rung 2 (less than hand_rise above rung 1): the search sends
    a hand up first. Without the comfort terms (hand_rise 0, no min_hand_rise) a foot goes first: the
    order is the cost's, not a rule's."""
    terrain = load_terrain("ladder", seed=3)
    s = _search(robot, terrain)
    start = _climbing(s, (0, 0), (2, 2))
    rise = terrain.surface("rung 2").height - terrain.surface("rung 1").height
    assert rise < s.options.hand_rise  # low hands over the feet's next rung
    first = stance_search(s, start, set())[0]
    assert first[0].endswith("_hand") and first[1].surface in ("rung 3", "rung 4"), first
    plain = _search(robot, terrain, PlannerOptions(hand_rise=0.0, min_hand_rise=None))
    first = stance_search(plain, _climbing(plain, (0, 0), (2, 2)), set())[0]
    assert first[0].endswith("_foot") and first[1].surface == "rung 1", first


def test_the_comfort_terms_cost_what_they_say(robot):
    terrain = load_terrain("ladder", seed=3)
    s = _search(robot, terrain)
    w = s.options.comfort_weight
    level = _climbing(s, (1, 1), (4, 4))
    uneven = _climbing(s, (1, 0), (4, 4))
    dz = terrain.surface("rung 1").height - terrain.surface("rung 0").height
    # a hand that moves over uneven feet pays per 10 cm of their difference; a foot's move does not
    assert stance_cost(s, uneven, "right_hand") - stance_cost(s, level, "right_hand") == pytest.approx(
        w * dz / 0.1 + stance_cost(s, uneven, "right_foot") - stance_cost(s, level, "right_foot")
    )
    # soles on bars with one hand: ten weights per sole and missing hand
    one = {n: h for n, h in level.items() if n != "left_hand"}
    assert stance_cost(s, one, "right_foot") - stance_cost(s, level, "right_foot") == pytest.approx(20 * w, rel=1e-6)
    # hands low over the feet: squared per 10 cm below hand_rise
    low = _climbing(s, (1, 1), (3, 3))
    rise = terrain.surface("rung 3").height - (terrain.surface("rung 1").height + 0.02)
    expect = 2 * w * ((s.options.hand_rise - rise) / 0.1) ** 2
    expect += 2 * 10 * w * max(0.0, s.options.min_hand_rise - rise) / 0.05
    assert stance_cost(s, low, "right_foot") == pytest.approx(expect, rel=1e-6)


def test_the_planner_never_branches_on_the_terrains_kind():
    """No comparison in the search's modules reads a terrain's ``kind`` or names a terrain kind."""
    kinds = {"flat", "ladder", "stairs", "stones", "surfaces"}
    found = []
    for path in sorted(PLANNER.glob("*.py")):
        if path.name == "cli.py":  # the command line describes its terrain option, it does not plan
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.Compare | ast.If | ast.IfExp | ast.Match):
                continue
            for sub in ast.walk(node):
                if isinstance(sub, ast.Attribute) and sub.attr == "kind" and "terrain" in ast.unparse(sub.value):
                    found.append(f"{path.name}:{node.lineno}: {ast.unparse(node)[:80]}")
                if isinstance(sub, ast.Name | ast.Attribute) and "TerrainKind" in ast.unparse(sub):
                    found.append(f"{path.name}:{node.lineno}: {ast.unparse(node)[:80]}")
                if isinstance(sub, ast.Constant) and sub.value in kinds:
                    found.append(f"{path.name}:{node.lineno}: {ast.unparse(node)[:80]}")
    assert not found, found


def test_a_terrain_written_by_hand_is_planned(robot, tmp_path):
    """A ladder's three rungs beside a low step, as surfaces no generator made: the search climbs the
    step and the rungs to stand on the top rung with its hands on a bar above it."""
    doc = {
        "format": 1,
        "type": "surfaces",
        "surfaces": [
            {"type": "box", "name": "step", "center": [0.45, 0.0, 0.12], "size": [0.4, 0.7]},
            *(
                {
                    "type": "bar",
                    "name": f"bar {i}",
                    "from": [0.75 + 0.08 * i, -0.3, 0.42 + 0.3 * i],
                    "to": [0.75 + 0.08 * i, 0.3, 0.42 + 0.3 * i],
                    "radius": 0.02,
                    "standable": True,
                }
                for i in range(6)
            ),  # fmt: skip
        ],
        "goal": {"surface": "bar 1", "x": 0.83, "y": 0.0, "tolerance": 0.4},
    }
    terrain = load_terrain(doc)
    plan = plan_sequence(terrain, robot=robot, sampler="interpolated", seed=0, options=PlannerOptions(max_samples=400),
                         **CLOCK)  # fmt: skip
    surfaces = [st.change.target for st in plan.steps if st.change.kind == "add" and st.change.name.endswith("foot")]
    assert "step" in surfaces and surfaces[-2:] == ["bar 1", "bar 1"], surfaces
    assert verify_plan(plan, robot) == []


def test_a_goal_beyond_the_step_budget_is_refused_at_once_with_the_figures(robot):
    far = load_terrain({"format": 1, "type": "flat", "goal": {"distance": 50.0}})
    t0 = time.perf_counter()
    expect = (
        r"the goal is 49.85 m of footholds away: at most 0.45 m a step, that is at least 444 steps, more than "
        r"the step budget \(PlannerOptions.max_steps 200\)"
    )
    with pytest.raises(InfeasibleError, match=expect) as err:
        plan_sequence(far, robot=robot, sampler="interpolated", **CLOCK)
    assert [c.kind for c in err.value.causes] == ["budget"] and err.value.plan is None
    assert time.perf_counter() - t0 < 60  # refused before any search (a bound, not a timing)
    with pytest.raises(InfeasibleError, match=r"search budget spent after 1 moves"):  # a larger budget: it searches
        plan_sequence(far, robot=robot, sampler="interpolated", options=PlannerOptions(max_steps=1000, max_moves=1),
                      **CLOCK)  # fmt: skip


def test_a_search_out_of_moves_keeps_its_partial_plan(robot):
    """The budget binds after three moves: the search says so and ``err.plan`` holds the steps of the
    stance it got nearest the goal (a real search, no mock)."""
    terrain = load_terrain({"format": 1, "type": "flat", "goal": {"distance": 2.0}})
    expect = r"search budget spent after 3 moves \(PlannerOptions.max_moves 3\)"
    with pytest.raises(InfeasibleError, match=expect) as err:
        plan_sequence(terrain, robot=robot, sampler="interpolated", options=PlannerOptions(max_moves=3), **CLOCK)
    partial = err.value.plan
    assert partial is not None and len(partial.steps) == 6 and not partial.stats.success
    base = partial.steps[-1].path[-1][:2]
    assert 0.2 < base[0] < 1.5  # three moves on from the start, short of the goal at 2 m


def test_a_grasp_beside_soles_that_hold_the_robot_keeps_it_supported(robot):
    """Soles on the ground that hold a 5 cm disc of centres of mass hold it with a hand on a rung
    beside them (a grasp may carry nothing), as the support LP says."""
    from natmo.planner.candidates import _supported
    from natmo.planner.moves import stance_of
    from natmo.robot.support import support_margin

    terrain = load_terrain("ladder", seed=3)
    s = _search(robot, terrain)
    q0 = robot.posture("half_sitting")
    feet = {}
    for f in FEET:
        pose = robot.frame_placement(q0, robot.contact_spec(f).frame)
        feet[f] = Held(with_friction(make_contact(robot, f, pose), terrain, "ground"), "ground", 0.0)
    with_hand = {**feet, "right_hand": _on(s, "right_hand", "rung 2", -0.25)}
    assert _supported(s, feet) and _supported(s, with_hand)
    assert support_margin(stance_of(with_hand), robot.mass, bound_scale=s.options.load_safety) >= 0.0
    # one sole alone does not hold the disc; a hand beside it is left to the LP, which decides
    one = {"left_foot": feet["left_foot"], "right_hand": with_hand["right_hand"]}
    lp = support_margin(stance_of(one), robot.mass, bound_scale=s.options.load_safety) >= s.options.support_margin
    assert _supported(s, one) == lp


def test_the_moves_of_a_stance_are_the_same_from_its_cache(robot):
    """A stance's moves, ranked once per search and kept for the stance searches after a failed move,
    are the moves computed afresh; a struck move is passed over in both."""
    from natmo.planner.candidates import candidate_moves

    terrain = load_terrain("ladder", seed=3)
    s = _search(robot, terrain)
    start = _climbing(s, (0, 0), (2, 2))
    first = candidate_moves(s, start)
    again = candidate_moves(s, start)
    fresh = candidate_moves(_search(robot, terrain), start)
    key = lambda moves: [(limb, t.surface, tuple(np.round(t.pose.translation, 6)), round(e, 9)) for limb, t, e in moves]  # noqa: E731
    assert key(first) == key(again) == key(fresh)
    struck = first[0]
    left = candidate_moves(s, start, exclude=lambda limb, t: limb == struck[0] and t is struck[1])
    assert all(t is not struck[1] for _, t, _ in left)
    assert len(left) == len(first)  # the next candidate of that limb takes its place
