"""The economy of the walking primitives (issue 18, flat ground): tests that could fail.

A walking primitive's single-support swing against the interpolated stand-in between the same
ends, both timed as the planner times a step; and a whole flat course planned (no physics) with
the library prior against the interpolated stand-in, on every measure the issue names.
"""

from __future__ import annotations

import numpy as np
import pytest
from natmo.planner import load_terrain, plan_sequence
from natmo.primitives.library import PrimitiveLibrary
from natmo.primitives.spec import builtin_specs, load_spec

from natmo.robot import ContactDynamics, Robot, Stance
from natmo.world.measures import path_derivatives, plan_measures, torque_integral

MEASURES = ("torque_integral", "ang_mom_peak", "still_limb_travel", "joint_travel_arms")


@pytest.fixture(scope="module")
def robot():
    return Robot.load("hrp2")


@pytest.fixture(scope="module")
def library(robot, tmp_path_factory):
    """The two shipped walking primitives, built into a fresh folder (about 2 s)."""
    lib = PrimitiveLibrary(tmp_path_factory.mktemp("walk"), robot)
    lib.build([load_spec(p, robot=robot) for p in builtin_specs() if p.stem.startswith("walk_")])
    return lib.load()


@pytest.mark.parametrize("name", ["walk_step_left", "walk_step_right"])
def test_a_walking_swing_costs_less_torque_than_the_stand_in_between_the_same_ends(robot, library, name):
    """The swing (single support) of the primitive and the stand-in (the CoM on the line between the
    same two ends, the foot lifted 5 cm), each timed by the planner's quasi-static rule, torques
    from contact inverse dynamics on the stance foot, the integral of natmo.world.measures."""
    from natmo.planner.samplers import interpolated_nominal_path
    from natmo.planner.step_planner import time_parameterize

    prim = library.get(name)
    (swing,) = [ph for ph in prim.schedule if ph["phase"] == "single_support"]
    mask = (prim.times >= swing["t_start"] - 1e-9) & (prim.times <= swing["t_end"] + 1e-9)
    path = prim.path[mask]
    stance = Stance.from_configuration(robot, path[0], swing["contacts"])
    dyn = ContactDynamics(robot, stance)

    def integral(p):
        times = time_parameterize(robot, p)
        v, a = path_derivatives(robot, p, times)
        tau = [dyn.inverse_dynamics(q, vk, ak).tau for q, vk, ak in zip(p, v, a, strict=True)]
        return torque_integral(times, np.array(tau))

    frame = robot.contact_spec(prim.moving_contact).frame
    stand_in = interpolated_nominal_path(robot, stance, path[0], path[-1], swing_frame=frame, lift=0.05)
    assert integral(path) < integral(stand_in.path), name


def test_a_flat_course_planned_with_the_prior_is_more_economical_than_with_the_stand_in(robot, library):
    """`natmo bench flat`'s seed 0 (a 0.99 m course, 10 steps), planned without physics: the prior's
    Plan is lower than the interpolated stand-in's on the torque integral, peak |L|, still-limb
    travel and arm travel, and needs no sample."""
    from natmo.bench.suite import load_suite

    suite = load_suite("flat")
    terrain = load_terrain(suite.terrain_config(0), seed=0)
    plans = {
        sampler: plan_sequence(terrain, robot=robot, sampler=sampler, library=library, seed=0, time_limit=600.0,
                               total_time=3000.0)  # fmt: skip
        for sampler in ("primitive", "interpolated")
    }
    got = {sampler: plan_measures(plan, robot) for sampler, plan in plans.items()}
    for m in MEASURES:
        assert got["primitive"][m] < got["interpolated"][m], (m, got)
    assert plans["primitive"].stats.samples == 0 and plans["primitive"].stats.steps_without_primitive == 0
