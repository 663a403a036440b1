"""natmo.schema: the one YAML schema mechanism, and the four loaders that use it on shipped files."""

from __future__ import annotations

import re
import shutil

import pytest

from natmo.bench.suite import builtin_suites, load_suite
from natmo.errors import ConfigError
from natmo.primitives.spec import builtin_specs, load_spec
from natmo.robot.config import RobotConfig, builtin_config_dir
from natmo.schema import (
    OPTIONAL,
    AnyOf,
    Bool,
    Const,
    Interval,
    ListOf,
    MapOf,
    Num,
    Section,
    Str,
    Tagged,
    dotted,
    fail,
    validate,
)
from natmo.world.terrain import builtin_terrain, load_terrain

LADDER = Section(
    {
        "format": Const(1),
        "name": Str(default="ladder"),
        "rungs": Num(integer=True, ge=1),
        "spacing": Num(gt=0),
        "inclination_deg": Num(ge=30, le=90, default=75.0),
        "note": Str(default=OPTIONAL),
        "family": MapOf(ListOf(Num(), length=2), default={}, nullable=True),
        "validate": Bool(default=False),
    }
)
GOOD = {"format": 1, "rungs": 4, "spacing": 0.3}


def refused(doc, message):
    """validate(LADDER, doc) raises a ConfigError whose whole text is ``message``."""
    with pytest.raises(ConfigError) as info:
        validate(LADDER, doc, "f.yaml")
    assert str(info.value) == message


def test_valid_document_gets_defaults_and_python_numbers():
    doc = validate(LADDER, {**GOOD, "rungs": 4, "spacing": 1, "family": None}, "f.yaml")
    assert doc == {
        "format": 1,
        "name": "ladder",
        "rungs": 4,
        "spacing": 1.0,
        "inclination_deg": 75.0,
        "family": {},
        "validate": False,
    }
    assert type(doc["spacing"]) is float and type(doc["rungs"]) is int and "note" not in doc


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"spacing": "0.3"}, "f.yaml: spacing: must be a number > 0, got '0.3'"),  # no string is a number
        ({"spacing": True}, "f.yaml: spacing: must be a number > 0, got True"),  # nor a boolean
        ({"rungs": 2.0}, "f.yaml: rungs: must be an integer >= 1, got 2.0"),
        ({"validate": "yes"}, "f.yaml: validate: must be true or false, got 'yes'"),
        ({"format": "1"}, "f.yaml: format: must be 1, got '1'"),
        ({"name": ""}, "f.yaml: name: must be a non-empty string, got ''"),
    ],
)
def test_wrong_type_names_file_key_and_value(change, message):
    refused({**GOOD, **change}, message)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"spacing": -0.2}, "f.yaml: spacing: must be a number > 0, got -0.2"),
        ({"spacing": 0}, "f.yaml: spacing: must be a number > 0, got 0"),
        ({"spacing": float("inf")}, "f.yaml: spacing: must be a number > 0, got inf"),
        ({"rungs": 0}, "f.yaml: rungs: must be an integer >= 1, got 0"),
        ({"inclination_deg": 120}, "f.yaml: inclination_deg: must be a number in [30, 90], got 120"),
        ({"inclination_deg": 29.9}, "f.yaml: inclination_deg: must be a number in [30, 90], got 29.9"),
    ],
)
def test_out_of_range_names_file_key_and_value(change, message):
    refused({**GOOD, **change}, message)


def test_bounds_are_inclusive_where_stated():
    assert validate(LADDER, {**GOOD, "inclination_deg": 90}, "f.yaml")["inclination_deg"] == 90.0
    assert validate(LADDER, {**GOOD, "inclination_deg": 30}, "f.yaml")["inclination_deg"] == 30.0


def test_missing_required_key():
    refused({"format": 1, "spacing": 0.3}, "f.yaml: rungs: required key is missing")
    refused({**GOOD, "rungs": None}, "f.yaml: rungs: must be an integer >= 1, got None")  # null is no default here


