"""Terrains as contact surfaces: every shipped kind, its draws, its refusals, its contacts and its scene."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from natmo.errors import ConfigError
from natmo.robot import make_contact
from natmo.world.surfaces import Bar, Patch, polygon_area
from natmo.world.terrain import load_terrain, with_friction
from natmo.world.validity import CollisionChecker

KINDS = ["flat", "walk", "stairs", "stones", "ladder", "ladder-landing", "surfaces"]


@pytest.mark.parametrize("name", KINDS)
def test_every_shipped_terrain_is_surfaces_a_goal_and_a_scene(robot, name):
    from natmo.envs.scene import geom_name, terrain_scene

    t = load_terrain(name, seed=4)
    assert t.surfaces and t.goal is not None
    assert len({s.name for s in t.surfaces}) == len(t.surfaces)
    if t.goal.surface is not None:
        assert t.has_surface(t.goal.surface)
    model, names = terrain_scene(robot, t)
    import mujoco

    for s in t.surfaces:  # the same geometry in MuJoCo: each surface has its geom
        gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, names.surfaces[s.name])
        assert gid >= 0, s.name
        if isinstance(s, Bar):
            assert names.surfaces[s.name] == geom_name(s.name)
            assert model.geom_size[gid][0] == pytest.approx(s.radius)
    checker = CollisionChecker(robot, t)
    assert set(checker.surfaces) >= {s.name for s in t.surfaces if not getattr(s, "infinite", False)}


def test_seeded_parts_are_reproducible_and_differ_between_seeds():
    a, b, c = (load_terrain("stones", seed=s) for s in (3, 3, 4))
    assert a.fingerprint == b.fingerprint and a.fingerprint != c.fingerprint
    tops = lambda t: [round(s.height, 6) for s in t.patches]  # noqa: E731
    assert tops(a) == tops(b) != tops(c)
    for t in (a, c):
        stones = [s for s in t.patches if s.name.startswith("stone")]
        assert len(stones) == 12
        sides = [float(np.ptp(s.vertices[:, 0])) for s in stones]
        assert 0.2 - 1e-9 <= min(sides) and max(sides) <= 0.35 + 1e-9
        assert all(-0.05 - 1e-9 <= s.height <= 0.05 + 1e-9 for s in stones)
        assert t.floor == pytest.approx(-0.3)


def test_stairs_rise_to_a_landing_with_the_handrails_asked_for():
    t = load_terrain("stairs")
    treads = [s for s in t.patches if s.name.startswith("tread") or s.name == "landing"]
    assert [round(s.height, 6) for s in treads] == [round(0.14 * i, 6) for i in range(1, 6)]
    assert [b.name for b in t.bars] == ["handrail left", "handrail left top"]
    assert all(b.graspable and not b.standable for b in t.bars)
    both = load_terrain({**t.source, "stairs": {**t.source["stairs"], "handrails": 2}})
    assert len(both.bars) == 4 and t.goal.surface == "landing"


def test_a_ladder_has_rails_to_hold_and_a_landing_when_asked():
    plain = load_terrain("ladder", seed=0)
    rails = [b for b in plain.bars if b.name.startswith("rail")]
    assert len(rails) == 2 and all(b.graspable and not b.standable for b in rails)
    assert plain.goal.surface == "rung 3" and plain.climb_rungs == 4
    top = load_terrain("ladder-landing", seed=0)
    landing = top.surface("landing")
    assert isinstance(landing, Patch) and top.goal.surface == "landing"
    last = max(b.height for b in top.bars if b.name.startswith("rung"))
    assert landing.height > last  # the landing sits above the top rung
    assert max(float(b.b[2]) for b in top.bars) == pytest.approx(landing.height + 1.1)  # the rails run on


def _hand_written(**changes):
    doc = {
        "format": 1,
        "type": "surfaces",
        "surfaces": [
            {"type": "box", "name": "a", "center": [1.0, 0.0, 0.1], "size": [0.5, 0.5]},
            {"type": "box", "name": "b", "center": [2.0, 0.0, 0.2], "size": [0.5, 0.5]},
        ],
        "goal": {"surface": "b", "x": 2.0, "y": 0.0},
    }
    doc.update(changes)
    return doc


def test_surfaces_no_plan_can_use_are_refused_naming_them():
    load_terrain(_hand_written())
    overlap = _hand_written(
        surfaces=[
            {"type": "box", "name": "a", "center": [1.0, 0.0, 0.1], "size": [0.5, 0.5]},
            {"type": "box", "name": "b", "center": [1.2, 0.0, 0.3], "size": [0.5, 0.5]},
        ]
    )
    with pytest.raises(ConfigError, match=r"surfaces 'a' and 'b' overlap") as err:
        load_terrain(overlap)
    assert err.value.causes[0].kind == "overlap"
    down = _hand_written(
        surfaces=[{"type": "patch", "name": "roof", "corners": [[0, 0, 1], [0, 1, 1], [1, 1, 1], [1, 0, 1]]}]
    )
    with pytest.raises(ConfigError, match=r"surface 'roof' faces down"):
        load_terrain({**down, "goal": {"x": 1.0, "y": 0.0}})
    inside = _hand_written(obstacles=[{"name": "crate", "center": [2.0, 0.1], "size": [0.4, 0.4, 1.0]}])
    with pytest.raises(ConfigError, match=r"the goal \[2\.0, 0\.0\] lies inside obstacle 'crate'"):
        load_terrain(inside)
    with pytest.raises(ConfigError, match=r"goal.surface 'c' is not a surface"):
        load_terrain(_hand_written(goal={"surface": "c", "x": 2.0, "y": 0.0}))
    stand = _hand_written()
    stand["surfaces"] = [*stand["surfaces"], {"type": "bar", "name": "pole", "from": [0, 0, 0], "to": [0, 0, 1],
                                             "radius": 0.02, "standable": True}]  # fmt: skip
    with pytest.raises(ConfigError, match=r"bar 'pole' is standable but not horizontal"):
        load_terrain(stand)
    with pytest.raises(ConfigError, match=r"terrain: goal: give the goal as x and y, or as distance"):
        load_terrain({"format": 1, "type": "flat", "goal": {"x": 1.0, "distance": 2.0}})
    with pytest.raises(ConfigError, match=r"stones.size: must be \[low, high\] with low <= high, got \[0.3, 0.2\]"):
        src = load_terrain("stones").source
        load_terrain({**src, "stones": {**src["stones"], "size": [0.3, 0.2]}})


def test_a_sole_rests_on_a_bar_along_a_line_and_over_an_edge_on_the_overlap(robot, q_half):
    lad = load_terrain("ladder", seed=0)
    rung = lad.surface("rung 1")
    pose = pin.SE3(np.eye(3), rung.top([rung.center[0], 0.09, 0.0]))
    foot = with_friction(make_contact(robot, "left_foot", pose), lad, "rung 1")
    assert foot.corners.shape == (2, 2) and np.allclose(foot.corners[:, 0], 0.0, atol=1e-9)
    assert abs(foot.corners[0, 1] - foot.corners[1, 1]) == pytest.approx(0.14, abs=1e-6)  # the sole's width
    stones = load_terrain("stones", seed=0)
    stone = min((s for s in stones.patches if s.name.startswith("stone")), key=lambda s: np.ptp(s.vertices[:, 0]))
    full = make_contact(robot, "left_foot", pin.SE3(np.eye(3), stone.center))
    on = with_friction(full, stones, stone.name)
    side = float(np.ptp(stone.vertices[:, 0]))
    assert side < 0.24  # the stone is shorter than the sole: the support is the overlap
    assert abs(polygon_area(on.corners)) == pytest.approx(side * 0.14, rel=1e-6)
    assert on.friction == stone.friction
    ground = with_friction(make_contact(robot, "left_foot", pin.SE3.Identity()), load_terrain("flat"), "ground")
    assert len(ground.corners) == 4


def test_the_robot_starts_collision_free_on_every_terrain(robot, q_half):
    from natmo.robot import Stance
    from natmo.world.validity import StepValidity

    for name in KINDS:
        t = load_terrain(name, seed=1)
        stance = Stance.from_configuration(robot, q_half, ["left_foot", "right_foot"])
        start = t.surface_at(robot.frame_placement(q_half, "l_sole").translation)
        v = StepValidity(robot, CollisionChecker(robot, t), stance, surfaces={"left_foot": start, "right_foot": start})
        assert v.check(q_half).ok, (name, v.check(q_half).reason)
        assert not math.isnan(v.check(q_half).margin)
