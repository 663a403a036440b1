"""The economy of the walking primitives (issue 18, flat ground): tests that could fail.

A flat course planned (no physics) with the library prior against the interpolated stand-in: on
every measure the issue names, and move by move (a foot's weight shift and swing).
"""

from __future__ import annotations

import pytest

from natmo.planner import load_terrain, plan_sequence
from natmo.primitives.library import PrimitiveLibrary
from natmo.primitives.spec import builtin_specs, load_spec
from natmo.robot import Robot
from natmo.world.measures import plan_measures

MEASURES = ("torque_integral", "ang_mom_peak", "still_limb_travel", "joint_travel_arms")


@pytest.fixture(scope="module")
def robot():
    return Robot.load("hrp2")


@pytest.fixture(scope="module")
def library(robot, tmp_path_factory):
    """The shipped flat-ground walking primitives (straight and turning), built into a fresh folder (about 6 s)."""
    lib = PrimitiveLibrary(tmp_path_factory.mktemp("walk"), robot)
    lib.build([load_spec(p, robot=robot) for p in builtin_specs() if p.stem.startswith("walk_")])
    return lib.load()


@pytest.fixture(scope="module")
def plans(robot, library):
    """`natmo bench flat`'s seed 0 (a 0.99 m course, 10 steps: 5 moves of a foot), planned without
    physics with the library prior and with the interpolated stand-in."""
    from natmo.bench.suite import load_suite

    terrain = load_terrain(load_suite("flat").terrain_config(0), seed=0)
    return {
        sampler: plan_sequence(
            terrain, robot=robot, sampler=sampler, library=library, seed=0, time_limit=600.0, total_time=3000.0
        )
        for sampler in ("primitive", "interpolated")
    }


def test_a_flat_course_planned_with_the_prior_is_more_economical_than_with_the_stand_in(robot, plans):
    """Lower torque integral, peak |L|, still-limb travel and arm travel, with no sample and a
    primitive for every step (the weight shifts included)."""
    got = {sampler: plan_measures(plan, robot) for sampler, plan in plans.items()}
    for m in MEASURES:
        assert got["primitive"][m] < got["interpolated"][m], (m, got)
    assert plans["primitive"].stats.samples == 0 and plans["primitive"].stats.steps_without_primitive == 0


def test_every_stride_after_the_first_costs_less_torque_with_the_prior(robot, plans):
    """A move of a foot (its weight shift and its swing, one walking primitive) against the stand-in's
    move of the same foot to the same place. The first move pays for raising the body from half
    sitting to the primitives' straighter legs (it costs more); every later one costs less."""
    from natmo.world.measures import measure, plan_motions

    moves = {}
    for sampler, plan in plans.items():
        motions = plan_motions(plan, robot)
        assert [s.change.kind for s in plan.steps] == ["remove", "add"] * (len(plan.steps) // 2)
        moves[sampler] = [measure(robot, motions[i : i + 2])["torque_integral"] for i in range(0, len(motions), 2)]
    a, b = plans["primitive"].steps, plans["interpolated"].steps
    assert [(s.change.name, s.change.target) for s in a] == [(s.change.name, s.change.target) for s in b]
    assert len(moves["primitive"]) >= 4
    for k, (prior, stand_in) in enumerate(zip(moves["primitive"][1:], moves["interpolated"][1:], strict=True)):
        assert prior < stand_in, (k + 1, moves)