def test_unknown_key_lists_the_allowed_ones():
    allowed = sorted(LADDER.fields)
    refused({**GOOD, "colour": "red"}, f"f.yaml: colour: unknown key; allowed keys: {allowed}, got 'red'")
    nested = Section({"ladder": Section({"rungs": Num(integer=True, ge=1)})})
    with pytest.raises(ConfigError) as info:
        validate(nested, {"ladder": {"rungs": 2, "rung": 3}}, "t.yaml")
    assert str(info.value) == "t.yaml: ladder.rung: unknown key; allowed keys of ladder: ['rungs'], got 3"


def test_nested_list_element_names_its_index():
    refused(
        {**GOOD, "family": {"spacing": [0.2, "wide"]}},
        "f.yaml: family.spacing[1]: must be a finite number, got 'wide'",
    )
    refused(
        {**GOOD, "family": {"spacing": [0.2]}},
        "f.yaml: family.spacing: must be a list of 2 (each a finite number), got [0.2]",
    )
    assert dotted(("family", "spacing", 1)) == "family.spacing[1]"
    assert dotted(("a", 0, "b", 2)) == "a[0].b[2]"


def test_top_level_must_be_a_mapping():
    with pytest.raises(ConfigError, match=r"^f.yaml: must be a mapping, got \[1, 2\]$"):
        validate(LADDER, [1, 2], "f.yaml")


def test_tagged_sections_pick_their_keys_by_tag():
    shape = Tagged(
        "type",
        {"foot": Section({"friction": Num(gt=0)}), "grasp": Section({"force_limit": Num(gt=0)})},
    )
    assert validate(shape, {"type": "foot", "friction": 1}, "r.yaml") == {"type": "foot", "friction": 1.0}
    with pytest.raises(ConfigError, match=r"^r.yaml: type: must be one of \['foot', 'grasp'\], got 'tail'$"):
        validate(shape, {"type": "tail"}, "r.yaml")
    with pytest.raises(
        ConfigError,
        match=r"^r.yaml: force_limit: unknown key; allowed keys \(type 'foot'\): \['friction', 'type'\], got 3$",
    ):
        validate(shape, {"type": "foot", "friction": 1, "force_limit": 3}, "r.yaml")
    with pytest.raises(ConfigError, match=r"^r.yaml: type: required key is missing"):
        validate(shape, {"friction": 1}, "r.yaml")


def test_any_of_picks_the_shape_by_type():
    seeds = AnyOf(Num(integer=True, ge=1), ListOf(Num(integer=True, ge=0), min_len=1))
    assert validate(seeds, 3, "s.yaml") == 3 and validate(seeds, [4, 0], "s.yaml") == [4, 0]
    with pytest.raises(ConfigError, match=r"^s.yaml: \[1\]: must be an integer >= 0, got -1$"):
        validate(seeds, [2, -1], "s.yaml")
    with pytest.raises(ConfigError, match=r"^s.yaml: must be an integer >= 1 or a non-empty list .*, got 'all'$"):
        validate(seeds, "all", "s.yaml")


def test_interval_and_fail():
    assert validate(Interval(), [1, 2.5], "f.yaml") == (1.0, 2.5)
    with pytest.raises(ConfigError, match=r"^f.yaml: must be \[low, high\] with low <= high, got \[2, 1\]$"):
        validate(Interval(), [2, 1], "f.yaml")
    with pytest.raises(ConfigError, match=r"^f.yaml: goal.climb_rungs: must be <= 6, got 9$"):
        fail("f.yaml", ("goal", "climb_rungs"), "must be <= 6", 9)


# -- each loader, on a shipped file copied and spoilt -----------------------------------------------


def spoil(src, tmp_path, old, new):
    """Copy a shipped file into tmp_path with ``old`` (which must occur) replaced by ``new``."""
    text = src.read_text()
    assert old in text, f"{old!r} not in {src}"
    dst = tmp_path / src.name
    dst.write_text(text.replace(old, new, 1))
    return dst


def expect(path, key, value):
    """A regex for a ConfigError naming the file, the dotted key and the value."""
    return rf"^{re.escape(str(path))}: {re.escape(key)}: .*, got {re.escape(value)}$"


