"""World placements as the 7 numbers natmo's files hold: ``x y z qx qy qz qw``.

This is Pinocchio's XYZQUAT layout (:func:`pinocchio.SE3ToXYZQUAT`, :func:`pinocchio.XYZQUATToSE3`);
Plan and primitive-library files store placements this way. Reading normalizes the quaternion,
so a file written with fewer digits still gives a rotation.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["placement_to_list", "placement_from_list"]


def placement_to_list(m: pin.SE3) -> list[float]:
    """``[x, y, z, qx, qy, qz, qw]`` of a placement."""
    return pin.SE3ToXYZQUAT(m).tolist()


def placement_from_list(v) -> pin.SE3:
    """The placement of ``[x, y, z, qx, qy, qz, qw]`` (the quaternion need not be unit).

    Raises:
        ValueError: Not 7 finite numbers, or a zero quaternion.
    """
    v = np.array(v, dtype=float)
    if v.shape != (7,) or not np.all(np.isfinite(v)):
        raise ValueError(f"a placement is 7 finite numbers (x y z qx qy qz qw), got {v.tolist()}")
    norm = np.linalg.norm(v[3:])
    if norm < 1e-9:
        raise ValueError(f"a placement's quaternion (qx qy qz qw) is zero: {v.tolist()}")
    v[3:] /= norm
    return pin.XYZQUATToSE3(v)
