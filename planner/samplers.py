"""Samplers of the step planner: the primitive prior, uniform sampling, and the nominal-path protocol.

A *nominal path* is what a motion primitive gives the planner: a joint path computed for some
reference placement of the contacts. Anything with these attributes is one (:class:`NominalPath`):

* ``path``: ``(K, nq)`` array of Pinocchio configurations;
* ``times``: ``(K,)`` time stamps [s];
* ``anchor_contact``: name of the contact (``"left_foot"``...) the path is anchored to;
* ``anchor_pose``: :class:`pinocchio.SE3` placement of that contact in the frame where the path
  was computed.

:func:`adapt_nominal_path` moves it to the actual step (base transformed by
``T = actual_anchor_pose * anchor_pose^-1``, every waypoint projected onto the actual stance):
this is how a primitive computed on an even ladder adapts to uneven rungs.
:func:`interpolated_nominal_path` makes a stand-in nominal path from the step's start and
transition configurations (joint-space interpolation, projected): the ``interpolated`` sampler's
input, and the fallback for steps that no primitive states.

Samplers draw *ambient* vectors (see :mod:`natmo.planner.constraint`); the planner projects them
onto the stance. :class:`PriorSampler` draws Gaussian samples around the points of the adapted
path with a spread that grows with the number of failed extensions (the Gaussian has full support
on the bounded space, so the planner stays probabilistically complete; growth makes it reach far
configurations sooner). :class:`UniformSampler` is the unbiased baseline.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.errors import ConfigError, ProjectionError
from natmo.robot.configuration import q_from_x, x_from_q
from natmo.robot.coordinates import CoM, CoordinateSet, FramePosition
from natmo.robot.ik import project
from natmo.world.prior import NominalPath
from natmo.world.types import SAMPLERS, Sampler

if TYPE_CHECKING:
    from natmo.planner.constraint import StanceSpace
    from natmo.robot.contacts import Stance
    from natmo.robot.model import Robot

__all__ = [
    "NominalPath",
    "InterpolatedNominalPath",
    "interpolated_nominal_path",
    "adapt_nominal_path",
    "Sampler",
    "StateSampler",
    "UniformSampler",
    "PriorSampler",
    "SAMPLERS",
]


@dataclass(frozen=True)
class InterpolatedNominalPath:
    """A stand-in nominal path: the step's start and transition configurations, interpolated.

    Not a primitive: it only says "go straight (in joint space) from start to transition". It
    implements :class:`NominalPath`.
    """

    path: np.ndarray
    times: np.ndarray
    anchor_contact: str
    anchor_pose: pin.SE3


def interpolated_nominal_path(
    robot: Robot,
    stance: Stance,
    q_start: np.ndarray,
    q_goal: np.ndarray,
    *,
    waypoints: int = 8,
    swing_frame: str | None = None,
    lift: float = 0.05,
) -> InterpolatedNominalPath:
    """A stand-in nominal path from the step's two ends (no primitive: straight between them).

    Joint-space interpolation from start to goal; each inner point is projected onto ``stance``
    (natmo's IK) with its CoM (xy) on the straight line between the two ends' CoMs (both
    balanced) and, if ``swing_frame`` is given, that frame on the straight line between its two
    end positions lifted by ``lift * sin(pi t)`` [m]. A point whose projection fails keeps its
    unprojected value (the planner projects again with OMPL, or drops it). Times: one second.
    Anchored to the stance's first contact at its actual pose (adapting it changes nothing).
    """

    xa, xb = x_from_q(q_start), x_from_q(q_goal)
    ca, cb = robot.com(q_start)[:2], robot.com(q_goal)[:2]
    items: list = [CoM("xy")]
    if swing_frame is not None:
        pa = robot.frame_placement(q_start, swing_frame).translation
        pb = robot.frame_placement(q_goal, swing_frame).translation
        items.append(FramePosition(swing_frame, "swing"))
    coords = CoordinateSet(robot, items)
    path = [np.asarray(q_start, dtype=float)]
    for t in np.linspace(0.0, 1.0, waypoints)[1:-1]:
        q = q_from_x((1 - t) * xa + t * xb)
        target = (1 - t) * ca + t * cb
        if swing_frame is not None:
            target = np.concatenate([target, (1 - t) * pa + t * pb + [0.0, 0.0, lift * np.sin(np.pi * t)]])
        try:
            q = project(robot, q, stance, coordinates=coords, targets=target, limit_margin=0.01).q
        except ProjectionError:
            pass
        path.append(q)
    path.append(np.asarray(q_goal, dtype=float))
    c = stance.contacts[0]
    return InterpolatedNominalPath(np.array(path), np.linspace(0.0, 1.0, len(path)), c.name, c.pose.copy())


def adapt_nominal_path(nominal: NominalPath, space: StanceSpace) -> np.ndarray:
    """Move a nominal path to the actual stance; the adapted waypoints as ambient vectors ``(K', n)``.

    The base of every waypoint is transformed by ``T = actual_anchor_pose * anchor_pose^-1``
    (actual pose of ``nominal.anchor_contact`` in ``space.stance``), then projected onto the
    stance with OMPL's projection. Waypoints whose projection fails are dropped.

    Raises:
        ConfigError: The object is not a nominal path, or its anchor contact is not in the stance.
    """
    if not isinstance(nominal, NominalPath):
        raise ConfigError(
            f"nominal path: {type(nominal).__name__} lacks path/times/anchor_contact/anchor_pose (see NominalPath)"
        )
    path = np.asarray(nominal.path, dtype=float)
    if path.ndim != 2 or path.shape[1] != space.robot.nq:
        raise ConfigError(f"nominal path: path must have shape (K, {space.robot.nq}), got {path.shape}")
    if nominal.anchor_contact not in space.stance:
        raise ConfigError(
            f"nominal path: anchor contact {nominal.anchor_contact!r} is not in the stance {list(space.stance.names)}"
        )
    transform = space.stance[nominal.anchor_contact].pose * nominal.anchor_pose.inverse()
    out = []
    for q in path:
        base = pin.SE3(pin.Quaternion(q[6], q[3], q[4], q[5]).normalized().toRotationMatrix(), q[:3])
        moved = transform * base
        q2 = np.concatenate([moved.translation, pin.Quaternion(moved.rotation).coeffs(), q[7:]])
        x = space.project(x_from_q(q2))
        if x is not None:
            out.append(x)
    return np.array(out).reshape(-1, space.robot.nv)


class StateSampler:
    """Draws ambient vectors for the step planner.

    Attributes:
        name: ``"uniform"`` or ``"primitive"``.
        drawn: Number of samples drawn.
        failures: Number of failures reported by the planner (extensions that did not progress).
    """

    name = ""

    def __init__(self):
        self.drawn = 0
        self.failures = 0

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """One ambient vector (not yet projected)."""
        self.drawn += 1
        return self._sample(rng)

    def _sample(self, rng: np.random.Generator) -> np.ndarray:
        raise NotImplementedError

    def failed(self) -> None:
        """Report a failed extension toward the last sample."""
        self.failures += 1


class UniformSampler(StateSampler):
    """Uniform in the ambient bounds: base box, rotation vector in ``[-pi, pi]^3``, joint limits.

    Args:
        low, high: Ambient bounds, shape ``(n,)``.
    """

    name = Sampler.UNIFORM.value

    def __init__(self, low: np.ndarray, high: np.ndarray):
        super().__init__()
        self.low, self.high = np.asarray(low, float), np.asarray(high, float)

    def _sample(self, rng):
        return rng.uniform(self.low, self.high)


class PriorSampler(StateSampler):
    """Gaussian samples around the points of an adapted nominal path, with a growing spread.

    A waypoint ``k`` is drawn uniformly, then ``x = path[k] + sigma * N(0, I)`` with
    ``sigma = sigma0 * (1 + failures / growth)``, clipped to the bounds. ``sigma0`` is
    ``base_sigma`` [m] for the base position, ``rot_sigma`` [rad] for its rotation vector and
    ``joint_sigma`` [rad] for the joints. With a ``focus`` range ``(i, j)`` (the part of the path
    that is not valid as it is, from the last valid waypoint before it to the first after it),
    ``k`` is drawn from ``i..j`` with probability ``focus_share``, else from the whole path.

    Args:
        waypoints: Adapted nominal path, ambient vectors ``(K, n)``.
        low, high: Ambient bounds.
        base_sigma, rot_sigma, joint_sigma: Initial spreads.
        growth: Failures after which the spread has doubled.
        focus: Waypoint range ``(i, j)``, inclusive, most samples are drawn around (None: all).
        focus_share: Fraction of the samples drawn around the focus range.

    Raises:
        ConfigError: No waypoint, a focus range outside the path, a share outside [0, 1].
    """

    name = Sampler.PRIMITIVE.value

    def __init__(
        self,
        waypoints: np.ndarray,
        low: np.ndarray,
        high: np.ndarray,
        *,
        base_sigma: float = 0.005,
        rot_sigma: float = 0.01,
        joint_sigma: float = 0.02,
        growth: float = 25.0,
        focus: tuple[int, int] | None = None,
        focus_share: float = 0.7,
    ):
        super().__init__()
        if len(waypoints) == 0:
            raise ConfigError("primitive prior: the adapted nominal path has no waypoint on this stance")
        self.waypoints = np.asarray(waypoints, float)
        self.low, self.high = np.asarray(low, float), np.asarray(high, float)
        n = self.waypoints.shape[1]
        self.sigma0 = np.concatenate([np.full(3, base_sigma), np.full(3, rot_sigma), np.full(n - 6, joint_sigma)])
        self.growth = growth
        if focus is not None and not (0 <= focus[0] <= focus[1] < len(self.waypoints)):
            raise ConfigError(f"primitive prior: focus {focus} is not a range of the {len(self.waypoints)} waypoints")
        if not 0.0 <= focus_share <= 1.0:
            raise ConfigError(f"primitive prior: focus_share must be in [0, 1], got {focus_share}")
        self.focus = focus
        self.focus_share = focus_share

    @property
    def sigma(self) -> np.ndarray:
        """The current spread per ambient coordinate."""
        return np.minimum(self.sigma0 * (1.0 + self.failures / self.growth), (self.high - self.low) / 2)

    def _sample(self, rng):
        if self.focus is not None and rng.random() < self.focus_share:
            k = int(rng.integers(self.focus[0], self.focus[1] + 1))
        else:
            k = int(rng.integers(len(self.waypoints)))
        x = self.waypoints[k] + self.sigma * rng.standard_normal(self.waypoints.shape[1])
        return np.clip(x, self.low, self.high)
