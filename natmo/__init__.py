"""natmo: natural-looking humanoid motion, from optimized primitives to a sampling planner.

Sub-packages:
    natmo.robot: the robot model (Pinocchio + MuJoCo), contacts and the dynamics core.
    natmo.primitives: offline optimization of motion primitives (Harada et al., eqs. 7-11).
    natmo.planner: the contact-sequence step planner on OMPL.
    natmo.envs: MuJoCo Gymnasium environments.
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

# Register natmo's Gymnasium environments (cheap: imports gymnasium, builds nothing), so that
# gymnasium.make("natmo/LadderClimb-v0") works after `import natmo`.
import natmo.envs  # noqa: E402, F401
