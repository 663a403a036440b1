"""Consecutive paths timed as one (:func:`time_optimal_joined`): one TOPP-RA profile over them, each
point on the polygons of the stance it is in, passing a smooth junction at the speed the limits allow
and stopping at a corner (:mod:`natmo.world.pace`'s law over the joined path).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.errors import ConfigError
from natmo.world.pace import PaceLimits, PathTiming, binding_shares, check_comfort, raising_cap, time_profile

if TYPE_CHECKING:
    from natmo.robot.model import Robot

__all__ = ["MAX_TURN", "JoinedTiming", "time_optimal_joined", "junction_turn"]

#: The sharpest junction of two paths :func:`time_optimal_joined` passes without stopping [deg] (measured on
#: the ``flat`` suite's Plans: a weight shift and its swing meet at 76-130 deg as planned, at 1-2.5 deg once
#: blended by :mod:`natmo.world.pace_blend`. The planner's paths turn more between their own configurations,
#: which the spline rounds without stopping: median 0.2 deg, 90th percentile 14-19 deg, up to 96-110 deg on
#: seeds 0 and 3; those corners give the swings' largest reference accelerations, 50-95 rad/s²).
MAX_TURN = 10.0


@dataclass(frozen=True)
class JoinedTiming:
    """The time-optimal timing of consecutive paths traversed as one, without stopping between them.

    Attributes:
        parts: One :class:`PathTiming` per path (its stamps from 0; ``optimal_duration`` and
            ``binding`` over its own part of the profile).
        speeds: The path speed at each junction [ambient units/s, at ``comfort``]: 0 where the
            joined profile comes to rest there (a corner, a limit that allows no speed).
        junctions: What binds at each junction (the limit of the profile's intervals beside it), as text.
        note: What else the timing needed (``"acceleration cap raised to 40"``), or ``""``.
    """

    parts: tuple[PathTiming, ...]
    speeds: tuple[float, ...]
    junctions: tuple[str, ...]
    note: str = ""


def time_optimal_joined(
    robot: Robot,
    paths,
    stances,
    *,
    comfort: float = 1.0,
    limits: PaceLimits | None = None,
    times=None,
    where: str = "paths",
    max_turn: float = MAX_TURN,
) -> JoinedTiming:
    """The time-optimal stamps of consecutive paths, each on its own stance, traversed as one path from
    rest to rest (see the module docstring): where the limits allow it the profile passes a junction at
    a nonzero path speed.

    Each path's last configuration must be the next one's first. Paths whose junction turns by at most
    ``max_turn`` are one spline over chord length through all their configurations (C2 at the
    junction); at a sharper junction the profile stops. Its points are timed with the polygons of the stance
    they are in: a path's points before the junction with its stance, the junction and after with
    the next path's (at a weight shift's end, the foot that lifts next carries no force at the
    junction).

    Args:
        robot: The robot.
        paths: The paths, configurations ``(N_k, nq)`` each (without holds).
        stances: Their stances, one per path.
        comfort: Fraction of the time-optimal speed in (0, 1].
        limits: The limits (default :class:`PaceLimits`).
        times: Optionally the paths' current stamps (to name an instant in an error).
        where: What the paths are, for errors.
        max_turn: A junction whose two directions differ by more than this [deg] is a corner: the
            paths are timed apart there, the profile at rest (a speed through a corner needs an
            infinite acceleration; :mod:`natmo.world.pace_blend` rounds one first).

    Raises:
        ConfigError: A comfort outside (0, 1], malformed paths, paths that do not meet.
        InfeasibleError: No timing makes the joined path feasible (as :func:`time_optimal`).
    """
    comfort = check_comfort(comfort)
    limits = limits if limits is not None else PaceLimits()
    paths = [np.asarray(p, float) for p in paths]
    if len(paths) < 1 or len(stances) != len(paths):
        raise ConfigError(f"{where}: {len(paths)} paths and {len(stances)} stances")
    for k, p in enumerate(paths):
        if p.ndim != 2 or p.shape[1] != robot.nq or len(p) < 1 or not np.all(np.isfinite(p)):
            raise ConfigError(f"{where}: path {k} must be a finite (N, {robot.nq}) array, got shape {p.shape}")
        if k and float(np.max(np.abs(pin.difference(robot.model, paths[k - 1][-1], p[0])))) > 1e-6:
            raise ConfigError(f"{where}: path {k} does not start where path {k - 1} ends")
    turns = [junction_turn(robot, paths[k], paths[k + 1]) for k in range(len(paths) - 1)]
    cut = [0] + [k + 1 for k, turn in enumerate(turns) if turn > max_turn] + [len(paths)]
    parts, speeds, junctions, notes = [], [], [], []
    for lo, hi in zip(cut[:-1], cut[1:], strict=True):  # the paths between corners: one profile each
        group = _joined(robot, paths[lo:hi], stances[lo:hi], comfort, limits, times[lo:hi] if times else None, where)
        parts += group.parts
        speeds += group.speeds
        junctions += group.junctions
        notes += [group.note] if group.note else []
        if hi < len(paths):
            speeds.append(0.0)
            junctions.append(f"a corner of {turns[hi - 1]:.0f} deg (at rest)")
    return JoinedTiming(tuple(parts), tuple(speeds), tuple(junctions), "; ".join(dict.fromkeys(notes)))


def junction_turn(robot: Robot, a: np.ndarray, b: np.ndarray) -> float:
    """The angle [deg] between path ``a``'s last direction and ``b``'s first (0: a path of one configuration)."""
    if len(a) < 2 or len(b) < 2:
        return 0.0
    ta, tb = pin.difference(robot.model, a[-2], a[-1]), pin.difference(robot.model, b[0], b[1])
    na, nb = float(np.linalg.norm(ta)), float(np.linalg.norm(tb))
    if na < 1e-12 or nb < 1e-12:
        return 0.0
    return math.degrees(math.acos(float(np.clip(ta @ tb / (na * nb), -1.0, 1.0))))


def _joined(robot: Robot, paths, stances, comfort: float, limits: PaceLimits, times, where: str) -> JoinedTiming:
    """:func:`time_optimal_joined` of paths whose junctions are smooth: one profile over all of them."""
    joined = np.vstack([paths[0]] + [p[1:] for p in paths[1:]])
    ends = np.cumsum([0] + [len(p) - 1 for p in paths])  # configuration index of each path's start/end
    owner = np.concatenate([np.full(len(paths[0]) - 1, 0)] + [np.full(len(p) - 1, k) for k, p in enumerate(paths) if k])
    owner = np.append(owner, len(paths) - 1)  # config i -> the path whose stance holds from it to the next
    stance_of = lambda i: stances[int(owner[i])]  # noqa: E731
    cur = None
    if times is not None:
        cur = np.concatenate([np.asarray(times[0], float)] + [np.asarray(t, float)[1:] for t in times[1:]])
        cur = cur if len(cur) == len(joined) else None
    # as time_optimal: the acceleration cap raised where the path needs more
    prof, note = raising_cap(limits, lambda lim: time_profile(robot, joined, stance_of, lim, cur, where))
    if prof is None:
        parts = tuple(PathTiming(np.arange(len(p)) * 1e-3 / comfort, 0.0, comfort, (), note) for p in paths)
        return JoinedTiming(parts, (0.0,) * (len(paths) - 1), ("",) * (len(paths) - 1), note)
    g = prof.g
    at = [int(np.argmin(np.abs(g.grid - g.s_way[e]))) for e in ends]  # grid index of each path's start/end
    parts, speeds, junctions = [], [], []
    for k in range(len(paths)):
        a, b = at[k], at[k + 1]
        t = prof.t_way[ends[k] : ends[k + 1] + 1] - prof.t_way[ends[k]]
        d = prof.dt[a:b]
        parts.append(PathTiming(t / comfort, float(np.sum(d)), comfort, binding_shares(prof.labels[a:b], d), note))
        if k + 1 < len(paths):
            speed = float(prof.sd[b]) * comfort
            speeds.append(speed if speed > 1e-6 else 0.0)
            beside = [lab for lab in prof.labels[max(b - 1, 0) : b + 1] if lab is not None]
            junctions.append(beside[0] if beside else "")
    return JoinedTiming(tuple(parts), tuple(speeds), tuple(junctions), note)
