"""Friction comes from the terrain: the planner's contacts, verify_plan and the errors that name it."""

from __future__ import annotations

from collections import Counter

import pytest

from natmo.errors import ConfigError, InfeasibleError
from natmo.planner import PlannerOptions, load_terrain, plan_sequence, verify_plan
from natmo.robot import Equilibrium, Robot
from natmo.world.terrain import terrain_from_dict

# The searches are bound by their sample budgets (options.max_samples); the clock is far off.
CLOCK = {"time_limit": 600.0, "total_time": 3000.0}


@pytest.fixture(scope="module")
def robot():
    return Robot.load("hrp2")


def _ladder(friction: float, climb: int = 1):
    t = load_terrain("ladder", seed=3)
    src = dict(t.source)
    src["goal"] = {"climb_rungs": climb}
    src["ladder"] = {**src["ladder"], "friction": friction}
    src["ground"] = {"friction": friction}
    return terrain_from_dict({**t.to_dict(), "source": src})


def test_surface_friction_by_name_and_position():
    t = _ladder(0.3)
    assert t.surface_friction("ground") == 0.3 and t.surface_friction("rung 2") == 0.3
    assert t.friction_at(t.ladder.rungs[1].center) == 0.3 and t.friction_at([0.0, 0.0, 0.0]) == 0.3
    with pytest.raises(ConfigError, match="rung 9"):
        t.surface_friction("rung 9")


def test_low_terrain_friction_makes_the_climb_infeasible_and_says_friction(robot):
    """The ladder passes the checks before search (friction is not geometry); the search's failures
    are records, most of them friction (the multipliers' verdict), and the message says so."""
    options = PlannerOptions(max_samples=100)
    with pytest.raises(InfeasibleError) as err:
        plan_sequence(_ladder(0.05), robot=robot, sampler="interpolated", seed=3, **CLOCK, options=options)
    kinds = Counter(c.kind for c in err.value.causes)
    assert kinds.most_common(1)[0][0] == "friction" and kinds["friction"] > len(err.value.causes) / 2, kinds
    assert all(c.step is not None and c.where.endswith("foot") for c in err.value.causes if c.kind == "friction")
    assert "; most often friction at left_foot" in str(err.value)
    assert len(err.value.failures) == len(err.value.causes)  # one message per record


def test_a_plan_verified_on_a_slipperier_terrain_fails_its_equilibrium(robot):
    options = PlannerOptions(max_samples=1000)
    plan = plan_sequence(_ladder(0.8), robot=robot, sampler="interpolated", seed=3, **CLOCK, options=options)
    assert verify_plan(plan, robot) == []
    # the same motions on rungs and ground with friction 0.05: the stances read the terrain's
    # friction, and their equilibrium margins shrink (the Plan's upright postures, CoM over the
    # support, stay balanced: static equilibrium on level soles needs little friction)
    slippery = _ladder(0.05)
    feet = [c for c in plan.steps[0].stance(robot, slippery).contacts if c.name.endswith("foot")]
    assert feet and all(c.friction == 0.05 for c in feet)

    def margins(terrain):
        return [Equilibrium(robot, step.stance(robot, terrain)).check(step.path[-1]).margin for step in plan.steps]

    dry, wet = margins(_ladder(0.8)), margins(slippery)
    assert min(wet) < 0.5 * min(dry) and all(w <= d + 1e-9 for w, d in zip(wet, dry, strict=True))
