"""The junction of a weight shift and a swing, blended so that the robot need not stop there.

A weight shift (a ``remove`` step of a foot, double support) ends where the swing of that foot (the
next step, ``add`` of the same foot, single support) starts; the two paths meet there at an angle
(measured on the ``flat`` suite's Plans: the cosine of their directions 0.2 typically, -0.5 to -0.65
at some), and a path speed through a corner needs an infinite acceleration. So the joined timing
(:func:`natmo.world.pacing.time_plan` with ``PaceOptions(join="swing")``) first rounds the corner:

* the *tail* of the weight shift whose configurations the swing's stance already holds at rest
  (the centre of mass over the stance foot: each one valid under the swing step's own validity
  test, :class:`~natmo.world.validity.StepValidity`) is taken off the weight shift, which now ends
  where that tail begins;
* over the tail's chord length ``w_a`` and the swing's first ``w_b``, the two motions overlap:
  in tangent coordinates about the junction, ``x(τ) = x_A(s_a + w_a h_a(τ)) + x_B(w_b h_b(τ))``
  with ``h_a(τ) = 2τ - τ²`` (the shift's motion running out: ``h_a'(1) = 0``) and ``h_b(τ) = τ²``
  (the foot's lift starting: ``h_b'(0) = 0``), so the blended path leaves the shortened weight
  shift along its direction and joins the swing along the swing's: the foot lifts while the
  centre of mass still moves;
* every blended configuration is projected onto the swing's stance (the stance foot exactly in
  place, :func:`natmo.robot.ik.project`) and checked by the swing step's validity test (joint
  limits, collisions, the swinging foot's clearance, static balance on the stance foot, the base's
  tilt) -- the checks :func:`natmo.planner.verify.verify_plan` makes; where one fails, the window is
  halved, and with no valid window the junction stays a corner (the steps then stop there).

The blended configurations replace the tail and the swing's first configurations in the swing
step: each step keeps its stance and its contact change; the weight shift's last configuration
is one the swing's stance holds (as ``verify_plan`` requires of a ``remove`` step's end).

A swing's landing and the next weight shift (``inside="first"``) are blended the same way, the
other way round: the weight shift's *start* that the swing's stance holds (the centre of mass still
over the stance foot) is blended with the swing's end, in the swing step, and the weight shift
starts where that start ends. The foot lands along the weight shift's direction, in which it does
not move: it touches down at rest (to first order) while the body moves on.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.errors import NatmoError
from natmo.robot.config import FootSpec
from natmo.robot.ik import project
from natmo.world.types import ChangeKind
from natmo.world.validity import StepValidity, Swing, max_tilt_deg

if TYPE_CHECKING:
    from natmo.robot.model import Robot

__all__ = ["Blend", "blend_junction", "step_validity", "BLEND_SAMPLES", "SOLE_MARGIN", "LOAD_SAFETY"]

#: The most configurations a blend is sampled at.
BLEND_SAMPLES = 24
#: The soles' margin [m] and the bounds' fraction a blended configuration is balanced with: the planner's
#: (``PlannerOptions.sole_margin`` and ``load_safety``, whose defaults they are).
SOLE_MARGIN = 0.02
LOAD_SAFETY = 0.8


@dataclass(frozen=True)
class Blend:
    """A rounded junction.

    Attributes:
        first: The first step's path (a weight shift: its tail taken off, it ends where the blend
            starts; a swing: the blend in place of its last configurations).
        second: The next step's path (a swing: the blend in place of its first configurations; a
            weight shift: its start taken off, it starts where the blend ends).
        tail: Configurations of the first path the blend replaced.
        head: Configurations of the second path the blend replaced.
        reason: Why the window is smaller than asked, or why there is none (``""``).
    """

    first: np.ndarray
    second: np.ndarray
    tail: int
    head: int
    reason: str = ""


def _chord(robot: Robot, xs: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xs, axis=0), axis=1))])


def _at(xs: np.ndarray, s_way: np.ndarray, s: float) -> np.ndarray:
    """The tangent displacement at chord length ``s`` (linear between configurations)."""
    return np.array([np.interp(s, s_way, xs[:, j]) for j in range(xs.shape[1])])


def blend_junction(
    robot: Robot,
    first,
    second,
    stance,
    valid,
    *,
    inside: str = "second",
    max_fraction: float = 0.4,
    max_length: float = 0.5,
) -> Blend:
    """Round the corner where path ``first`` ends and ``second`` starts, the blend in the single-support step.

    Args:
        robot: The robot.
        first: The first step's configurations ``(N_a, nq)``, without a hold.
        second: The next step's configurations ``(N_b, nq)``, ``second[0] == first[-1]``.
        stance: The stance of the step the blend goes into (its configurations are projected onto it).
        valid: That step's validity test: ``valid(q)`` true when ``q`` is a valid configuration of it
            (:class:`~natmo.world.validity.StepValidity`).
        inside: ``"second"``: the blend goes into the second step (a weight shift, then the swing: the
            shift's tail that the swing's stance holds is blended with the swing's start); ``"first"``:
            into the first (a swing, then the next weight shift: the shift's start that the swing's
            stance holds is blended with the swing's end, the foot landing while the body moves).
        max_fraction: The blend takes at most this fraction of either path's chord length.
        max_length: ... and at most this chord length of either [ambient units].

    Returns:
        The :class:`Blend` (``tail == 0``: no valid blend, the paths as they were).
    """
    if inside not in ("first", "second"):
        raise ValueError(f"inside must be 'first' or 'second', got {inside!r}")
    A, B = np.asarray(first, float), np.asarray(second, float)
    if len(A) < 3 or len(B) < 3:
        return Blend(A, B, 0, 0, "a path of fewer than 3 configurations")
    qj = B[0]
    xa = np.array([pin.difference(robot.model, qj, q) for q in A])
    xb = np.array([pin.difference(robot.model, qj, q) for q in B])
    sa, sb = _chord(robot, xa), _chord(robot, xb)
    held = _held(A, B, sa, sb, valid, inside, max_fraction, max_length)
    if held == 0:
        return Blend(A, B, 0, 0, "the swing's stance does not hold the weight shift's configurations at the junction")
    reason = ""
    while held > 0:
        if inside == "second":
            tail = held
            w_a = sa[-1] - sa[len(A) - 1 - tail]
            head = int(np.searchsorted(sb, min(w_a, min(max_fraction * sb[-1], max_length)), side="right") - 1)
            head = max(1, min(head, len(B) - 2))
        else:
            head = held
            k = int(np.searchsorted(sa, sa[-1] - min(sb[head], min(max_fraction * sa[-1], max_length)), side="left"))
            tail = max(1, min(len(A) - 1 - k, len(A) - 2))
        start = len(A) - 1 - tail
        blend, bad = _blended(robot, qj, (xa, sa, start), (xb, sb, head), stance, valid, tail + head)
        if not bad:
            if inside == "second":
                return Blend(A[: start + 1], np.vstack([A[start : start + 1], blend, B[head:]]), tail, head, reason)
            return Blend(np.vstack([A[: start + 1], blend, B[head : head + 1]]), B[head:], tail, head, reason)
        reason = bad
        held //= 2
    return Blend(A, B, 0, 0, reason)


def _held(A, B, sa, sb, valid, inside: str, max_fraction: float, max_length: float) -> int:
    """How many configurations of the double-support step, next to the junction, the blended step's stance
    holds (the weight shift's tail, or the next weight shift's start)."""
    held = 0
    if inside == "second":
        for k in range(len(A) - 2, 0, -1):
            if sa[-1] - sa[k] > min(max_fraction * sa[-1], max_length) or not valid(A[k]):
                break
            held = len(A) - 1 - k
    else:
        for k in range(1, len(B) - 1):
            if sb[k] > min(max_fraction * sb[-1], max_length) or not valid(B[k]):
                break
            held = k
    return held


def _blended(robot: Robot, qj, a, b, stance, valid, count: int) -> tuple[np.ndarray, str]:
    """The blend's interior configurations, projected and checked, and ``""``; or why one is not valid."""
    (xa, sa, start), (xb, sb, head) = a, b
    w_a, w_b = sa[-1] - sa[start], sb[head]
    n = int(min(BLEND_SAMPLES, max(4, count)))
    out = []
    for t in np.arange(1, n) / n:
        x = _at(xa, sa, sa[start] + w_a * (2 * t - t * t)) + _at(xb, sb, w_b * t * t)
        q = pin.integrate(robot.model, qj, x)
        try:
            q = project(robot, q, stance).q
        except NatmoError as exc:
            return np.zeros((0, len(qj))), f"a blended configuration does not project onto the stance ({exc})"
        if not valid(q):
            return np.zeros((0, len(qj))), "a blended configuration is not valid"
        out.append(q)
    return np.array(out), ""


def step_validity(robot: Robot, collision, plan, k: int, stance, surfaces) -> StepValidity:
    """Step ``k``'s validity test as the planner's: its swinging foot's clearance, its base's tilt, its
    balance on soles shrunk by :data:`SOLE_MARGIN` and bounds at :data:`LOAD_SAFETY` (measured: on the full
    soles a blend kept a configuration whose centre of mass the controller's CoP margin (then 1.5 cm) did not hold,
    and ``retime`` found the swing infeasible from its first instant)."""
    step = plan.steps[k]
    swing = None
    if step.change.kind == ChangeKind.ADD and isinstance(robot.contact_spec(step.change.name), FootSpec):
        frame = robot.contact_spec(step.change.name).frame
        swing = Swing(
            step.change.name, robot.frame_placement(step.path[0], frame).translation, step.change.pose.translation
        )
    return StepValidity(
        robot,
        collision,
        stance,
        surfaces=surfaces,
        swing=swing,
        max_tilt_deg=max_tilt_deg(surfaces),
        bound_scale=LOAD_SAFETY,
        sole_margin=SOLE_MARGIN,
    )
