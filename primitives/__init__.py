"""Offline optimization of motion primitives (paper sections III-B and IV) and the primitive library.

Trajectory optimization over via points (eqs. 7-9) in :mod:`natmo.primitives.trajopt` (splines in
:mod:`~natmo.primitives.viapoints`), the 1-DOF arm (Figs. 3-5) in :mod:`~natmo.primitives.arm1dof`,
the reaching comparison (Fig. 6) in :mod:`~natmo.primitives.reaching`, Table I and the automatic
coordinate choice in :mod:`~natmo.primitives.sensitivity`, the reproductions as commands in
:mod:`~natmo.primitives.reproduce`, and the planner's library-backed prior in
:mod:`~natmo.primitives.provider`.

Instantaneous posture optimization (eqs. 10-11) in :mod:`natmo.primitives.posture`, the walking
step (Fig. 7) in :mod:`~natmo.primitives.walking`, the four ladder-climbing primitives (Fig. 8) in
:mod:`~natmo.primitives.climbing`, the weight shifts before them in
:mod:`~natmo.primitives.weight_shift`, primitive specs (``configs/primitives/*.yaml``) in
:mod:`~natmo.primitives.spec` and the library files in :mod:`~natmo.primitives.library`.
"""

from natmo.primitives.arm1dof import ArmResult, optimize_arm
from natmo.primitives.climbing import ClimbingParams, ClimbingStep, check_feasibility, climbing_step
from natmo.primitives.library import (
    Primitive,
    PrimitiveLibrary,
    build_primitive,
    default_library_dir,
    register_builder,
)
from natmo.primitives.posture import PostureResult, ViaPoint, optimize_postures
from natmo.primitives.provider import library_provider, primitive_for_step
from natmo.primitives.reaching import ReachingMetrics, compare_reaching, reaching_metrics, reaching_problem
from natmo.primitives.sensitivity import SensitivityTable, choose_coordinates, sensitivity_table
from natmo.primitives.spec import PrimitiveSpec, builtin_specs, load_spec, parse_spec
from natmo.primitives.trajopt import OBJECTIVES, TrajectoryOptimizer, TrajectoryProblem, TrajectoryResult
from natmo.primitives.viapoints import ViaPointTrajectory
from natmo.primitives.walking import WalkingParams, WalkingStep, walking_metrics, walking_step
from natmo.primitives.weight_shift import WeightShift, WeightShiftParams, weight_shift_step

__all__ = [
    "ViaPointTrajectory",
    "OBJECTIVES",
    "TrajectoryProblem",
    "TrajectoryResult",
    "TrajectoryOptimizer",
    "ArmResult",
    "optimize_arm",
    "ReachingMetrics",
    "reaching_problem",
    "reaching_metrics",
    "compare_reaching",
    "SensitivityTable",
    "sensitivity_table",
    "choose_coordinates",
    "library_provider",
    "primitive_for_step",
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
    "WeightShiftParams",
    "WeightShift",
    "weight_shift_step",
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
