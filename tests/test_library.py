"""Primitive specs, files and the library: round trip, refusals, caching, bad input, the CLI."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from natmo.cli import main
from natmo.errors import ConfigError, InfeasibleError, LibraryError
from natmo.primitives.library import PRIMITIVE_VERSION, Primitive, PrimitiveLibrary, PrimitiveStats, build_primitive
from natmo.primitives.spec import builtin_specs, load_spec, parse_spec

NAMES = {
    "walk_step_left",
    "walk_step_right",
    "ladder_left_hand_up",
    "ladder_right_hand_up",
    "ladder_left_foot_up",
    "ladder_right_foot_up",
    "ladder_right_hand_grasp",
    "ladder_left_hand_grasp",
    "ladder_right_foot_onto",
    "ladder_left_foot_onto",
}


def small_walk(name: str = "walk_test", via_points: int = 8, **params) -> dict:
    return {
        "format": 1,
        "name": name,
        "kind": "walking",
        "parameters": {"side": "left", "via_points": via_points, **params},
        "objective": {"torque_vars": ["com_z"], "momentum_vars": ["body_pitch", "RARM_JOINT0", "LARM_JOINT0"]},
    }


@pytest.fixture(scope="module")
def built(robot, tmp_path_factory):
    folder = tmp_path_factory.mktemp("lib")
    lib = PrimitiveLibrary(folder, robot)
    status = lib.build([parse_spec(small_walk(), robot=robot)])
    return lib, status


def test_shipped_specs_parse(robot):
    specs = [load_spec(p, robot=robot) for p in builtin_specs()]
    assert NAMES <= {s.name for s in specs}
    walk = next(s for s in specs if s.name == "walk_step_left")
    assert walk.walking_params().via_points == 70


def test_build_writes_a_file_that_round_trips(robot, built):
    lib, status = built
    assert status["walk_test"].startswith("built")
    prim = lib.get("walk_test")
    again = Primitive.load(lib.file("walk_test"), robot=robot)
    assert again.path.shape == (8, robot.nq)
    np.testing.assert_array_equal(again.path, prim.path)
    np.testing.assert_array_equal(again.times, prim.times)
    assert again.anchor_contact == "right_foot" and again.moving_contact == "left_foot"
    assert again.anchor_pose.isApprox(prim.anchor_pose, 1e-12)
    assert again.robot_hash == robot.model_hash
    assert [ph["phase"] for ph in again.schedule] == ["double_support_1", "single_support", "double_support_2"]
    assert again.coordinates["torque_vars"] == ["com_z"]
    assert again.cost["L_peak"] >= 0 and again.stats.evaluations > 0
    assert "walk_test" in PrimitiveLibrary(lib.folder, robot).load().names()


def test_up_to_date_files_are_skipped_and_changed_specs_rebuilt(robot, built):
    lib, _ = built
    assert lib.build([parse_spec(small_walk(), robot=robot)])["walk_test"] == "up to date"
    changed = parse_spec(small_walk(stride=0.2), robot=robot)
    assert not lib.is_up_to_date(changed)


def test_stale_corrupt_and_wrong_version_files_are_refused(robot, built, tmp_path):
    lib, _ = built
    doc = json.loads(lib.file("walk_test").read_text())
    stale = tmp_path / "stale.json"
    stale.write_text(json.dumps({**doc, "robot_hash": "0123456789abcdef"}))
    with pytest.raises(LibraryError, match="stale"):
        Primitive.load(stale, robot=robot)
    corrupt = tmp_path / "corrupt.json"
    corrupt.write_text(lib.file("walk_test").read_text()[:500])
    with pytest.raises(LibraryError, match="corrupt"):
        Primitive.load(corrupt, robot=robot)
    old = tmp_path / "old.json"
    old.write_text(json.dumps({**doc, "version": PRIMITIVE_VERSION + 1}))
    with pytest.raises(LibraryError, match="version"):
        Primitive.load(old, robot=robot)
    typo = tmp_path / "typo.json"  # statistics are typed: a misspelt one is refused, not carried along
    typo.write_text(json.dumps({**doc, "stats": {**doc["stats"], "nfev": 3}}))
    with pytest.raises(LibraryError, match="unknown primitive statistics \\['nfev'\\]"):
        Primitive.load(typo, robot=robot)
    bad_shape = tmp_path / "shape.json"
    bad_shape.write_text(json.dumps({**doc, "times": doc["times"][:-1]}))
    with pytest.raises(LibraryError, match="times"):
        Primitive.load(bad_shape, robot=robot)
    missing_key = tmp_path / "missing.json"
    missing_key.write_text(json.dumps({k: v for k, v in doc.items() if k != "anchor_pose"}))
    with pytest.raises(LibraryError, match="corrupt"):
        Primitive.load(missing_key, robot=robot)


def test_add_primitive_from_a_computed_trajectory(robot, tmp_path):
    q = np.tile(robot.posture("half_sitting"), (3, 1))
    prim = Primitive(
        name="still",
        kind="reaching",
        path=q,
        times=np.array([0.0, 0.5, 1.0]),
        anchor_contact="left_foot",
        anchor_pose=pin.SE3.Identity(),
        moving_contact="right_hand",
        robot_hash=robot.model_hash,
    )
    lib = PrimitiveLibrary(tmp_path, robot)
    lib.add(prim, save=True)
    assert PrimitiveLibrary(tmp_path, robot).get("still").path.shape == (3, robot.nq)
    failed = Primitive(
        **{**prim.__dict__, "name": "bad", "success": False, "stats": PrimitiveStats(failures=["3: no"])}
    )
    with pytest.raises(LibraryError, match="failed"):
        lib.add(failed)
    other = Primitive(**{**prim.__dict__, "name": "other", "robot_hash": "feedfacefeedface"})
    with pytest.raises(LibraryError, match="robot model"):
        lib.add(other)
    with pytest.raises(LibraryError, match="no primitive"):
        lib.get("nothing")


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"parameters": {"side": "left", "via_points": 0}}, r"parameters.via_points: must be an integer >= 1, got 0$"),
        ({"parameters": {"side": "left", "stridee": 0.2}}, r"parameters.stridee: unknown key; .*'stride'.*, got 0.2$"),
        ({"objective": {"torque_vars": ["com_w"]}}, r"objective.torque_vars: unknown coordinate.*, got \['com_w'\]$"),
        ({"objective": {"momentum_vars": ["RARM_JOINT9"]}}, r"objective.momentum_vars: .*, got \['RARM_JOINT9'\]$"),
        (
            {"kind": "dancing"},
            r"kind: must be one of \['walking', 'climbing', 'weight_shift', 'reaching'\], got 'dancing'$",
        ),
        (
            {"objective": {"bounds": {"com_z": [0.1, -0.1]}}},
            r"objective.bounds.com_z: .*low <= high, got \[0.1, -0.1\]$",
        ),
        ({"parameters": {"side": "middle"}}, r"parameters.side: must be one of \['left', 'right'\], got 'middle'$"),
    ],
)
def test_bad_spec_is_a_config_error_naming_the_key(robot, change, match):
    with pytest.raises(ConfigError, match="^test.yaml: " + match):
        parse_spec({**small_walk(), **change}, source="test.yaml", robot=robot)


def test_climbing_spec_needs_a_limb(robot):
    raw = {"name": "c", "kind": "climbing", "parameters": {"limb": "tail"}}
    with pytest.raises(ConfigError, match=r"^<dict>: parameters.limb: must be one of \[.*\], got 'tail'$"):
        parse_spec(raw, robot=robot)


def _shift(before, after):
    return {"name": "s", "kind": "weight_shift", "parameters": {"before": before, "after": after}}


def test_a_weight_shift_names_moves_that_precede_one_another(robot):
    spec = parse_spec(_shift("ladder_right_foot_up", "ladder_left_hand_up"), robot=robot)
    assert spec.move_spec("after").name == "ladder_left_hand_up"
    assert spec.weight_shift_params().torque_vars == ("com_z",)
    with pytest.raises(ConfigError, match=r"^<dict>: parameters.before: no climbing spec named so .*got 'no_move'$"):
        parse_spec(_shift("no_move", "ladder_left_hand_up"), robot=robot)
    with pytest.raises(ConfigError, match=r"^<dict>: parameters.after: .*walk_step_left.yaml is not a climbing move"):
        parse_spec(_shift("ladder_right_foot_up", "walk_step_left"), robot=robot)
    # the right hand's move up ends with the left hand a rung lower: not where the right foot's starts
    wrong = parse_spec(_shift("ladder_right_foot_up", "ladder_right_hand_up"), robot=robot)
    with pytest.raises(ConfigError, match=r"^<dict>: parameters.after: ladder_right_hand_up ends in .* not the move"):
        build_primitive(robot, wrong)


def test_unreachable_spec_fails_with_a_reason(robot, tmp_path):
    spec = parse_spec(small_walk(name="far", stride=2.0), robot=robot)
    with pytest.raises(InfeasibleError):
        build_primitive(robot, spec)
    lib = PrimitiveLibrary(tmp_path, robot)
    assert lib.build([spec])["far"].startswith("failed")
    assert "far" not in lib.names()


def test_cli_show_prints_and_plots(robot, built, tmp_path, capsys):
    lib, _ = built
    png = tmp_path / "walk.png"
    assert main(["primitives", "show", "walk_test", "--out", str(lib.folder), "--png", str(png)]) == 0
    out = capsys.readouterr().out
    assert "walk_test (walking)" in out and "single_support" in out
    assert png.stat().st_size > 10_000
    assert main(["primitives", "show", "nothing", "--out", str(lib.folder)]) == 2


def test_builders_are_found_by_kind():
    from natmo.primitives.library import builder_for

    assert builder_for("walking") is not None and builder_for("climbing") is not None
    assert builder_for("no_such_kind") is None


def test_the_shared_collision_checkers_are_bounded(monkeypatch, robot):
    """climbing.collision_checker shares one checker per (robot model, terrain) and keeps the
    CHECKERS_KEPT most recently used, not every terrain ever seen."""
    from types import SimpleNamespace

    from natmo.primitives import climbing

    monkeypatch.setattr(climbing, "_checkers", type(climbing._checkers)())
    monkeypatch.setattr(climbing, "CollisionChecker", lambda robot, terrain: SimpleNamespace(terrain=terrain))
    terrains = [SimpleNamespace(fingerprint=f"t{k}") for k in range(climbing.CHECKERS_KEPT + 3)]
    first = climbing.collision_checker(robot, terrains[0])
    assert climbing.collision_checker(robot, terrains[0]) is first
    for t in terrains[1:]:
        climbing.collision_checker(robot, t)
    assert len(climbing._checkers) == climbing.CHECKERS_KEPT
    assert climbing.collision_checker(robot, terrains[-1]).terrain is terrains[-1]
    assert climbing.collision_checker(robot, terrains[0]) is not first  # evicted, built again
