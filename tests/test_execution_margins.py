"""The margins a Plan keeps so that it executes: soles on rungs as line contacts, a swinging sole's
rung clearance, balance planned within a fraction of the grasp bounds and torque limits."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from natmo.errors import ConfigError
from natmo.planner import load_terrain
from natmo.robot import Equilibrium, Robot
from natmo.robot.contacts import Stance, make_contact
from natmo.world.terrain import with_friction
from natmo.world.validity import CollisionChecker


@pytest.fixture(scope="module")
def robot():
    return Robot.load("hrp2")


@pytest.fixture(scope="module")
def ladder():
    return load_terrain("ladder", seed=3)


def _on_rung(robot, ladder, foot: str, level: int, dx: float = 0.0) -> pin.SE3:
    rung = ladder.ladder.rungs[level]
    top = np.asarray(rung.center, float) + [dx, -0.09 if foot == "right_foot" else 0.09, rung.radius]
    return pin.SE3(np.eye(3), top)


def test_a_sole_on_a_rung_stands_on_its_top_line_and_on_the_ground_on_its_rectangle(robot, ladder):
    on_rung = with_friction(make_contact(robot, "right_foot", _on_rung(robot, ladder, "right_foot", 1, 0.03)), ladder)
    assert on_rung.corners.shape == (2, 2)
    np.testing.assert_allclose(on_rung.corners[:, 0], [-0.03, -0.03], atol=1e-12)  # the rung's axis, sole frame
    assert np.ptp(on_rung.corners[:, 1]) > 0.1  # across the sole's width
    assert with_friction(on_rung, ladder).corners.tolist() == on_rung.corners.tolist()  # idempotent
    ground = with_friction(make_contact(robot, "left_foot", pin.SE3(np.eye(3), np.array([0.0, 0.09, 0.0]))), ladder)
    assert ground.corners.shape == (4, 2)
    # a sole 3 cm above its rung does not rest on it: its rectangle stays
    above = with_friction(
        make_contact(
            robot, "right_foot", _on_rung(robot, ladder, "right_foot", 1) * pin.SE3(np.eye(3), np.array([0, 0, 0.03]))
        ),
        ladder,
        "rung 1",
    )
    assert above.corners.shape == (4, 2)


def test_a_line_contact_cannot_hold_the_pitch_moment_a_rectangle_can(robot, ladder):
    """Both soles on one rung, the CoM 8 cm in front of it: the rectangles balance it, the lines do not."""
    feet = [make_contact(robot, f, _on_rung(robot, ladder, f, 0)) for f in ("right_foot", "left_foot")]
    q = robot.posture("half_sitting").copy()
    q[:3] += np.asarray(ladder.ladder.rungs[0].center) + [0.08 - robot.com(q)[0], 0.0, ladder.ladder.rungs[0].radius]
    rect = Equilibrium(robot, Stance(feet)).check(q)
    line = Equilibrium(robot, Stance([with_friction(c, ladder) for c in feet])).check(q)
    assert rect.feasible and not line.feasible


def test_balance_at_a_fraction_of_the_bounds_has_less_margin_and_refuses_bad_fractions(robot, ladder):
    q = robot.posture("half_sitting")
    feet = Stance.from_configuration(robot, q, ["right_foot", "left_foot"])
    full, safe = Equilibrium(robot, feet).check(q), Equilibrium(robot, feet, bound_scale=0.5).check(q)
    assert full.feasible and safe.margin <= full.margin + 1e-9
    # a knee torque of 40 % of its limit fits in the full limit and not in 30 % of it
    tau = np.abs(full.tau) / robot.torque_limit
    j = int(np.argmax(tau))
    assert Equilibrium(robot, feet, bound_scale=float(tau[j]) * 0.9).check(q).margin < 0 < full.margin
    for bad in (0.0, 1.5, -1.0):
        with pytest.raises(ConfigError, match="bound_scale"):
            Equilibrium(robot, feet, bound_scale=bad)


def test_a_swinging_sole_is_refused_closer_than_its_rung_clearance(robot, ladder):
    """coal's security margin on the sole-rung pairs: colliding below the margin, free above it."""
    coll = CollisionChecker(robot, ladder)
    q = robot.posture("half_sitting")
    gd = coll.geometry_data({})
    assert coll.first_collision(q, gd) is None
    pin.computeDistances(robot.model, robot.model.createData(), coll.geom_model, gd, q)
    names = [g.name for g in coll.geom_model.geometryObjects]
    k = next(
        i
        for i, p in enumerate(coll.geom_model.collisionPairs)
        if {names[p.first], names[p.second]} == {"r_sole_geom", "rung 0"}
    )
    d = gd.distanceResults[k].min_distance
    assert 0.05 < d < 1.0
    for margin, hits in ((d - 0.01, False), (d + 0.01, True)):
        gm = coll.geometry_data({})
        assert coll.set_margin(gm, "right_foot", "rung 0", margin) >= 1
        assert (coll.first_collision(q, gm) is not None) == hits
        if hits:
            assert coll.first_collision(q, gm) == "r_sole_geom-rung 0"
