"""The contact-sequence step planner on OMPL (after Hauser et al. and Bretl).

Typical use::

    from natmo.planner import load_terrain, plan_sequence, Plan

    terrain = load_terrain("configs/terrain/ladder.yaml", seed=3)
    plan = plan_sequence(terrain, sampler="primitive", time_limit=10.0, seed=3)
    plan.save("ladder.plan.json")

``sampler`` is a :class:`Sampler` or its name: ``"primitive"`` (Gaussian samples around a step's
nominal path with a growing spread), ``"interpolated"`` (the same around the interpolated stand-in
path), ``"uniform"`` (the unbiased baseline) or ``"fixed"`` (the adapted nominal path as is).
A primitive library plugs in through ``plan_sequence(..., nominal=provider)``: ``provider`` gets
a :class:`StepContext` and returns a :class:`NominalPath` (or None for the interpolated
stand-in). See :mod:`natmo.planner.samplers` for the protocol.
"""

from natmo.planner.samplers import SAMPLERS, InterpolatedNominalPath, Sampler, adapt_nominal_path
from natmo.planner.sequence import PlannerOptions, check_terrain, plan_sequence
from natmo.planner.verify import verify_plan
from natmo.world import ContactChange, Ladder, NominalPath, Plan, PlanStep, Rung, StepContext, Terrain, load_terrain

__all__ = [
    "load_terrain",
    "Terrain",
    "Ladder",
    "Rung",
    "plan_sequence",
    "check_terrain",
    "PlannerOptions",
    "StepContext",
    "NominalPath",
    "InterpolatedNominalPath",
    "adapt_nominal_path",
    "SAMPLERS",
    "Sampler",
    "Plan",
    "PlanStep",
    "ContactChange",
    "verify_plan",
]
