"""Primitives as the planner's priors: a nominal-path provider backed by a primitive library.

:func:`natmo.planner.plan_sequence` asks its ``nominal`` provider for each step's nominal path
with a :class:`~natmo.planner.StepContext`. :func:`library_provider` answers from a
:class:`~natmo.primitives.library.PrimitiveLibrary`:

* a step that *adds* a limb's contact on a rung uses ``ladder_<side>_<limb>_up``; on the ground,
  ``walk_step_<side>`` -- the part of the primitive's schedule where that limb is free (its swing);
* a step that *removes* a contact uses the part of the same primitive before the swing (the
  weight shift), when the primitive has one;
* anything else, or a primitive whose anchor contact is not held in the step, gets None, and
  the planner falls back to its interpolated stand-in.

The planner adapts the returned path to the actual terrain (base moved by
``actual_anchor * anchor_pose^-1``, then projected onto the actual stance).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from natmo.planner import StepContext
    from natmo.primitives.library import Primitive, PrimitiveLibrary

__all__ = ["PrimitiveNominalPath", "library_provider", "primitive_for_step"]


@dataclass(frozen=True)
class PrimitiveNominalPath:
    """A segment of a primitive's nominal path (implements the planner's ``NominalPath``)."""

    path: np.ndarray
    times: np.ndarray
    anchor_contact: str
    anchor_pose: pin.SE3
    primitive: str


def primitive_for_step(ctx: StepContext) -> str | None:
    """The library name of the primitive that matches a step, or None."""
    side = ctx.contact.split("_")[0]  # right / left
    limb = ctx.contact.split("_")[-1]  # hand / foot
    if side not in ("right", "left") or limb not in ("hand", "foot"):
        return None
    if ctx.target.startswith("rung"):
        return f"ladder_{side}_{limb}_up"
    if ctx.target == "ground" and limb == "foot":
        return f"walk_step_{side}"
    return None


def _segment(prim: Primitive, kind: str) -> tuple[np.ndarray, np.ndarray] | None:
    """The swing part (``kind == "add"``) or the part before it (``"remove"``) of a primitive."""
    moving = prim.moving_contact
    phases = prim.schedule or []
    swing = [ph for ph in phases if moving is not None and moving not in ph.get("contacts", [])]
    if not swing:
        return (prim.path, prim.times) if kind == "add" else None
    if kind == "add":
        t0, t1 = swing[0]["t_start"], swing[-1]["t_end"]
    else:
        t0, t1 = prim.times[0], swing[0]["t_start"]
    mask = (prim.times >= t0 - 1e-9) & (prim.times <= t1 + 1e-9)
    if mask.sum() < 2:
        return None
    return prim.path[mask], prim.times[mask] - prim.times[mask][0]


def library_provider(library: PrimitiveLibrary):
    """A ``nominal`` provider for :func:`natmo.planner.plan_sequence` backed by ``library``."""

    def provide(ctx: StepContext) -> PrimitiveNominalPath | None:
        name = primitive_for_step(ctx)
        if name is None or name not in library:
            return None
        prim = library.get(name)
        if not prim.success or prim.anchor_contact not in ctx.stance:
            return None
        seg = _segment(prim, ctx.kind)
        if seg is None:
            return None
        return PrimitiveNominalPath(seg[0], seg[1], prim.anchor_contact, prim.anchor_pose, name)

    return provide
