"""How far apart two robot frames can ever be: the length of the kinematic chain between them.

Along the kinematic tree from one frame to another, each link holds the next joint's origin at a
fixed distance from its own, and a revolute joint turns about its origin: however the joints move,
the frames are at most the sum of those distances apart (the triangle inequality). This bound is
never below the true reach, so a target beyond it is out of reach for certain; the planner uses it
to refuse a terrain whose rungs no limb can reach before it searches.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from natmo.robot.model import Robot

__all__ = ["chain_length"]


def chain_length(robot: Robot, frame_a: str, frame_b: str) -> float:
    """Upper bound on the distance between two frames over every configuration [m].

    The sum of the link lengths (joint origin to joint origin, and each frame's offset from its
    joint) along the tree path between them. ``inf`` when a joint on that path is not revolute
    (a prismatic joint has no fixed length).

    Raises:
        FrameError: Unknown frame name.
    """
    model = robot.model
    fa, fb = model.frames[robot.frame_id(frame_a)], model.frames[robot.frame_id(frame_b)]
    up_a, up_b = list(model.supports[fa.parentJoint]), list(model.supports[fb.parentJoint])
    common = 0
    for x, y in zip(up_a, up_b, strict=False):
        if x != y:
            break
        common += 1
    total = float(np.linalg.norm(fa.placement.translation) + np.linalg.norm(fb.placement.translation))
    for j in up_a[common:] + up_b[common:]:  # the joints below the common ancestor, on either side
        if "R" not in model.joints[j].shortname().removeprefix("JointModel"):
            return math.inf
        total += float(np.linalg.norm(model.jointPlacements[j].translation))
    return total
