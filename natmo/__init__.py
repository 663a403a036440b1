"""natmo: natural-looking humanoid motion, from optimized primitives to a sampling planner.

Sub-packages, each importing only the layers below it (``import natmo`` imports none of them):
    natmo.robot: the robot model (Pinocchio + MuJoCo), contacts and the dynamics core.
    natmo.world: terrains, Plans, a step's validity, the prior interface (shared domain).
    natmo.primitives: offline optimization of motion primitives (Harada et al., eqs. 7-11).
    natmo.planner: the contact-sequence step planner on OMPL.
    natmo.envs: MuJoCo Gymnasium environments (``import natmo.envs`` registers them).
    natmo.bench, natmo.rl: benchmarks, demo and report; the stable-baselines3 baseline.
"""

from natmo import errors
from natmo.errors import (
    ConfigError,
    ConfigurationError,
    ContactError,
    FrameError,
    InfeasibleError,
    LibraryError,
    ModelError,
    NatmoError,
    ProjectionError,
)

__version__ = "0.1.0"

__all__ = [
    "errors",
    "NatmoError",
    "ConfigError",
    "ConfigurationError",
    "ContactError",
    "FrameError",
    "InfeasibleError",
    "LibraryError",
    "ModelError",
    "ProjectionError",
    "__version__",
]
