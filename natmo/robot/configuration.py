"""Configurations as the planner's ambient vectors.

OMPL plans in R^n with ``x = (p, r, theta)``: base position ``p`` [m] (world frame), base
orientation as a rotation vector ``r`` [rad] (``R = exp(r)``) and the joint angles ``theta``
[rad]; Pinocchio's configuration holds the orientation as a quaternion ``(x, y, z, w)``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["x_from_q", "q_from_x", "tangent_map"]


def x_from_q(q: np.ndarray) -> np.ndarray:
    """Ambient vector ``(p, r, theta)`` of a Pinocchio configuration."""
    q = np.asarray(q, dtype=float)
    quat = pin.Quaternion(q[6], q[3], q[4], q[5]).normalized()
    return np.concatenate([q[:3], pin.log3(quat.toRotationMatrix()), q[7:]])


def q_from_x(x: np.ndarray) -> np.ndarray:
    """Pinocchio configuration (quaternion ``xyzw``) of an ambient vector."""
    x = np.asarray(x, dtype=float)
    quat = pin.Quaternion(pin.exp3(x[3:6]))
    return np.concatenate([x[:3], quat.coeffs(), x[6:]])


def tangent_map(x: np.ndarray) -> np.ndarray:
    """``dv/dx``: Pinocchio tangent per ambient coordinate, shape ``(n, n)`` (``nv == n``)."""
    n = len(x)
    d = np.eye(n)
    d[:3, :3] = pin.exp3(x[3:6]).T
    d[3:6, 3:6] = pin.Jexp3(x[3:6])
    return d
