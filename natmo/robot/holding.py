"""The posture that costs least to hold (the paper's eq. 10 at one configuration).

The static torque of a configuration under a stance is the torque that holds it still, gravity
carried by the smallest admissible contact forces in the units loads are shared in
(:meth:`~natmo.robot.contacts.Contact.force_units`; :meth:`ContactDynamics.inverse_dynamics` at
zero velocity and acceleration) -- what a Plan's measures and the posture optimization
(:mod:`natmo.primitives.posture`) integrate. Table I ranks the CoM's height ``z_c`` first for it;
on a ladder the CoM's distance behind the feet matters as much (the hands pull what the soles do
not carry). :func:`lowest_torque_posture` searches both: it projects the configuration onto the
stance with its CoM brought to each point of a small grid of horizontal offsets from the feet and
heights, regularized toward a nominal posture, and keeps the lowest ``tau^T tau`` among the
candidates that the caller's test accepts (collisions, balance).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.errors import InfeasibleError, ProjectionError
from natmo.robot.coordinates import CoM, CoordinateSet, FrameOrientation, FramePosition
from natmo.robot.dynamics import ContactDynamics
from natmo.robot.ik import Posture, project

if TYPE_CHECKING:
    from natmo.robot.contacts import Stance
    from natmo.robot.model import Robot

__all__ = [
    "static_torque_sq",
    "contact_error",
    "in_stance",
    "lowest_torque_posture",
    "kept_body",
    "COM_BACK",
    "COM_RISE",
]

#: CoM targets of the search: horizontal offsets from the feet's centre along x [m] (negative:
#: behind them, toward the robot's back) and heights relative to the configuration's own CoM [m].
COM_BACK: tuple[float, ...] = (0.03, 0.0, -0.03, -0.06, -0.10)
COM_RISE: tuple[float, ...] = (-0.03, 0.0, 0.04, 0.08, 0.12)

FEET = ("left_foot", "right_foot")


def static_torque_sq(robot: Robot, q, stance: Stance, dynamics: ContactDynamics | None = None) -> float:
    """``tau^T tau`` [N^2 m^2] of holding ``q`` still under ``stance`` (inf: no admissible contact force)."""
    dyn = dynamics or ContactDynamics(robot, stance)
    z = np.zeros(robot.nv)
    try:
        tau = dyn.inverse_dynamics(q, z, z).tau
    except InfeasibleError:
        return float("inf")
    return float(tau @ tau)


def contact_error(robot: Robot, q, stance: Stance) -> float:
    """The largest error [m, rad] of ``q``'s contact frames from ``stance``'s placements (its SE(3)
    errors' largest component; kinematics in the robot's work configuration)."""
    return float(np.max(np.abs(stance.error(robot.work_configuration(q)))))


def in_stance(robot: Robot, q, stance: Stance, tol: float = 1e-6) -> bool:
    """Whether ``q`` meets every contact of ``stance`` within ``tol`` [m, rad]."""
    return contact_error(robot, q, stance) < tol


def lowest_torque_posture(
    robot: Robot,
    q,
    stance: Stance,
    *,
    accept: Callable[[np.ndarray], bool],
    torque_stance: Stance | None = None,
    posture: Posture | None = None,
    com_back: Sequence[float] = COM_BACK,
    com_rise: Sequence[float] = COM_RISE,
    from_feet: bool = True,
    pitches: Sequence[float] = (0.0,),
    max_iter: int = 150,
) -> tuple[np.ndarray | None, float]:
    """The candidate with the lowest static ``tau^T tau`` among ``q`` and its projections onto
    ``stance`` with the CoM at ``(feet_x + back, feet_y, com_z(q) + rise)`` for every pair of the grid
    (and every base pitch of ``pitches``).

    Args:
        robot: The robot.
        q: The configuration to start from (it is a candidate too, when it lies in the stance).
        stance: The stance every candidate satisfies (its feet give the grid's origin; without a
            foot, the stance's contacts' centre).
        accept: The test a candidate must pass (the caller's collisions and balance).
        torque_stance: The stance whose static torque is compared (default ``stance``: e.g. the
            stance without the limb about to move, where the posture is held).
        posture: Regularization of the projections (default half sitting, base level).
        com_back, com_rise: The grid (see :data:`COM_BACK`, :data:`COM_RISE`).
        from_feet: ``com_back`` is measured from the feet's centre; False: from ``q``'s own CoM.
        pitches: Base pitches [rad] of the projections' reference orientation, each grid point
            tried with each: 0 keeps ``posture``'s own, another the rotation about world y from
            level, yaw 0 (positive leans forward, toward +x).
        max_iter: Iteration limit of each projection.

    Returns:
        ``(q_best, tau_sq)``; ``(None, inf)`` when no candidate is accepted.
    """
    q = np.asarray(q, dtype=float)
    posture = posture or Posture(robot.posture("half_sitting")[7:])
    hold = torque_stance or stance
    dyn = ContactDynamics(robot, hold)
    feet = [stance[f].pose.translation for f in FEET if f in stance] or [c.pose.translation for c in stance.contacts]
    com0 = robot.com(q)
    origin = np.mean(feet, axis=0) if from_feet else com0
    z0 = com0[2]
    com = CoordinateSet(robot, [CoM()])
    candidates = [q] if in_stance(robot, q, stance) else []
    leaned = [posture if p == 0.0 else replace(posture, rotation=pin.utils.rotate("y", p)) for p in pitches]
    for back in com_back:
        for rise in com_rise:
            target = np.array([origin[0] + back, origin[1], z0 + rise])
            for ref in leaned:
                try:
                    candidates.append(
                        project(robot, q, stance, coordinates=com, targets=target, max_iter=max_iter, posture=ref).q
                    )
                except ProjectionError:
                    continue
    costs = [static_torque_sq(robot, qc, hold, dyn) for qc in candidates]
    for k in np.argsort(costs, kind="stable"):  # the cheapest accepted one (accept is the costly test)
        if np.isfinite(costs[k]) and accept(candidates[k]):
            return candidates[k], costs[k]
    return None, float("inf")


def kept_body(robot: Robot, q, stance: Stance, *, max_iter: int = 150, limit_margin: float = 0.0) -> np.ndarray:
    """``q`` projected onto ``stance`` with the base's position and orientation held where ``q`` has
    them and the joints regularized toward ``q``'s: only the limbs the stance moves change (a hand
    set on a new rung moves its arm, not the body).

    Raises:
        ProjectionError: The stance is out of reach from where the body is.
    """
    q = np.asarray(q, dtype=float)
    base = CoordinateSet(robot, [FramePosition(robot.base_frame, "base"), FrameOrientation(robot.base_frame, "base")])
    return project(
        robot, q, stance, coordinates=base, targets=base.value(q), max_iter=max_iter, limit_margin=limit_margin,
        posture=Posture(q[7:]),
    ).q  # fmt: skip
