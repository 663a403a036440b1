"""Robot descriptions: ``configs/robot/*.yaml`` parsed into a validated :class:`RobotConfig`.

A robot is described by a YAML file naming its MJCF model, its joint groups, its contacts and a
few named postures (see ``configs/robot/hrp2.yaml``). Parsing checks the file's structure only;
names are checked against the model when :class:`natmo.robot.Robot` loads it.
"""

from __future__ import annotations

import importlib.resources
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from natmo.errors import ConfigError
from natmo.io import names_a_path, read_yaml
from natmo.schema import AnyOf, Const, ListOf, MapOf, Num, Section, Str, Tagged, fail, validate

__all__ = [
    "FORMAT_VERSION",
    "FootSpec",
    "GraspSpec",
    "PostureSpec",
    "RobotConfig",
    "builtin_config_dir",
    "resolve_robot_config",
]

FORMAT_VERSION = 1

_TRIPLE = AnyOf(Num(gt=0), ListOf(Num(gt=0), length=3))
#: The robot YAML file (``configs/robot/hrp2.yaml``); names are checked against the model later.
ROBOT_SCHEMA = Section(
    {
        "format": Const(FORMAT_VERSION),
        "name": Str(),
        "model": Str(),
        "joint_groups": MapOf(ListOf(Str(), min_len=1), min_len=1),
        "velocity_limits": MapOf(Num(gt=0), default={}),
        "contacts": MapOf(
            Tagged(
                "type",
                {
                    "foot": Section({"frame": Str(), "corners": ListOf(Str(), min_len=3), "friction": Num(gt=0)}),
                    "grasp": Section({"frame": Str(), "force_limit": _TRIPLE, "moment_limit": _TRIPLE}),
                },
            ),
            min_len=1,
        ),
        "postures": MapOf(
            Section({"joints": MapOf(Num(), default={}), "stance": ListOf(Str(), default=[])}),
            default={},
            nullable=True,
        ),
        "joint_roles": MapOf(Str(), default={}, nullable=True),
    }
)


@dataclass(frozen=True)
class FootSpec:
    """A foot contact: a rectangle given by corner sites in the sole frame's z = 0 plane."""

    name: str
    frame: str
    corners: tuple[str, ...]
    friction: float


@dataclass(frozen=True)
class GraspSpec:
    """A hand grasp on a rung, with box bounds on its wrench in the grasp frame [N, N m]."""

    name: str
    frame: str
    force_limit: tuple[float, float, float]
    moment_limit: tuple[float, float, float]


@dataclass(frozen=True)
class PostureSpec:
    """A named posture: joint angles [rad] and the stance whose soles rest on z = 0."""

    name: str
    joints: dict[str, float]
    stance: tuple[str, ...]


@dataclass(frozen=True)
class RobotConfig:
    """A parsed robot description.

    Attributes:
        path: The YAML file it came from.
        name: Robot name.
        model_path: Absolute path of the MJCF model.
        joint_groups: Group name -> joint names.
        velocity_limits: Group name (or ``"default"``) -> velocity limit [rad/s].
        contacts: Contact name -> :class:`FootSpec` or :class:`GraspSpec`.
        postures: Posture name -> :class:`PostureSpec`.
        joint_roles: Role (``waist_yaw``, ``right_knee``...) -> joint name: how code names a joint
            without writing a robot's joint names (:mod:`natmo.robot.roles`).
    """

    path: Path
    name: str
    model_path: Path
    joint_groups: dict[str, tuple[str, ...]]
    velocity_limits: dict[str, float]
    contacts: dict[str, FootSpec | GraspSpec]
    postures: dict[str, PostureSpec] = field(default_factory=dict)
    joint_roles: dict[str, str] = field(default_factory=dict)

    @classmethod
    def from_file(cls, path: str | Path) -> RobotConfig:
        """Parse a robot YAML file.

        Raises:
            ConfigError: The file is missing, not YAML, or malformed; the message names the key.
        """

        path = Path(path)
        return cls.from_dict(read_yaml(path, what="robot config file"), path=path)

    @classmethod
    def from_dict(cls, raw: Any, *, path: Path) -> RobotConfig:
        """Build a config from an already parsed mapping (``path`` names it in errors)."""
        where = str(path)
        doc = validate(ROBOT_SCHEMA, raw, where)
        model = path.parent / doc["model"]
        if not model.is_file():
            fail(where, "model", f"file not found: {model}", doc["model"])
        groups = {g: tuple(joints) for g, joints in doc["joint_groups"].items()}
        vel = doc["velocity_limits"]
        if "default" not in vel:
            fail(where, "velocity_limits", "needs a 'default' entry", vel)
        for g in vel:
            if g != "default" and g not in groups:
                fail(where, f"velocity_limits.{g}", f"unknown joint group; known: {sorted(groups)}", g)
        contacts: dict[str, FootSpec | GraspSpec] = {}
        for cname, spec in doc["contacts"].items():
            if spec["type"] == "foot":
                contacts[cname] = FootSpec(cname, spec["frame"], tuple(spec["corners"]), spec["friction"])
            else:
                contacts[cname] = GraspSpec(
                    cname, spec["frame"], _triple(spec["force_limit"]), _triple(spec["moment_limit"])
                )
        postures = {}
        for pname, spec in doc["postures"].items():
            for i, s in enumerate(spec["stance"]):
                if s not in contacts:
                    fail(where, f"postures.{pname}.stance[{i}]", f"not a contact name; known: {sorted(contacts)}", s)
            joints = {j: float(np.deg2rad(a)) for j, a in spec["joints"].items()}
            postures[pname] = PostureSpec(pname, joints, tuple(spec["stance"]))
        roles = _roles(doc["joint_roles"], groups, where)
        return cls(path, doc["name"], model.resolve(), groups, vel, contacts, postures, roles)


def builtin_config_dir() -> Path:
    """The folder of the robot descriptions shipped with natmo (``configs/robot``)."""
    return Path(str(importlib.resources.files("natmo.configs") / "robot"))


def resolve_robot_config(name_or_path: str | Path) -> Path:
    """A robot name (``"hrp2"``) or a path to a YAML file -> the YAML file's path (a path is a
    ``Path`` or text with a suffix or a separator, :func:`natmo.io.names_a_path`).

    Raises:
        ConfigError: Neither a file nor a shipped robot of that name.
    """

    p = Path(name_or_path)
    if names_a_path(name_or_path):  # a suffix or a separator: a path; a bare name: a shipped robot
        if not p.is_file():
            raise ConfigError(f"{p}: robot config file not found")
        return p
    shipped = builtin_config_dir() / f"{name_or_path}.yaml"
    if shipped.is_file():
        return shipped
    names = sorted(f.stem for f in builtin_config_dir().glob("*.yaml"))
    here = f"; for the file {str(p)!r} here, write ./{p}" if p.is_file() else ""
    raise ConfigError(f"unknown robot {str(name_or_path)!r}: not one of the shipped robots {names}{here}")


def _triple(value: float | list[float]) -> tuple[float, float, float]:
    """A wrench bound given as one number for all three axes, or as three numbers."""
    return tuple(value) if isinstance(value, list) else (value, value, value)  # type: ignore[return-value]


def _roles(roles: dict[str, str], groups: dict[str, tuple[str, ...]], where: str) -> dict[str, str]:
    """``joint_roles``: role name -> a joint named in ``joint_groups``."""
    grouped = {j for joints in groups.values() for j in joints}
    for role, joint in roles.items():
        if joint not in grouped:
            fail(where, f"joint_roles.{role}", "not a joint listed in joint_groups", joint)
    return dict(roles)