def test_robot_file_with_a_bad_value(tmp_path):
    shutil.copy(builtin_config_dir() / "hrp2.xml", tmp_path)
    path = spoil(builtin_config_dir() / "hrp2.yaml", tmp_path, "  head: 2.0", "  head: fast")
    with pytest.raises(ConfigError, match=expect(path, "velocity_limits.head", "'fast'")):
        RobotConfig.from_file(path)
    path = spoil(
        builtin_config_dir() / "hrp2.yaml",
        tmp_path,
        "moment_limit: [20.0, 5.0, 20.0]",
        "moment_limit: [20.0, -5.0, 20.0]",
    )
    with pytest.raises(ConfigError, match=expect(path, "contacts.right_hand.moment_limit[1]", "-5.0")):
        RobotConfig.from_file(path)
    path = spoil(
        builtin_config_dir() / "hrp2.yaml",
        tmp_path,
        "stance: [right_foot, left_foot]",
        "stance: [right_foot, left_fot]",
    )
    with pytest.raises(ConfigError, match=expect(path, "postures.half_sitting.stance[1]", "'left_fot'")):
        RobotConfig.from_file(path)


def test_terrain_file_with_a_bad_value(tmp_path):
    path = spoil(builtin_terrain("ladder"), tmp_path, "spacing: 0.30", "spacing: [0.30]")
    with pytest.raises(ConfigError, match=expect(path, "ladder.spacing", "[0.3]")):
        load_terrain(path)
    path = spoil(builtin_terrain("ladder"), tmp_path, "climb_rungs: 4", "climb_rungs: 9")
    with pytest.raises(ConfigError, match=expect(path, "goal.climb_rungs", "9")):
        load_terrain(path)
    path = spoil(builtin_terrain("flat"), tmp_path, "tolerance: 0.10", "tolerence: 0.10")
    allowed = r"allowed keys of goal: \['bearing', 'distance', 'tolerance', 'x', 'y', 'yaw', 'yaw_tolerance'\]"
    with pytest.raises(
        ConfigError, match=rf"^{re.escape(str(path))}: goal.tolerence: unknown key; {allowed}, got 0.1$"
    ):
        load_terrain(path)


def test_primitive_spec_file_with_a_bad_value(tmp_path):
    shipped = {p.name: p for p in builtin_specs()}["ladder_left_hand_grasp.yaml"]
    path = spoil(shipped, tmp_path, "right_foot: ground", "right_foot: grass")
    with pytest.raises(ConfigError, match=expect(path, "parameters.start.right_foot", "'grass'")):
        load_spec(path)
    path = spoil(shipped, tmp_path, "via_points: 30", "via_points: 2.5")
    with pytest.raises(ConfigError, match=expect(path, "parameters.via_points", "2.5")):
        load_spec(path)


def test_suite_file_with_a_bad_value(tmp_path):
    path = spoil(builtin_suites()["ladder"], tmp_path, "spacing: [0.25, 0.35]", "spacing: [0.25, wide]")
    with pytest.raises(ConfigError, match=expect(path, "family.spacing[1]", "'wide'")):
        load_suite(path)
    path = spoil(builtin_suites()["tiny"], tmp_path, "samplers: [primitive, uniform]", "samplers: [primitive, unifrom]")
    with pytest.raises(ConfigError, match=expect(path, "samplers[1]", "'unifrom'")):
        load_suite(path)


@pytest.mark.parametrize("kind", ["robot", "terrain", "spec", "suite"])
def test_every_loader_refuses_non_utf8(tmp_path, kind):
    path = tmp_path / "bad.yaml"
    path.write_bytes(b"format: 1\nname: \xff\xfe\n")
    load = {"robot": RobotConfig.from_file, "terrain": load_terrain, "spec": load_spec, "suite": load_suite}[kind]
    with pytest.raises(ConfigError, match=rf"^{re.escape(str(path))}: .* is not UTF-8 text"):
        load(path)
