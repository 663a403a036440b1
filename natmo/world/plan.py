"""The Plan: what the step planner produces and the environments validate.

A :class:`Plan` is a sequence of :class:`PlanStep` s. Each step holds the stance it moves in (the
contacts that stay fixed, with their world placements), the contact that changes at its end
(``("add", name, pose)`` or ``("remove", name, None)``), its joint trajectory ``q(t)`` in
Pinocchio's convention, and statistics. A Plan is saved as a versioned JSON file (written
atomically) that carries the robot model's hash and the terrain's fingerprint; loading it for
another robot or terrain is refused.

Loading also checks the file's content (:func:`plan_problems`): every step's ``times`` as long as
its ``path``, finite and strictly increasing, contact names the robot knows, and the stored
terrain fingerprint recomputed from the stored terrain (a hand-edited terrain is refused, not
trusted). :func:`natmo.planner.verify.verify_plan` and :func:`natmo.envs.validate` run the same
checks on Plan objects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import pinocchio as pin

from natmo.errors import ConfigError, LibraryError, NatmoError
from natmo.io import FileRecord, read_versioned_json, write_versioned_json
from natmo.robot.contacts import Stance, make_contact
from natmo.robot.model import Robot
from natmo.robot.placement import placement_from_list as _se3_from_list  # x y z qx qy qz qw
from natmo.robot.placement import placement_to_list as _se3_to_list
from natmo.world.terrain import stance_on, terrain_from_dict
from natmo.world.types import ChangeKind

if TYPE_CHECKING:
    from natmo.robot.contacts import Stance
    from natmo.robot.model import Robot
    from natmo.world.terrain import Terrain

__all__ = [
    "step_surfaces",
    "ContactChange",
    "PlanStep",
    "Plan",
    "StepStats",
    "PlanStats",
    "PLAN_FORMAT",
    "PLAN_VERSION",
    "MAX_STEP_SECONDS",
    "plan_problems",
]

PLAN_FORMAT = "natmo-plan"
#: 2: steps carry their timing (``StepStats.timing``, ``binding``, ``hold``...); a hold is the last
#: configuration repeated. Version-1 files (quasi-static timing) are refused: re-plan.
PLAN_VERSION = 2
#: The longest a step may last [s]: the planner's steps take seconds; a longer one is a corrupt or
#: hand-edited file, refused before the validator or the retimer allocates samples for it.
MAX_STEP_SECONDS = 600.0


@dataclass(frozen=True)
class ContactChange:
    """The contact made or broken at the end of a step.

    Attributes:
        kind: ``"add"`` or ``"remove"``.
        name: Contact name (``left_hand``...).
        pose: World placement of the new contact (``"add"``), else None.
        target: What the contact is on (``"rung 3"``, ``"ground"``), for reports.
    """

    kind: ChangeKind
    name: str
    pose: pin.SE3 | None = None
    target: str = ""

    def __post_init__(self) -> None:
        if self.kind not in tuple(ChangeKind):
            raise ConfigError(f"contact change: kind must be one of {[k.value for k in ChangeKind]}, got {self.kind!r}")
        object.__setattr__(self, "kind", ChangeKind(self.kind))


@dataclass
class StepStats(FileRecord):
    """What the planner measured on one step (stored with the step in the Plan file).

    Attributes:
        time: Planning time of the step's motion [s]; total_time: with the nominal path, the
            shortcut and the time stamps [s].
        samples: Samples drawn; nodes: tree nodes (or a checked path's waypoints); iterations:
            RRT-Connect iterations; projections_failed: samples that did not project on the stance.
        validity_checks: Validity checks of this step's planning; validity_checks_total: of the
            whole search so far.
        sampler_spread: Mean spread of the prior's Gaussians at the end [ambient units] (NaN: uniform).
        nominal: The nominal path's origin: a primitive's name, ``"interpolated"`` or ``""`` (none).
        nominal_as_is: The nominal path was valid as it is (0 samples).
        nominal_rejected: Why the nominal path was not valid as it is.
        nominal_missing: Why no primitive served the step, naming its move (the provider's
            :meth:`~natmo.primitives.provider.LibraryProvider.missing`; empty: one did, or no
            provider was asked).
        nominal_distance: RMS joint-space distance of the path from the adapted nominal path [rad]
            (NaN: not measured).
        limb_travel: Joint travel per limb group [rad] (:func:`natmo.planner.sequence.limb_travel`).
        retime_factor: How much the step's time stamps were stretched (``natmo retime``; 1: not).
        timing: How the step was timed (:data:`natmo.world.pacing.TIMINGS`: ``"toppra"``,
            ``"quasi-static"``; ``""``: not recorded).
        comfort: The fraction of the time-optimal speed it moves at (NaN: not time-optimal).
        optimal_duration: Its motion's time-optimal duration, without the hold [s] (NaN: not computed).
        binding: What limits its time-optimal motion, with the share of the time each limit binds
            (``"CoP at left_foot 90 %, velocity of RLEG_JOINT3 10 %"``; ``""``: not computed).
        hold: Seconds its last configuration is held at rest for its contact change [s].
        end_speed: The path speed its motion ends with [ambient units/s, chord length of the tangent
            displacements]: > 0 where one timing carries it into the next step without stopping
            (:func:`natmo.world.pacing.time_plan`'s joined timing; the validator's reference is
            then one spline across the boundary); 0: it ends at rest.
    """

    RECORD: ClassVar[str] = "step statistics"

    time: float = 0.0
    total_time: float = 0.0
    samples: int = 0
    nodes: int = 0
    iterations: int = 0
    projections_failed: int = 0
    validity_checks: int = 0
    validity_checks_total: int = 0
    sampler_spread: float = math.nan
    nominal: str = ""
    nominal_as_is: bool = False
    nominal_rejected: str = ""
    nominal_missing: str = ""
    nominal_distance: float = math.nan
    limb_travel: dict[str, Any] = field(default_factory=dict)
    retime_factor: float = 1.0
    timing: str = ""
    comfort: float = math.nan
    optimal_duration: float = math.nan
    binding: str = ""
    hold: float = 0.0
    end_speed: float = 0.0


@dataclass
class PlanStats(FileRecord):
    """Whole-Plan statistics of :func:`natmo.planner.plan_sequence` (stored in the Plan file).

    Attributes:
        success: The search reached the goal (False for a partial Plan).
        time: Planning time of the whole search [s]; time_limit: the per-step limit it ran with [s].
        steps: Steps in the Plan; attempted_steps: steps planned, backtracked ones included.
        samples, validity_checks: Sums over the Plan's steps.
        steps_without_primitive: Steps planned around the interpolated stand-in.
        missing_primitives: Why, for each move of those steps that a provider was asked for
            (:attr:`StepStats.nominal_missing`, each once).
        primitives_used: Names of the primitives whose paths the Plan's steps used.
        step_records: One mapping per attempted step (its statistics, success, nominal origin),
            for the OMPL benchmark log.
        partial: The Plan holds the steps planned before a failure; error: that failure.
    """

    RECORD: ClassVar[str] = "plan statistics"

    success: bool = True
    time: float = 0.0
    time_limit: float = 0.0
    steps: int = 0
    attempted_steps: int = 0
    samples: int = 0
    validity_checks: int = 0
    steps_without_primitive: int = 0
    missing_primitives: list[str] = field(default_factory=list)
    primitives_used: list[str] = field(default_factory=list)
    step_records: list[dict[str, Any]] = field(default_factory=list)
    partial: bool = False
    error: str = ""


@dataclass
class PlanStep:
    """One step: a motion within a fixed stance, ending with one contact change.

    Attributes:
        contacts: Contact name -> world placement of the contacts held during the step.
        change: The contact change at the end of the step.
        path: Joint trajectory, shape ``(N, nq)`` (Pinocchio q).
        times: Time stamps of ``path`` [s], shape ``(N,)``, increasing from 0.
        stats: What the planner measured (:class:`StepStats`).
    """

    contacts: dict[str, pin.SE3]
    change: ContactChange
    path: np.ndarray
    times: np.ndarray
    stats: StepStats = field(default_factory=lambda: StepStats())

    def stance(self, robot: Robot, terrain: Terrain | None = None, surfaces: dict | None = None) -> Stance:
        """The step's stance as a :class:`~natmo.robot.Stance`; with ``terrain``, each foot has the
        friction of the surface it is on (:func:`~natmo.world.terrain.with_friction`: the surface
        ``surfaces`` names, else the one at its position), else the robot file's."""

        stance = Stance([make_contact(robot, n, pose) for n, pose in self.contacts.items()])
        return stance if terrain is None else stance_on(stance, terrain, surfaces)

    @property
    def duration(self) -> float:
        return float(self.times[-1]) if len(self.times) else 0.0


@dataclass
class Plan:
    """A planned contact sequence with its motions.

    Attributes:
        robot_hash: :attr:`Robot.model_hash` of the robot it was planned for.
        terrain: :meth:`Terrain.to_dict` of the terrain it was planned on.
        steps: The steps, in order.
        sampler: Name of the sampler used (``primitive``, ``uniform``, ``fixed``...).
        seed: The planner's seed.
        stats: Whole-plan statistics (:class:`PlanStats`).
        robot: Name of the robot it was planned for (its config's ``name``; ``""``: not recorded),
            so that a Plan file says which robot to load (:meth:`load_robot`).
    """

    robot_hash: str
    terrain: dict
    steps: list[PlanStep]
    sampler: str = ""
    seed: int | None = None
    stats: PlanStats = field(default_factory=lambda: PlanStats())
    robot: str = ""

    def load_robot(self) -> Robot:
        """The robot this Plan was made for, loaded by its recorded name (a shipped robot).

        Raises:
            ConfigError: No robot recorded, or not a shipped one (load it from its YAML file instead).
            LibraryError: The loaded robot's model is not the one the Plan was made for.
        """

        if not self.robot:
            raise ConfigError("plan: it records no robot name; load the robot it was made for yourself")
        try:
            robot = Robot.load(self.robot)
        except ConfigError as exc:
            raise ConfigError(
                f"plan: made for robot {self.robot!r}, which is not a shipped robot ({exc}); load it from its YAML file"
            ) from None
        if robot.model_hash != self.robot_hash:
            raise LibraryError(
                f"plan made for robot model {self.robot_hash!r}, not the shipped {self.robot!r} ({robot.model_hash}); "
                "re-plan for this robot"
            )
        return robot

    @property
    def terrain_fingerprint(self) -> str:

        return terrain_from_dict(self.terrain).fingerprint

    def terrain_object(self) -> Terrain:
        """The terrain, rebuilt from the stored description."""

        return terrain_from_dict(self.terrain)

    @property
    def duration(self) -> float:
        return sum(s.duration for s in self.steps)

    def save(self, path: str | Path) -> Path:
        """Write the plan as a versioned JSON file, atomically."""
        body = {
            "terrain": self.terrain,
            "terrain_fingerprint": self.terrain_fingerprint,
            "robot": self.robot,
            "sampler": self.sampler,
            "seed": self.seed,
            "stats": self.stats.to_dict(),
            "steps": [
                {
                    "contacts": {n: _se3_to_list(m) for n, m in s.contacts.items()},
                    "change": {
                        "kind": s.change.kind,
                        "name": s.change.name,
                        "pose": None if s.change.pose is None else _se3_to_list(s.change.pose),
                        "target": s.change.target,
                    },
                    "path": np.asarray(s.path),
                    "times": np.asarray(s.times),
                    "stats": s.stats.to_dict(),
                }
                for s in self.steps
            ],
        }
        return write_versioned_json(path, fmt=PLAN_FORMAT, version=PLAN_VERSION, robot_hash=self.robot_hash, body=body)

    @classmethod
    def load(cls, path: str | Path, *, robot: Robot | None = None, terrain: Terrain | None = None) -> Plan:
        """Read a plan file.

        Args:
            path: The file.
            robot: If given, the plan must have been made for this robot model.
            terrain: If given, the plan must have been made on this terrain (same fingerprint).

        Raises:
            LibraryError: Missing, corrupt, another version, another robot or another terrain;
                malformed content (see :func:`plan_problems`); a stored terrain fingerprint that
                does not match the stored terrain.
        """
        doc = read_versioned_json(
            path, fmt=PLAN_FORMAT, version=PLAN_VERSION, robot_hash=None if robot is None else robot.model_hash
        )
        try:
            steps = [
                PlanStep(
                    contacts={n: _se3_from_list(v) for n, v in s["contacts"].items()},
                    change=ContactChange(
                        s["change"]["kind"],
                        s["change"]["name"],
                        None if s["change"]["pose"] is None else _se3_from_list(s["change"]["pose"]),
                        s["change"].get("target", ""),
                    ),
                    path=np.asarray(s["path"], dtype=float),
                    times=np.asarray(s["times"], dtype=float),
                    stats=StepStats.from_dict(s.get("stats", {})),
                )
                for s in doc["steps"]
            ]
            stats = PlanStats.from_dict(doc.get("stats", {}))
            plan = cls(
                doc["robot_hash"], doc["terrain"], steps, doc.get("sampler", ""), doc.get("seed"), stats,
                doc.get("robot", ""),
            )  # fmt: skip
        except (ConfigError, KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            raise LibraryError(f"{path}: malformed plan ({type(exc).__name__}: {exc})") from None
        problems = plan_problems(plan, robot)
        if problems:
            more = f" (and {len(problems) - 1} more problems)" if len(problems) > 1 else ""
            raise LibraryError(f"{path}: malformed plan: {problems[0]}{more}")
        stored = doc.get("terrain_fingerprint")
        try:
            actual = plan.terrain_fingerprint  # recomputed from the stored terrain, not trusted
        except (NatmoError, KeyError, TypeError, ValueError, AttributeError) as exc:
            raise LibraryError(f"{path}: malformed plan: terrain: {type(exc).__name__}: {exc}") from None
        if stored != actual:
            raise LibraryError(
                f"{path}: terrain_fingerprint {stored!r} does not match the stored terrain ({actual}); "
                "the file was edited or is corrupt"
            )
        if terrain is not None and actual != terrain.fingerprint:
            raise LibraryError(
                f"{path}: planned on terrain {actual!r}, not this one ({terrain.fingerprint}); "
                "same config and seed give the same terrain"
            )
        return plan


def plan_problems(plan: Plan, robot: Robot | None = None) -> list[str]:
    """What is malformed in a Plan's structure (an empty list when nothing is).

    Checks every step: ``path`` a finite ``(N, nq)`` array with N >= 1 (``nq`` of ``robot`` when
    given), ``times`` N finite, strictly increasing values starting at >= 0, a change of kind
    ``add`` (with a pose) or ``remove``, and (with ``robot``) contact names the robot knows.
    """
    problems: list[str] = []
    known = None if robot is None else set(robot.contact_names)
    if not isinstance(plan.steps, list | tuple):
        return [f"steps: expected a list, got {type(plan.steps).__name__}"]
    for i, step in enumerate(plan.steps):
        where = f"step {i}"
        path = np.asarray(step.path)
        times = np.asarray(step.times)
        if path.ndim != 2 or len(path) < 1:
            problems.append(f"{where}: path must be a non-empty (N, nq) array, got shape {path.shape}")
        elif robot is not None and path.shape[1] != robot.nq:
            problems.append(f"{where}: path has {path.shape[1]} columns, the robot has nq = {robot.nq}")
        elif not np.all(np.isfinite(path)):
            problems.append(f"{where}: path has non-finite values")
        if times.ndim != 1 or (path.ndim >= 1 and len(times) != len(path)):
            problems.append(f"{where}: {times.size} times for {len(path) if path.ndim else 0} path configurations")
        elif not np.all(np.isfinite(times)):
            problems.append(f"{where}: times has non-finite values")
        elif np.any(np.diff(times) <= 0) or (len(times) and times[0] < 0):
            problems.append(f"{where}: times must start at >= 0 and be strictly increasing")
        elif len(times) and times[-1] > MAX_STEP_SECONDS:  # refused before a validator allocates for it
            longest = f"a step may last at most {MAX_STEP_SECONDS:g} s"
            problems.append(f"{where}: lasts {times[-1]:g} s (its last time); {longest}")
        change = step.change
        if change.kind == ChangeKind.ADD and change.pose is None:
            problems.append(f"{where}: an 'add' change needs a pose")
        if known is not None:
            names = [*step.contacts, change.name]
            bad = sorted({n for n in names if n not in known})
            if bad:
                problems.append(f"{where}: unknown contact name(s) {bad}; the robot has {sorted(known)}")
    return problems


def step_surfaces(plan: Plan, terrain=None) -> list[dict[str, str | tuple[str, ...]]]:
    """Per step, the surface(s) each contact's geometry may touch (replayed from the contact changes).

    A held contact touches its surface; the limb that moves to a new contact may touch the
    surface it left and the one it goes to (as in the planner). The feet start on the surface
    under them at the first step (``terrain``: the Plan's own by default).
    """
    terrain = plan.terrain_object() if terrain is None else terrain
    first = plan.steps[0].contacts if plan.steps else {}
    on: dict[str, str] = {
        n: terrain.surface_at(first[n].translation) if n in first else "ground" for n in ("left_foot", "right_foot")
    }
    left: dict[str, str] = {}
    out = []
    for step in plan.steps:
        surf: dict[str, str | tuple[str, ...]] = dict(on)
        name = step.change.name
        if step.change.kind == ChangeKind.ADD:
            surf[name] = (left[name], step.change.target) if name in left else step.change.target
            on[name] = step.change.target
        else:
            left[name] = on.pop(name)
        out.append(surf)
    return out
