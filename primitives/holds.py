"""The ends of a climbing move that cost least to hold (:class:`~natmo.primitives.climbing.ClimbingParams`
``hold_torque``): the paper's eq. 10 at the move's first and last configurations.

A move is held on its three holding limbs while the fourth moves, so its ends are chosen for the
static torque under that stance (:func:`~natmo.robot.holding.lowest_torque_posture`), collision-free
and balanced there with :data:`HOLD_MARGIN` within :data:`HOLD_BOUND_SCALE` of the bounds; a hand's
move ends with the body where it started (:func:`kept_hold`), so it starts where that body lets the
hand reach its next rung (:data:`REACH_MARGIN`).
"""

from __future__ import annotations

import numpy as np

from natmo.errors import ProjectionError
from natmo.robot import Equilibrium, Robot, Stance
from natmo.robot.holding import kept_body, lowest_torque_posture

__all__ = ["HOLD_MARGIN", "HOLD_BOUND_SCALE", "REACH_MARGIN", "HOLD_PITCHES", "kept_hold", "cheapest_hold"]

# The move's ends are held on the three holding limbs with this margin, within this fraction of the
# grasp bounds and torque limits (the planner's climb_transition_margin and load_safety).
HOLD_MARGIN = 0.05
HOLD_BOUND_SCALE = 0.8
#: A hand's move starts where the hand reaches its next rung with the body kept and every joint this
#: far inside its limits [rad] (a body pressed against the ladder folds the reaching elbow to its stop).
REACH_MARGIN = 0.1
#: A foot's move is held with the body leaning toward the ladder by one of these base pitches [rad]
#: where that costs least (the reference orientation of the hold's projections; 0: level). Measured
#: before these pitches: the stand-in's cheaper foot moves lean 0.14-0.19 rad, their support knee holding
#: 17-34 N m against the prior's 44-77 with the body level; with these pitches the prior's Plans on
#: the 20 shipped ladders hold a median of 8 % less (planned); offered to the hand moves' holds too,
#: two weight shifts found no admissible via point.
HOLD_PITCHES = (0.0, 0.1, 0.2, 0.3)


def kept_hold(robot: Robot, q0: np.ndarray, stance: Stance, moving: Stance, free) -> np.ndarray | None:
    """A hand's move ends with the body where it started (:func:`~natmo.robot.holding.kept_body`:
    only the moving arm changes), when collision-free and balanced as in :func:`cheapest_hold`; else None."""
    try:
        q1 = kept_body(robot, q0, stance)
    except ProjectionError:
        return None
    ok = free(q1) and Equilibrium(robot, moving, bound_scale=HOLD_BOUND_SCALE).check(q1).margin >= HOLD_MARGIN
    return q1 if ok else None


def cheapest_hold(
    robot: Robot, q: np.ndarray, stance: Stance, moving: Stance, free, foot: bool, *, reach: Stance | None = None
) -> np.ndarray:
    """The end configuration that costs least to hold during the move (eq. 10 at the move's ends,
    :func:`~natmo.robot.holding.lowest_torque_posture`): in ``stance``, static torque under the
    stance of the three holding limbs ``moving``, collision-free and balanced there with margin
    :data:`HOLD_MARGIN` within :data:`HOLD_BOUND_SCALE` of the bounds; ``q`` where none is. A foot's
    move keeps the CoM where ``q`` has it along x, only its height is searched (the swinging leg
    needs the room; with offsets ahead of it too, none was ever the cheapest accepted one), with the
    body leaning toward the ladder by each of :data:`HOLD_PITCHES`. With
    ``reach`` (the move's end stance), a hand's move must also start where the body lets the hand
    reach it as :func:`kept_hold` does, every joint :data:`REACH_MARGIN` inside its limits."""
    eq = Equilibrium(robot, moving, bound_scale=HOLD_BOUND_SCALE)
    grid = {"com_back": (0.0,), "from_feet": False, "pitches": HOLD_PITCHES} if foot else {}

    def accept(c) -> bool:
        if not (free(c) and eq.check(c).margin >= HOLD_MARGIN):
            return False
        if reach is not None and not foot:
            try:
                kept_body(robot, c, reach, limit_margin=REACH_MARGIN)
            except ProjectionError:
                return False
        return True

    best, _ = lowest_torque_posture(robot, q, stance, torque_stance=moving, accept=accept, **grid)
    return q if best is None else best
