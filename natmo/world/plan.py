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

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from natmo.errors import LibraryError, NatmoError
from natmo.io import read_versioned_json, write_versioned_json
from natmo.robot.placement import placement_from_list as _se3_from_list  # x y z qx qy qz qw
from natmo.robot.placement import placement_to_list as _se3_to_list

if TYPE_CHECKING:
    from natmo.robot.contacts import Stance
    from natmo.robot.model import Robot
    from natmo.world.terrain import Terrain

__all__ = ["ContactChange", "PlanStep", "Plan", "PLAN_FORMAT", "PLAN_VERSION", "plan_problems"]

PLAN_FORMAT = "natmo-plan"
PLAN_VERSION = 1


@dataclass(frozen=True)
class ContactChange:
    """The contact made or broken at the end of a step.

    Attributes:
        kind: ``"add"`` or ``"remove"``.
        name: Contact name (``left_hand``...).
        pose: World placement of the new contact (``"add"``), else None.
        target: What the contact is on (``"rung 3"``, ``"ground"``), for reports.
    """

    kind: str
    name: str
    pose: pin.SE3 | None = None
    target: str = ""


@dataclass
class PlanStep:
    """One step: a motion within a fixed stance, ending with one contact change.

    Attributes:
        contacts: Contact name -> world placement of the contacts held during the step.
        change: The contact change at the end of the step.
        path: Joint trajectory, shape ``(N, nq)`` (Pinocchio q).
        times: Time stamps of ``path`` [s], shape ``(N,)``, increasing from 0.
        stats: Planner statistics (``time``, ``samples``, ``validity_checks``, ``nodes``...).
    """

    contacts: dict[str, pin.SE3]
    change: ContactChange
    path: np.ndarray
    times: np.ndarray
    stats: dict[str, Any] = field(default_factory=dict)

    def stance(self, robot: Robot, terrain: Terrain | None = None) -> Stance:
        """The step's stance as a :class:`~natmo.robot.Stance`; with ``terrain``, each foot has the
        friction of the surface it is on (else the robot file's)."""
        from natmo.robot.contacts import FootContact, Stance, make_contact

        out = []
        for n, pose in self.contacts.items():
            c = make_contact(robot, n, pose)
            if terrain is not None and isinstance(c, FootContact):
                c = replace(c, friction=terrain.friction_at(pose.translation))
            out.append(c)
        return Stance(out)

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
        stats: Whole-plan statistics.
    """

    robot_hash: str
    terrain: dict
    steps: list[PlanStep]
    sampler: str = ""
    seed: int | None = None
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def terrain_fingerprint(self) -> str:
        from natmo.world.terrain import terrain_from_dict

        return terrain_from_dict(self.terrain).fingerprint

    def terrain_object(self) -> Terrain:
        """The terrain, rebuilt from the stored description."""
        from natmo.world.terrain import terrain_from_dict

        return terrain_from_dict(self.terrain)

    @property
    def duration(self) -> float:
        return sum(s.duration for s in self.steps)

    def save(self, path: str | Path) -> Path:
        """Write the plan as a versioned JSON file, atomically."""
        body = {
            "terrain": self.terrain,
            "terrain_fingerprint": self.terrain_fingerprint,
            "sampler": self.sampler,
            "seed": self.seed,
            "stats": self.stats,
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
                    "stats": s.stats,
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
                    stats=s.get("stats", {}),
                )
                for s in doc["steps"]
            ]
            plan = cls(
                doc["robot_hash"], doc["terrain"], steps, doc.get("sampler", ""), doc.get("seed"), doc.get("stats", {})
            )
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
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
        change = step.change
        if change.kind not in ("add", "remove"):
            problems.append(f"{where}: change.kind must be 'add' or 'remove', got {change.kind!r}")
        elif change.kind == "add" and change.pose is None:
            problems.append(f"{where}: an 'add' change needs a pose")
        if known is not None:
            names = [*step.contacts, change.name]
            bad = sorted({n for n in names if n not in known})
            if bad:
                problems.append(f"{where}: unknown contact name(s) {bad}; the robot has {sorted(known)}")
    return problems
