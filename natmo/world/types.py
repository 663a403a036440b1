"""The kinds natmo's layers share: contact changes, terrains, the planner's samplers, and the names of
terrain surfaces.

The enums are :class:`enum.StrEnum` s: a member equals its value (``ChangeKind.ADD == "add"``), so
Plan files, CSV rows and YAML keep their plain strings while code names the kind. A surface is
named ``"ground"`` or ``"rung i"``; :func:`surface_name` writes such a name and
:func:`surface_level` reads it back (the one place that parses it). A :class:`Failure` is why a
check, a step or a terrain failed, as a record that counters and tests read (never a string
parsed back).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from natmo.errors import ConfigError

__all__ = [
    "ChangeKind",
    "TerrainKind",
    "Sampler",
    "SAMPLERS",
    "Failure",
    "GROUND",
    "GROUND_LEVEL",
    "surface_name",
    "surface_level",
]

GROUND = "ground"
GROUND_LEVEL = -1  # the ground's level: rungs are 0, 1, ...


class ChangeKind(StrEnum):
    """What happens to a contact at the end of a step."""

    ADD = "add"
    REMOVE = "remove"


class TerrainKind(StrEnum):
    """The terrains natmo builds."""

    FLAT = "flat"
    LADDER = "ladder"
    STAIRS = "stairs"
    STONES = "stones"
    SURFACES = "surfaces"


class Sampler(StrEnum):
    """The step planner's samplers (``plan_sequence(sampler=...)``, a suite's ``samplers``; exported
    by :mod:`natmo.planner`).

    A member equals its name as a string (``Sampler.UNIFORM == "uniform"``), so Plan files, suites
    and result rows keep their strings and compare with the members directly.
    """

    #: The prior (Gaussian samples) around the optimized primitive's adapted path (the library's).
    PRIMITIVE = "primitive"
    #: The same prior around the interpolated stand-in path.
    INTERPOLATED = "interpolated"
    #: Uniform sampling of the ambient bounds: the unbiased baseline.
    UNIFORM = "uniform"
    #: The library's adapted path checked as it is (no sampling).
    FIXED = "fixed"

    @property
    def uses_library(self) -> bool:
        """Whether its nominal paths are the primitive library's (else the interpolated stand-in, or none)."""
        return self in (Sampler.PRIMITIVE, Sampler.FIXED)


#: The samplers' names, as plain strings.
SAMPLERS = tuple(s.value for s in Sampler)


@dataclass(frozen=True)
class Failure:
    """Why a validity check, a step or a terrain failed.

    Attributes:
        kind: What failed: a validity check's ``"joint limit"``, ``"ground"``, ``"swing clearance"``,
            ``"collision"``, ``"base tilt"``; an equilibrium's binding constraint ``"friction"``, ``"sole edge"``,
            ``"grasp bound"``, ``"torque limit"`` (:class:`natmo.robot.balance.Limit`); a terrain's
            ``"reach"``, ``"rung width"``, ``"rung overlap"``, ``"handhold"``; a step's ``"projection"`` (no candidate
            projected), ``"path"`` (no path, though every sample was valid), ``"budget"`` (the search's).
        where: The contact, joint, collision pair or surface (``""`` when none).
        value: The number behind it (an equilibrium margin, a height [m], a distance [m]; NaN if none).
        step: Index of the step in the plan (None: not a step's).
    """

    kind: str
    where: str = ""
    value: float = math.nan
    step: int | None = None

    @property
    def key(self) -> tuple[str, str]:
        """``(kind, where)``: what counters count."""
        return (self.kind, self.where)

    def __str__(self) -> str:
        return f"{self.kind} {self.where}".strip()


def surface_name(kind: str | int, index: int | None = None) -> str:
    """Name of a terrain surface: ``surface_name("ground")`` or ``surface_name(GROUND_LEVEL)`` is
    ``"ground"``; ``surface_name("rung", 3)`` or ``surface_name(3)`` is ``"rung 3"``."""
    if isinstance(kind, int):
        return GROUND if kind == GROUND_LEVEL else f"rung {kind}"
    return GROUND if kind == GROUND else f"{kind} {index}"


def surface_level(name: str) -> int:
    """Level of a surface name: :data:`GROUND_LEVEL` for ``"ground"``, ``i`` for ``"rung i"``.

    Raises:
        ConfigError: Not a surface name.
    """
    if name == GROUND:
        return GROUND_LEVEL
    kind, _, index = str(name).partition(" ")
    if kind == "rung" and index.isdigit():
        return int(index)
    raise ConfigError(f"surface: {name!r} is not a surface name ('ground' or 'rung <i>')")
