"""Primitive specifications: a motion primitive stated in YAML (``configs/primitives/*.yaml``).

A spec file::

    format: 1
    name: walk_step_left            # the library entry's name
    kind: walking                   # walking | climbing | weight_shift | reaching
    parameters:                     # kind-specific (see below); units SI, angles in degrees where *_deg
      side: left
      stride: 0.25
      via_points: 70
    objective:                      # which coordinates minimize what (names from natmo.robot.coordinates_for,
      torque_vars: [com_z]          # joints by name or by their role in the robot YAML: natmo.robot.roles)
      momentum_vars: [body_roll, body_pitch, waist_yaw, right_shoulder_pitch, right_elbow, left_shoulder_pitch,
                      left_elbow]   # L^T L (eq. 11)
      bounds: {com_z: [-0.02, 0.03]}   # offsets from nominal [m, rad]

Parameters per kind (every key optional, defaults from :class:`~natmo.primitives.walking.WalkingParams`
and :class:`~natmo.primitives.climbing.ClimbingParams`):

* walking: ``side`` (left/right: the swing foot), ``stride``, ``step_height``, ``double_support``,
  ``single_support``, ``via_points``, ``com_shift``, ``foot_y``, ``max_change``, ``min_knee_deg``,
  ``rise``, ``start_rise``, ``turn``, ``crouch``, ``com_reach``; objective keys ``torque_vars``,
  ``momentum_vars``, ``bounds``, ``regularization``.
* climbing: ``limb`` (left_hand/right_hand/left_foot/right_foot), ``terrain`` (a shipped terrain
  name or path; its rungs are made even), ``foot_rung``, ``hand_offset``, ``grasp_pitch_deg``,
  ``hand_width``, ``foot_width``, ``duration``, ``via_points``, ``hand_clearance``,
  ``foot_clearance``, ``lift``, ``start`` (the move's start stance: contact -> rung index or
  ``ground``; a hand left out is free) and ``to`` (the moving limb's target rung); objective
  keys ``torque_vars``, ``momentum_vars``, ``bounds``, ``regularization``,
  ``joint_velocity_weight``.
* weight_shift: ``before`` (the climbing move it prepares: the name of a climbing spec in the same
  folder, else a shipped one; the shift ends where that move's primitive starts, in its start
  stance), ``after`` (the move before it, which ends in that stance: where the shift starts),
  ``duration``, ``via_points``; objective keys ``torque_vars``, ``momentum_vars``, ``bounds``,
  ``regularization`` (:class:`~natmo.primitives.weight_shift.WeightShiftParams`).
* reaching: free-form ``parameters`` and ``objective`` mappings, read by the reaching builder
  (``natmo.primitives.reaching``); only ``via_points`` is checked here.

Errors are :class:`~natmo.errors.ConfigError` naming the file and the key
(``configs/primitives/walk.yaml: parameters.via_points: must be an integer >= 1, got 0``).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from natmo.errors import ConfigError
from natmo.io import read_yaml
from natmo.primitives.climbing import DEFAULT_CLIMB_BOUNDS, ClimbingParams
from natmo.primitives.walking import DEFAULT_BOUNDS, WalkingParams
from natmo.primitives.weight_shift import DEFAULT_SHIFT_BOUNDS, WeightShiftParams
from natmo.robot import Stance, coordinates_for
from natmo.schema import (
    OPTIONAL,
    AnyOf,
    Anything,
    Bool,
    Const,
    Interval,
    ListOf,
    MapOf,
    Num,
    Section,
    Str,
    Tagged,
    fail,
    validate,
)

if TYPE_CHECKING:
    from natmo.robot import Robot

__all__ = ["PrimitiveSpec", "load_spec", "parse_spec", "builtin_specs", "SPEC_FORMAT", "KINDS", "known_coordinates"]

SPEC_FORMAT = 1

_NUM = Num(default=OPTIONAL)
_COUNT = Num(integer=True, ge=0, default=OPTIONAL)
_VIA_POINTS = Num(integer=True, ge=1, default=OPTIONAL)
_NAMES = ListOf(Str(), default=OPTIONAL)
#: The objective of a walking or climbing spec (coordinate names are checked against a robot later).
_VAR_OBJECTIVE = Section(
    {
        "torque_vars": _NAMES,
        "momentum_vars": _NAMES,
        "bounds": MapOf(Interval(finite=False), default=OPTIONAL),
        "regularization": Num(ge=0, default=OPTIONAL),
    },
    nullable=True,
)
#: A climbing spec's objective: the same, and the weight of the joints' speed beside L^T L.
_CLIMB_OBJECTIVE = Section(
    {**_VAR_OBJECTIVE.fields, "joint_velocity_weight": Num(ge=0, default=OPTIONAL)},
    nullable=True,
)
_WALKING = {
    "side": Str(choices=("left", "right"), default=OPTIONAL),
    "via_points": _VIA_POINTS,
    **dict.fromkeys(
        (
            "stride",
            "step_height",
            "double_support",
            "single_support",
            "com_shift",
            "foot_y",
            "max_change",
            "min_knee_deg",
            "rise",
            "start_rise",
            "turn",
            "crouch",
            "com_reach",
        ),
        _NUM,
    ),
}
_CLIMBING = {
    "limb": Str(choices=("left_hand", "right_hand", "left_foot", "right_foot")),
    "terrain": Anything(default=OPTIONAL),  # a shipped terrain name, a path or a mapping (load_terrain)
    "start": MapOf(AnyOf(Const("ground"), Num(integer=True, ge=0)), default=OPTIONAL),
    "via_points": _VIA_POINTS,
    "hold_torque": Bool(default=OPTIONAL),
    **dict.fromkeys(("foot_rung", "hand_offset", "to"), _COUNT),
    **dict.fromkeys(
        ("grasp_pitch_deg", "hand_width", "foot_width", "duration", "hand_clearance", "foot_clearance", "lift"), _NUM
    ),
}
_SPEC_NAME = Str(pattern=r"[\w-]+", what="the name of a climbing spec (letters, digits, _ -)")
_WEIGHT_SHIFT = {"before": _SPEC_NAME, "after": _SPEC_NAME, "via_points": _VIA_POINTS, "duration": _NUM}
_FREE = Section({}, extra=Anything(), nullable=True)
_HEAD = {
    "format": Const(SPEC_FORMAT, default=SPEC_FORMAT),
    "name": Str(pattern=r"[\w-]+", what="a non-empty identifier (letters, digits, _ -)"),
    "description": Anything(default=OPTIONAL),
}
#: A primitive spec file (``configs/primitives/*.yaml``); its ``kind`` picks the parameters' schema.
SPEC_SCHEMA = Tagged(
    "kind",
    {
        "walking": Section({**_HEAD, "parameters": Section(_WALKING, nullable=True), "objective": _VAR_OBJECTIVE}),
        "climbing": Section({**_HEAD, "parameters": Section(_CLIMBING, nullable=True), "objective": _CLIMB_OBJECTIVE}),
        "weight_shift": Section({**_HEAD, "parameters": Section(_WEIGHT_SHIFT), "objective": _VAR_OBJECTIVE}),
        "reaching": Section(
            {
                **_HEAD,
                "parameters": Section({"via_points": _VIA_POINTS}, extra=Anything(), nullable=True),
                "objective": _FREE,
            }
        ),
    },
)
#: The primitive kinds a spec may state (one schema section each).
KINDS = tuple(SPEC_SCHEMA.variants)


@dataclass(frozen=True)
class PrimitiveSpec:
    """A parsed primitive spec.

    Attributes:
        name: Library entry name.
        kind: ``walking``, ``climbing``, ``weight_shift`` or ``reaching``.
        parameters: Kind-specific parameters (checked for walking and climbing).
        objective: Variable sets, bounds and weights.
        source: The file it came from (or ``"<dict>"``).
        raw: The mapping as read (for hashing and the library file).
    """

    name: str
    kind: str
    parameters: dict[str, Any]
    objective: dict[str, Any]
    source: str = "<dict>"
    raw: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def digest(self) -> str:
        """Hash of the spec's content and of the parameters it resolves to (defaults included).

        A library file built from another spec, or with other defaults, is out of date (a weight
        shift's also when a move it names changes).
        """
        resolved: Any = None
        if self.kind == "walking":
            resolved = asdict(self.walking_params())
        elif self.kind == "climbing":
            resolved = asdict(self.climbing_params())
        elif self.kind == "weight_shift":
            moves = {key: self.move_spec(key).digest for key in ("before", "after")}
            resolved = {"params": asdict(self.weight_shift_params()), "moves": moves}
        blob = json.dumps(
            {"name": self.name, "kind": self.kind, "p": self.parameters, "o": self.objective, "resolved": resolved},
            sort_keys=True,
            default=str,
        )
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def walking_params(self):
        """:class:`~natmo.primitives.walking.WalkingParams` of a walking spec."""
        p = {k: v for k, v in self.parameters.items() if k != "side"}
        o = self.objective
        bounds = dict(DEFAULT_BOUNDS)
        bounds.update({k: tuple(v) for k, v in o.get("bounds", {}).items()})
        kw: dict[str, Any] = {"bounds": tuple((k, *v) for k, v in bounds.items())}
        for key in ("torque_vars", "momentum_vars"):
            if key in o:
                kw[key] = tuple(o[key])
        if "regularization" in o:
            kw["regularization"] = o["regularization"]
        return _construct(WalkingParams, self.source, {**p, **kw})

    def climbing_params(self):
        """:class:`~natmo.primitives.climbing.ClimbingParams` of a climbing spec."""
        p = {k: v for k, v in self.parameters.items() if k not in ("limb", "terrain", "grasp_pitch_deg", "start")}
        if "start" in self.parameters:
            p["start"] = tuple((n, -1 if v == "ground" else v) for n, v in self.parameters["start"].items())
        if "grasp_pitch_deg" in self.parameters:
            p["grasp_pitch"] = float(np.radians(self.parameters["grasp_pitch_deg"]))
        o = self.objective
        bounds = dict(DEFAULT_CLIMB_BOUNDS)
        bounds.update({k: tuple(v) for k, v in o.get("bounds", {}).items()})
        p["bounds"] = tuple((k, *v) for k, v in bounds.items())
        for key in ("momentum_vars", "torque_vars"):
            if key in o:
                p[key] = tuple(o[key])
        for key in ("regularization", "joint_velocity_weight"):
            if key in o:
                p[key] = o[key]
        return _construct(ClimbingParams, self.source, p)

    def weight_shift_params(self):
        """:class:`~natmo.primitives.weight_shift.WeightShiftParams` of a weight-shift spec."""
        p = {k: v for k, v in self.parameters.items() if k in ("duration", "via_points")}
        o = self.objective
        bounds = dict(DEFAULT_SHIFT_BOUNDS)
        bounds.update({k: tuple(v) for k, v in o.get("bounds", {}).items()})
        p["bounds"] = tuple((k, *v) for k, v in bounds.items())
        for key in ("torque_vars", "momentum_vars"):
            if key in o:
                p[key] = tuple(o[key])
        if "regularization" in o:
            p["regularization"] = o["regularization"]
        return _construct(WeightShiftParams, self.source, p)

    def move_spec(self, key: str) -> PrimitiveSpec:
        """The climbing spec a weight shift names as ``parameters[key]`` (``before`` or ``after``):
        ``<name>.yaml`` beside this spec's file, else the shipped one.

        Raises:
            ConfigError: No such spec, or one that is not a climbing move stating its ``start``
                and ``to``.
        """
        name = self.parameters[key]
        here = Path(self.source).parent / f"{name}.yaml" if self.source != "<dict>" else None
        path = here if here is not None and here.is_file() else None
        if path is None:
            path = next((p for p in builtin_specs() if p.stem == name), None)
        if path is None:
            shipped = sorted(p.stem for p in builtin_specs())
            fail(self.source, f"parameters.{key}", f"no climbing spec named so (shipped: {shipped})", name)
        spec = load_spec(path)
        if spec.kind != "climbing" or "start" not in spec.parameters or "to" not in spec.parameters:
            fail(self.source, f"parameters.{key}", f"{path} is not a climbing move with a start and a to", name)
        return spec


def _construct(cls, where: str, kw: dict):
    try:
        return cls(**kw)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def known_coordinates(robot: Robot) -> set[str]:
    """Every coordinate name the robot's contact modes can use (``com_z``, ``body_pitch``, joints, ``rh_x``...)."""
    q = robot.posture("half_sitting")
    names: set[str] = set()
    feet = [c for c in robot.contact_names if c.endswith("foot")]
    for foot in feet:
        st = Stance.from_configuration(robot, q, [foot])
        for arms in ("pose", "joints"):
            names.update(coordinates_for(robot, st, arms=arms).names)
    return names | set(robot.config.joint_roles)  # joints by role (natmo.robot.roles)


def parse_spec(raw: Any, *, source: str = "<dict>", robot: Robot | None = None) -> PrimitiveSpec:
    """Check and parse a spec mapping.

    Args:
        raw: The mapping (as read from YAML).
        source: Where it came from (for messages).
        robot: When given, coordinate names in the objective are checked against its coordinates.

    Raises:
        ConfigError: Malformed spec, naming the key.
    """
    validate(SPEC_SCHEMA, raw, source)
    kind = raw["kind"]
    params, objective = dict(raw.get("parameters") or {}), dict(raw.get("objective") or {})
    if robot is not None and kind in ("walking", "climbing", "weight_shift"):
        known = known_coordinates(robot)
        for key in ("torque_vars", "momentum_vars", "bounds"):
            bad = sorted(set(objective.get(key, [])) - known)
            if bad:
                fail(source, f"objective.{key}", f"unknown coordinate name(s) {bad}; known: {sorted(known)}", bad)
    spec = PrimitiveSpec(raw["name"], kind, params, objective, source, raw)
    for key in ("before", "after") if kind == "weight_shift" else ():  # named moves: climbing specs
        spec.move_spec(key)
    return spec


def load_spec(path: str | Path, *, robot: Robot | None = None) -> PrimitiveSpec:
    """Read and parse a spec file.

    Raises:
        ConfigError: Missing, not YAML, or malformed.
    """
    path = Path(path)
    return parse_spec(read_yaml(path, what="primitive spec"), source=str(path), robot=robot)


def builtin_specs() -> list[Path]:
    """The spec files shipped in ``configs/primitives/``, sorted by name."""
    folder = resources.files("natmo.configs") / "primitives"
    return sorted(Path(str(p)) for p in folder.iterdir() if str(p).endswith(".yaml"))
