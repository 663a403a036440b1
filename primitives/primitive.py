"""A primitive and its file: :class:`Primitive` (the nominal joint trajectory and everything needed
to reuse it) and :class:`PrimitiveStats` (how its optimization went), one file each in format
:data:`PRIMITIVE_FORMAT`, version :data:`PRIMITIVE_VERSION` (see :mod:`natmo.primitives.library`,
which re-exports them, for the library of such files and their build).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import pinocchio as pin

from natmo.errors import LibraryError
from natmo.io import FileRecord, read_versioned_json, write_versioned_json
from natmo.robot.placement import placement_from_list as _se3_from_list  # x y z qx qy qz qw
from natmo.robot.placement import placement_to_list as _se3_to_list
from natmo.robot.roles import resolve_roles

if TYPE_CHECKING:
    from natmo.robot import Robot

__all__ = [
    "Primitive",
    "PrimitiveStats",
    "PRIMITIVE_FORMAT",
    "PRIMITIVE_VERSION",
    "stance_poses",
    "primitive_stats",
    "recorded_joints",
    "recorded_bounds",
]

PRIMITIVE_FORMAT = "natmo-primitive"
PRIMITIVE_VERSION = 2  # 2: typed statistics (PrimitiveStats)


@dataclass
class PrimitiveStats(FileRecord):
    """How a primitive's optimization went (stored in its library file).

    Attributes:
        method: The optimization method.
        evaluations: Objective (or residual) evaluations.
        iterations: Solver iterations (trajectory optimization; 0 for the posture optimizations).
        wall_time_s: Wall time of the optimization [s].
        via_points: Via points.
        failures: Why it failed where it did (empty: it did not).
        statuses: The posture solves' distinct statuses.
        message: The trajectory optimizer's final message.
        balanced: Every sample's contact forces were feasible (trajectory optimization).
        min_joint_margin: Smallest joint-limit margin of the path [rad] (trajectory optimization;
            NaN otherwise).
    """

    RECORD: ClassVar[str] = "primitive statistics"

    method: str = ""
    evaluations: int = 0
    iterations: int = 0
    wall_time_s: float = 0.0
    via_points: int = 0
    failures: list[str] = field(default_factory=list)
    statuses: list[str] = field(default_factory=list)
    message: str = ""
    balanced: bool = True
    min_joint_margin: float = math.nan


@dataclass
class Primitive:
    """A motion primitive: a nominal joint trajectory with everything needed to reuse it.

    Attributes:
        name: Library name (``walk_step_left``...).
        kind: ``walking``, ``climbing`` or ``reaching``.
        path: Configurations ``(K, nq)`` (Pinocchio convention).
        times: Times of the configurations [s], ``(K,)``, strictly increasing.
        anchor_contact: A contact held throughout.
        anchor_pose: Its world placement when the path was computed.
        moving_contact: The contact that moves (None when none does).
        robot_hash: Model hash of the robot it was computed for.
        schedule: The contact schedule ``[{"phase", "t_start", "t_end", "contacts"}]``.
        stances: Contact name -> world placement (x y z qx qy qz qw) for each stance of the
            schedule, one mapping per phase.
        coordinates: Names of the coordinates used (``"all"``) and of the variable sets.
        objective: The objective (names of what was minimized, over which sets, bounds).
        parameters: The primitive's parameters (step length, rung spacing...).
        cost: Costs and figures (``torque_integral``, ``L_peak``...).
        stats: Solver statistics (:class:`PrimitiveStats`).
        spec_digest: Hash of the spec it was built from (to tell an up-to-date file).
        success: False when the optimization failed somewhere (``stats.failures`` says why).
    """

    name: str
    kind: str
    path: np.ndarray
    times: np.ndarray
    anchor_contact: str
    anchor_pose: pin.SE3
    moving_contact: str | None
    robot_hash: str
    schedule: list[dict] = field(default_factory=list)
    stances: list[dict[str, list[float]]] = field(default_factory=list)
    coordinates: dict[str, list[str]] = field(default_factory=dict)
    objective: dict[str, Any] = field(default_factory=dict)
    parameters: dict[str, Any] = field(default_factory=dict)
    cost: dict[str, float] = field(default_factory=dict)
    stats: PrimitiveStats = field(default_factory=lambda: PrimitiveStats())
    spec_digest: str = ""
    success: bool = True

    def __post_init__(self):
        self.path = np.asarray(self.path, dtype=float)
        self.times = np.asarray(self.times, dtype=float)
        if self.path.ndim != 2 or self.path.shape[0] < 1:
            raise LibraryError(f"primitive {self.name!r}: path must be (K, nq) with K >= 1, got {self.path.shape}")
        if self.times.shape != (self.path.shape[0],):
            raise LibraryError(
                f"primitive {self.name!r}: times has shape {self.times.shape}, path has {self.path.shape[0]} rows"
            )
        if not (np.all(np.isfinite(self.path)) and np.all(np.isfinite(self.times))):
            raise LibraryError(f"primitive {self.name!r}: path or times not finite")
        if np.any(np.diff(self.times) <= 0):
            raise LibraryError(f"primitive {self.name!r}: times must increase strictly")

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0])

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "kind": self.kind,
            "times": self.times,
            "path": self.path,
            "anchor_contact": self.anchor_contact,
            "anchor_pose": _se3_to_list(self.anchor_pose),
            "moving_contact": self.moving_contact,
            "schedule": self.schedule,
            "stances": self.stances,
            "coordinates": self.coordinates,
            "objective": self.objective,
            "parameters": self.parameters,
            "cost": self.cost,
            "stats": self.stats.to_dict(),
            "spec_digest": self.spec_digest,
            "success": self.success,
        }

    def save(self, path: str | Path) -> Path:
        """Write the primitive file atomically."""
        return write_versioned_json(
            path, fmt=PRIMITIVE_FORMAT, version=PRIMITIVE_VERSION, robot_hash=self.robot_hash, body=self.to_dict()
        )

    @classmethod
    def load(cls, path: str | Path, *, robot: Robot | None = None) -> Primitive:
        """Read a primitive file.

        Args:
            path: The file.
            robot: When given, the file must have been made for this robot model (hash) and its
                path must have ``robot.nq`` columns.

        Raises:
            LibraryError: Missing, corrupt, another format or version, another robot, or inconsistent.
        """
        doc = read_versioned_json(
            path,
            fmt=PRIMITIVE_FORMAT,
            version=PRIMITIVE_VERSION,
            robot_hash=None if robot is None else robot.model_hash,
        )
        try:
            prim = cls(
                name=doc["name"],
                kind=doc["kind"],
                path=np.array(doc["path"], dtype=float),
                times=np.array(doc["times"], dtype=float),
                anchor_contact=doc["anchor_contact"],
                anchor_pose=_se3_from_list(doc["anchor_pose"]),
                moving_contact=doc["moving_contact"],
                robot_hash=doc["robot_hash"],
                schedule=doc.get("schedule", []),
                stances=doc.get("stances", []),
                coordinates=doc.get("coordinates", {}),
                objective=doc.get("objective", {}),
                parameters=doc.get("parameters", {}),
                cost=doc.get("cost", {}),
                stats=PrimitiveStats.from_dict(doc.get("stats", {})),
                spec_digest=doc.get("spec_digest", ""),
                success=bool(doc.get("success", True)),
            )
        except LibraryError as exc:
            raise LibraryError(f"{path}: {exc}") from None
        except (KeyError, TypeError, ValueError) as exc:
            raise LibraryError(f"{path}: corrupt primitive file ({type(exc).__name__}: {exc})") from None
        if robot is not None and prim.path.shape[1] != robot.nq:
            raise LibraryError(f"{path}: path has {prim.path.shape[1]} columns, the robot has nq = {robot.nq}")
        return prim


# ------------------------------------------------------------- what a builder records in the file
def stance_poses(stances) -> list[dict[str, list[float]]]:
    """Each stance as ``{contact name: its pose as a list}`` (a primitive file's ``stances``)."""
    return [{c.name: _se3_to_list(c.pose) for c in st.contacts} for st in stances]


def primitive_stats(res, method: str) -> PrimitiveStats:
    """The :class:`PrimitiveStats` of a posture-optimization result, under a description of its method."""
    return PrimitiveStats(
        method=method,
        evaluations=res.nfev,
        wall_time_s=res.wall_time,
        via_points=len(res.times),
        failures=[f"{k}: {msg}" for k, msg in res.failures],
        statuses=sorted({s.torque_status for s in res.stats} | {s.momentum_status for s in res.stats}),
    )


def recorded_joints(robot: Robot, names) -> list[str]:
    """Coordinate names with joints named by role replaced by the robot's joint names (what the file records)."""
    return list(resolve_roles(robot, names))


def recorded_bounds(robot: Robot, bounds) -> dict[str, list[float]]:
    """``(name, low, high)`` bounds as the file records them: joint name -> ``[low, high]``."""
    return {recorded_joints(robot, [n])[0]: [lo, hi] for n, lo, hi in bounds}
