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
        from natmo.io import read_yaml

        path = Path(path)
        return cls.from_dict(read_yaml(path, what="robot config file"), path=path)

    @classmethod
    def from_dict(cls, raw: Any, *, path: Path) -> RobotConfig:
        """Build a config from an already parsed mapping (``path`` names it in errors)."""
        where = str(path)
        _need(isinstance(raw, dict), f"{where}: expected a mapping at the top level")
        fmt = raw.get("format")
        _need(fmt == FORMAT_VERSION, f"{where}: format must be {FORMAT_VERSION}, got {fmt!r}")
        known = {"format", "name", "model", "joint_groups", "velocity_limits", "contacts", "postures", "joint_roles"}
        unknown = sorted(set(raw) - known)
        _need(not unknown, f"{where}: unknown key(s) {unknown}; expected some of {sorted(known)}")
        name = _str(raw, "name", where)
        model = path.parent / _str(raw, "model", where)
        _need(model.is_file(), f"{where}: model: file not found: {model}")

        groups_raw = raw.get("joint_groups")
        _need(isinstance(groups_raw, dict) and groups_raw, f"{where}: joint_groups must be a non-empty mapping")
        groups = {}
        for g, joints in groups_raw.items():
            _need(
                isinstance(joints, list) and all(isinstance(j, str) for j in joints) and joints,
                f"{where}: joint_groups.{g} must be a non-empty list of joint names",
            )
            groups[str(g)] = tuple(joints)

        vel_raw = raw.get("velocity_limits", {})
        _need(isinstance(vel_raw, dict) and "default" in vel_raw, f"{where}: velocity_limits needs a 'default'")
        vel = {}
        for g, value in vel_raw.items():
            _need(g == "default" or g in groups, f"{where}: velocity_limits.{g}: unknown joint group")
            vel[str(g)] = _positive(value, f"{where}: velocity_limits.{g}")

        contacts_raw = raw.get("contacts")
        _need(isinstance(contacts_raw, dict) and contacts_raw, f"{where}: contacts must be a non-empty mapping")
        contacts: dict[str, FootSpec | GraspSpec] = {}
        for cname, spec in contacts_raw.items():
            key = f"{where}: contacts.{cname}"
            _need(isinstance(spec, dict), f"{key} must be a mapping")
            kind = spec.get("type")
            frame = _str(spec, "frame", key)
            if kind == "foot":
                corners = spec.get("corners")
                _need(
                    isinstance(corners, list) and len(corners) >= 3 and all(isinstance(c, str) for c in corners),
                    f"{key}.corners must list at least 3 site names",
                )
                contacts[cname] = FootSpec(
                    cname, frame, tuple(corners), _positive(spec.get("friction"), f"{key}.friction")
                )
            elif kind == "grasp":
                contacts[cname] = GraspSpec(
                    cname,
                    frame,
                    _triple(spec.get("force_limit"), f"{key}.force_limit"),
                    _triple(spec.get("moment_limit"), f"{key}.moment_limit"),
                )
            else:
                raise ConfigError(f"{key}.type must be 'foot' or 'grasp', got {kind!r}")

        postures = {}
        for pname, spec in (raw.get("postures") or {}).items():
            key = f"{where}: postures.{pname}"
            _need(isinstance(spec, dict), f"{key} must be a mapping")
            joints = spec.get("joints", {})
            _need(isinstance(joints, dict), f"{key}.joints must map joint names to degrees")
            stance = spec.get("stance", [])
            _need(
                isinstance(stance, list) and all(s in contacts for s in stance),
                f"{key}.stance must list contact names from {sorted(contacts)}, got {stance!r}",
            )
            postures[str(pname)] = PostureSpec(
                str(pname),
                {str(j): float(np.deg2rad(_number(a, f"{key}.joints.{j}"))) for j, a in joints.items()},
                tuple(stance),
            )
        roles = _roles(raw.get("joint_roles") or {}, groups, where)
        return cls(path, name, model.resolve(), groups, vel, contacts, postures, roles)


def builtin_config_dir() -> Path:
    """The folder of the robot descriptions shipped with natmo (``configs/robot``)."""
    return Path(str(importlib.resources.files("natmo.configs") / "robot"))


def resolve_robot_config(name_or_path: str | Path) -> Path:
    """A robot name (``"hrp2"``) or a path to a YAML file -> the YAML file's path.

    Raises:
        ConfigError: Neither a file nor a shipped robot of that name.
    """
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        if not p.is_file():
            raise ConfigError(f"{p}: robot config file not found")
        return p
    shipped = builtin_config_dir() / f"{name_or_path}.yaml"
    if shipped.is_file():
        return shipped
    names = sorted(f.stem for f in builtin_config_dir().glob("*.yaml"))
    raise ConfigError(f"unknown robot {str(name_or_path)!r}: not a file, and not one of the shipped robots {names}")


def _roles(raw: Any, groups: dict[str, tuple[str, ...]], where: str) -> dict[str, str]:
    """``joint_roles``: role name -> a joint named in ``joint_groups``."""
    _need(isinstance(raw, dict), f"{where}: joint_roles must map role names to joint names, got {raw!r}")
    grouped = {j for joints in groups.values() for j in joints}
    for role, joint in raw.items():
        _need(joint in grouped, f"{where}: joint_roles.{role}: {joint!r} is not a joint listed in joint_groups")
    return {str(r): str(j) for r, j in raw.items()}


def _need(cond: bool, message: str) -> None:
    if not cond:
        raise ConfigError(message)


def _str(d: dict, key: str, where: str) -> str:
    value = d.get(key)
    sep = "." if ": " in where else ": "
    _need(isinstance(value, str) and value != "", f"{where}{sep}{key} must be a non-empty string, got {value!r}")
    return value


def _number(value: Any, where: str) -> float:
    _need(
        isinstance(value, int | float) and not isinstance(value, bool) and np.isfinite(value),
        f"{where} must be a number, got {value!r}",
    )
    return float(value)


def _positive(value: Any, where: str) -> float:
    v = _number(value, where)
    _need(v > 0, f"{where} must be > 0, got {v}")
    return v


def _triple(value: Any, where: str) -> tuple[float, float, float]:
    if isinstance(value, int | float) and not isinstance(value, bool):
        value = [value] * 3
    _need(
        isinstance(value, list) and len(value) == 3, f"{where} must be a number or a list of 3 numbers, got {value!r}"
    )
    return tuple(_positive(v, f"{where}[{i}]") for i, v in enumerate(value))  # type: ignore[return-value]
