"""What a prior provider and the step planner tell each other.

The planner asks a provider (``plan_sequence(..., nominal=provider)``) for a step's nominal path
with a :class:`StepContext`; the provider answers with a :class:`NominalPath` (or None: the
interpolated stand-in). A *nominal path* is what a motion primitive gives the planner: a joint
path computed for some reference placement of the contacts. Anything with these attributes is one:

* ``path``: ``(K, nq)`` array of Pinocchio configurations;
* ``times``: ``(K,)`` time stamps [s];
* ``anchor_contact``: name of the contact (``"left_foot"``...) the path is anchored to;
* ``anchor_pose``: :class:`pinocchio.SE3` placement of that contact in the frame where the path
  was computed.

Both live here, below the planner and the primitives, so that a provider needs neither OMPL nor
the planner.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from natmo.robot.contacts import Stance
    from natmo.world.terrain import Terrain

__all__ = ["NominalPath", "StepContext"]


@runtime_checkable
class NominalPath(Protocol):
    """A primitive's nominal joint path (the prior's input). See the module docstring."""

    path: np.ndarray
    times: np.ndarray
    anchor_contact: str
    anchor_pose: pin.SE3


@dataclass(frozen=True)
class StepContext:
    """What a nominal-path provider is told about a step (see :func:`plan_sequence`'s ``nominal``).

    Attributes:
        index: Step number in the plan (0-based).
        kind: ``"add"`` or ``"remove"``.
        contact: The contact that changes.
        target: Its new surface (``"rung 2"``, ``"ground"``) for ``"add"``, its old one for ``"remove"``.
        stance: The stance held during the step.
        q_start: Start configuration; q_goal: the transition configuration.
        source: The contact's surface before the step (None: it was free); for ``"remove"``
            the same as ``target``.
        surfaces: Held contact name -> its surface during the step.
        next_target: For ``"remove"``: the surface the contact goes to next (the coming ``"add"``
            step's target; the move the weight shift prepares). None: not stated.
        target_pose: Where the contact goes: an ``"add"`` step's placement, a ``"remove"`` step's
            coming one (None: not stated).
        terrain: The terrain the step is on (None: not stated; surfaces are then told by name).
    """

    index: int
    kind: str
    contact: str
    target: str
    stance: Stance
    q_start: np.ndarray
    q_goal: np.ndarray
    source: str | None = None
    surfaces: dict[str, str] = field(default_factory=dict)
    next_target: str | None = None
    target_pose: pin.SE3 | None = None
    terrain: Terrain | None = None
