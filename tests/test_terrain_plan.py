"""Terrains from configs and seeds; the Plan file format."""

from __future__ import annotations

import json

import numpy as np
import pytest

from natmo.errors import ConfigError, LibraryError
from natmo.world.plan import ContactChange, Plan, PlanStats, PlanStep, StepStats
from natmo.world.terrain import load_terrain, terrain_from_dict


def test_uneven_ladder_is_reproducible_from_its_seed():
    a, b, c = (load_terrain("ladder", seed=s) for s in (3, 3, 4))
    assert a.fingerprint == b.fingerprint != c.fingerprint
    offsets = a.ladder.offsets
    assert np.all(np.abs(offsets) <= 0.05) and np.ptp(offsets) > 0.01
    heights = [r.height for r in a.ladder.rungs]
    assert heights == pytest.approx([0.30 + 0.30 * i + o for i, o in enumerate(offsets)])
    # The rungs lie on the inclined rails: x grows with z / tan(75 deg).
    for r in a.ladder.rungs:
        assert r.center[0] == pytest.approx(0.35 + r.height / np.tan(np.radians(75.0)))
    assert terrain_from_dict(a.to_dict()).fingerprint == a.fingerprint
    even = load_terrain("ladder", offsets=np.zeros(8))
    assert [r.height for r in even.ladder.rungs] == pytest.approx([0.3 + 0.3 * i for i in range(8)])


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"spacing": -0.2}, r"^terrain: ladder.spacing: must be a number > 0, got -0.2$"),
        ({"rungs": 0}, r"^terrain: ladder.rungs: must be an integer in \[1, 100\], got 0$"),
        ({"rungs": 2.5}, r"^terrain: ladder.rungs: must be an integer in \[1, 100\], got 2.5$"),
        ({"uneven": 0.2}, r"^terrain: ladder.uneven: must be in \[0, spacing/2 = 0.15\), got 0.2$"),
        ({"inclination_deg": 120}, r"^terrain: ladder.inclination_deg: must be a number in \[30, 90\], got 120$"),
        ({"colour": "red"}, r"^terrain: ladder.colour: unknown key; allowed keys of ladder: \[.*'width'\], got 'red'$"),
    ],
)
def test_bad_ladder_configs_name_the_key(change, message):
    raw = {
        "format": 1,
        "type": "ladder",
        "ladder": {
            "rungs": 4,
            "spacing": 0.3,
            "first_height": 0.3,
            "inclination_deg": 80,
            "rung_radius": 0.02,
            "width": 0.6,
            "distance": 0.4,
            **change,
        },
    }
    with pytest.raises(ConfigError, match=message):
        load_terrain(raw, seed=0)


def test_unknown_terrain_and_type():
    with pytest.raises(ConfigError, match="unknown terrain 'moon'"):
        load_terrain("moon")
    kinds = r"\['flat', 'stairs', 'stones', 'ladder', 'surfaces'\]"
    with pytest.raises(ConfigError, match=rf"^terrain: type: must be one of {kinds}, got 'escalator'$"):
        load_terrain({"format": 1, "type": "escalator"})


def _plan(robot, q_half):
    pose = robot.frame_placement(q_half, "l_sole")
    path = np.stack([q_half, q_half])
    step = PlanStep(
        {"left_foot": pose},
        ContactChange("add", "right_foot", pose, "ground"),
        path,
        np.array([0.0, 0.5]),
        StepStats(samples=3, limb_travel={"left_leg": 0.5}),
    )
    terrain = load_terrain("ladder", seed=1)
    return Plan(robot.model_hash, terrain.to_dict(), [step], "uniform", 1, PlanStats(time=0.1, samples=3)), terrain


def test_plan_round_trips_and_refuses_other_robots_terrains_and_corruption(tmp_path, robot, q_half):
    plan, terrain = _plan(robot, q_half)
    path = plan.save(tmp_path / "p.json")
    back = Plan.load(path, robot=robot, terrain=terrain)
    assert np.array_equal(back.steps[0].path, plan.steps[0].path)
    assert back.steps[0].change.pose.isApprox(plan.steps[0].change.pose, 1e-12)
    assert back.steps[0].stance(robot).names == ("left_foot",) and back.duration == 0.5
    with pytest.raises(LibraryError, match="not this one"):
        Plan.load(path, terrain=load_terrain("ladder", seed=2))
    doc = json.loads(path.read_text())
    doc["robot_hash"] = "0" * 16
    (tmp_path / "other.json").write_text(json.dumps(doc))
    with pytest.raises(LibraryError, match="made for robot model '0000000000000000'"):
        Plan.load(tmp_path / "other.json", robot=robot)
    (tmp_path / "cut.json").write_text(path.read_text()[:100])
    with pytest.raises(LibraryError, match="corrupt or truncated"):
        Plan.load(tmp_path / "cut.json")
    doc["version"] = 99
    (tmp_path / "v.json").write_text(json.dumps(doc))
    with pytest.raises(LibraryError, match="version 99"):
        Plan.load(tmp_path / "v.json")
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temporary files


def test_kinds_are_enums_that_keep_their_strings(tmp_path, robot, q_half):
    from natmo.world.types import GROUND_LEVEL, ChangeKind, TerrainKind, surface_level, surface_name

    plan, terrain = _plan(robot, q_half)
    assert plan.steps[0].change.kind is ChangeKind.ADD and terrain.kind is TerrainKind.LADDER
    back = Plan.load(plan.save(tmp_path / "p.json"))
    assert back.steps[0].change.kind is ChangeKind.ADD
    assert json.loads((tmp_path / "p.json").read_text())["steps"][0]["change"]["kind"] == "add"
    for level in (GROUND_LEVEL, 0, 7):
        assert surface_level(surface_name(level)) == level
    assert surface_name("rung", 3) == "rung 3" and surface_name("ground") == "ground"
    for bad in ("rung", "rung x", "step 2", ""):
        with pytest.raises(ConfigError, match="not a surface name"):
            surface_level(bad)
    with pytest.raises(ConfigError, match="kind must be one of \\['add', 'remove'\\], got 'jump'"):
        ContactChange("jump", "right_foot")
    doc = json.loads((tmp_path / "p.json").read_text())
    doc["steps"][0]["change"]["kind"] = "jump"
    (tmp_path / "jump.json").write_text(json.dumps(doc))
    with pytest.raises(LibraryError, match="malformed plan.*got 'jump'"):
        Plan.load(tmp_path / "jump.json")
    with pytest.raises(ConfigError, match="terrain: no surface 'rung 99'"):
        terrain.surface_friction("rung 99")


def test_statistics_are_typed_and_round_trip(tmp_path, robot, q_half):
    plan, _ = _plan(robot, q_half)
    back = Plan.load(plan.save(tmp_path / "p.json"))
    assert back.stats == plan.stats
    assert json.dumps(back.steps[0].stats.to_dict()) == json.dumps(plan.steps[0].stats.to_dict())  # NaN != NaN
    assert back.steps[0].stats.samples == 3 and np.isnan(back.steps[0].stats.nominal_distance)
    doc = json.loads((tmp_path / "p.json").read_text())
    doc["steps"][0]["stats"]["sampels"] = 3  # a misspelt statistic is refused, not carried along
    (tmp_path / "typo.json").write_text(json.dumps(doc))
    with pytest.raises(LibraryError, match="unknown step statistics \\['sampels'\\]"):
        Plan.load(tmp_path / "typo.json")
