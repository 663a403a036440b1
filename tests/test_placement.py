"""Placements as x y z qx qy qz qw (Pinocchio's XYZQUAT): the placements' numbers are unchanged since;
a version-1 file (quasi-static timing, before issue 32) is refused."""

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from natmo.robot.placement import placement_from_list, placement_to_list
from natmo.world.plan import Plan

DATA = Path(__file__).parent / "data"
SAVED = DATA / "plan_v1.json"  # written by the code before XYZQUAT (commit 58ee5e2)
RESAVED = DATA / "plan_v1_resaved.json"  # SAVED loaded and saved again by that code


def _old_style(v) -> pin.SE3:
    """How the files were read before: quaternion (w, x, y, z) normalized, then its matrix."""
    return pin.SE3(pin.Quaternion(v[6], v[3], v[4], v[5]).normalized().toRotationMatrix(), np.asarray(v[:3]))


def test_a_version_1_plan_is_refused():
    from natmo.errors import LibraryError

    with pytest.raises(LibraryError, match="natmo-plan version 1, this natmo reads version 2"):
        Plan.load(SAVED)


def test_saved_plan_loads_and_saves_its_numbers_as_before(tmp_path):
    """The old reader and writer's numbers exactly (a load-save round trip moves quaternions by an
    ulp, with the old code as with the new: RESAVED is the old code's round trip); the file's version
    set to 2 by hand, its statistics read with the timing fields at their defaults."""
    doc = json.loads(SAVED.read_text())
    bumped = tmp_path / "v2.json"
    bumped.write_text(json.dumps(doc | {"version": 2}))
    plan = Plan.load(bumped)
    assert plan.steps[0].stats.timing == "" and plan.steps[0].stats.hold == 0.0
    step, stored = plan.steps[0], doc["steps"][0]
    for name, v in stored["contacts"].items():
        assert np.array_equal(step.contacts[name].homogeneous, _old_style(v).homogeneous)
    assert np.array_equal(step.change.pose.homogeneous, _old_style(stored["change"]["pose"]).homogeneous)
    assert abs(step.change.pose.rotation[0, 1]) > 0.1  # a real rotation, not the identity
    again = json.loads(plan.save(tmp_path / "again.json").read_text())
    resaved = json.loads(RESAVED.read_text())
    for key in ("contacts", "path", "times"):  # the numbers exactly as the old code's round trip wrote them
        assert again["steps"][0][key] == resaved["steps"][0][key]
    assert again["steps"][0]["change"] == resaved["steps"][0]["change"]
    assert again["steps"][0]["path"] == stored["path"]
    # what the format gained since: the robot's name (none recorded in an old file), typed statistics
    assert again["robot"] == "" and again["steps"][0]["stats"]["samples"] == stored["stats"]["samples"]


def test_layout_and_round_trip():
    m = pin.SE3(pin.utils.rpyToMatrix(0.3, -0.2, 1.1), np.array([1.0, 2.0, 3.0]))
    v = placement_to_list(m)
    quat = pin.Quaternion(m.rotation)
    assert v == [1.0, 2.0, 3.0, quat.x, quat.y, quat.z, quat.w]
    assert np.allclose(placement_from_list(v).homogeneous, m.homogeneous, atol=1e-15)
    scaled = v[:3] + [2.0 * c for c in v[3:]]  # a non-unit quaternion still gives the rotation
    assert np.allclose(placement_from_list(scaled).rotation, m.rotation, atol=1e-15)


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ([0.0] * 6, "7 finite numbers"),
        ([0, 0, 0, 0, 0, 0, np.nan], "7 finite numbers"),
        ([1, 2, 3, 0, 0, 0, 0], "zero"),
    ],
)
def test_bad_placements(value, message):
    with pytest.raises(ValueError, match=message):
        placement_from_list(value)
