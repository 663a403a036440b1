"""natmo's world: the shared domain below the planner, the environments and the primitives.

What every layer above talks about, with nothing heavier than Pinocchio (and coal, through it,
for collisions): terrains (:mod:`~natmo.world.terrain`: ground, ladders and their rungs, friction),
Plans (:mod:`~natmo.world.plan`: contact changes, steps, versioned files), a step's validity
(:mod:`~natmo.world.validity`: collisions, a swinging limb's clearance, equilibrium), and the
interface between a prior provider and the step planner (:mod:`~natmo.world.prior`), and the
kinds they share (:mod:`~natmo.world.types`: contact changes, terrains, surface names).

Layers, each importing only those below it::

    natmo.errors, natmo.io, natmo.checks   (no robotics)
    natmo.robot                            (Pinocchio: model, contacts, balance, IK)
    natmo.world                            (terrain, Plan, validity, the prior interface)
    natmo.primitives  natmo.envs           (side by side; only the envs load Gymnasium)
    natmo.planner                          (the only OMPL user; loads the primitive library)
    natmo.bench  natmo.rl  natmo.cli       (runs, reports, the RL baseline, commands)
"""

from natmo.world.plan import ContactChange, Plan, PlanStep
from natmo.world.prior import NominalPath, StepContext
from natmo.world.terrain import Ladder, Rung, Terrain, load_terrain, stance_on, with_friction
from natmo.world.types import (
    GROUND,
    GROUND_LEVEL,
    ChangeKind,
    Failure,
    Sampler,
    TerrainKind,
    surface_level,
    surface_name,
)
from natmo.world.validity import CollisionChecker, StepValidity, Swing

__all__ = [
    "GROUND",
    "GROUND_LEVEL",
    "ChangeKind",
    "TerrainKind",
    "Sampler",
    "surface_level",
    "CollisionChecker",
    "ContactChange",
    "Failure",
    "Ladder",
    "NominalPath",
    "Plan",
    "PlanStep",
    "Rung",
    "StepContext",
    "StepValidity",
    "Swing",
    "Terrain",
    "load_terrain",
    "stance_on",
    "surface_name",
    "with_friction",
]
