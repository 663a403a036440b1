"""Offline optimization of motion primitives (paper sections III-B and IV) and the primitive library.

Instantaneous posture optimization (eqs. 10-11) in :mod:`natmo.primitives.posture`, the walking
step (Fig. 7) in :mod:`~natmo.primitives.walking`, the four ladder-climbing primitives (Fig. 8) in
:mod:`~natmo.primitives.climbing`, primitive specs (``configs/primitives/*.yaml``) in
:mod:`~natmo.primitives.spec` and the library files in :mod:`~natmo.primitives.library`.
"""

from natmo.primitives.climbing import ClimbingParams, ClimbingStep, check_feasibility, climbing_step
from natmo.primitives.library import (
    Primitive,
    PrimitiveLibrary,
    build_primitive,
    default_library_dir,
    register_builder,
)
from natmo.primitives.posture import PostureResult, ViaPoint, optimize_postures
from natmo.primitives.spec import PrimitiveSpec, builtin_specs, load_spec, parse_spec
from natmo.primitives.walking import WalkingParams, WalkingStep, walking_metrics, walking_step

__all__ = [
    "ViaPoint",
    "PostureResult",
    "optimize_postures",
    "WalkingParams",
    "WalkingStep",
    "walking_step",
    "walking_metrics",
    "ClimbingParams",
    "ClimbingStep",
    "climbing_step",
    "check_feasibility",
    "PrimitiveSpec",
    "parse_spec",
    "load_spec",
    "builtin_specs",
    "Primitive",
    "PrimitiveLibrary",
    "build_primitive",
    "register_builder",
    "default_library_dir",
]
