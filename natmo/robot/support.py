"""Whether a stance can hold the robot at all: its static support region, before any configuration.

Under gravity alone a stance holds a body of mass ``m`` with its centre of mass at ``c`` when some
admissible contact force (friction pyramids at the sole corners, grasp wrench bounds) balances
the weight: ``sum_i X_i G_i f_i = [0, 0, m g, m g c_y, -m g c_x, 0]`` (world wrenches about the
origin). The equation is linear in ``c``'s horizontal position and does not involve its height, so
the set of such ``c`` -- the *support region* (Bretl and Lall, 2008) -- is convex.

:func:`support_margin` asks for more than a point: every centre of mass within ``radius`` of a
common centre (the four points ``c +- radius`` along x and y, each with forces of its own) must be
held, with every friction row ``radius`` of slack in units of the weight and every grasp bound a
fraction of it -- the largest such slack is the margin. Two soles on one rung (two line contacts
on one line) hold a centre of mass only on that line: no 5 cm disc fits, the stance is refused
before the planner tries to balance a configuration on it. The contact planner filters its
candidate stances with it (a robot-free LP, ~2 ms with HiGHS).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from natmo.robot.contacts import FootContact, HandGrasp, Stance

__all__ = ["support_margin", "SUPPORT_RADIUS"]

#: How far the centre of mass must be able to move about its best place [m].
SUPPORT_RADIUS = 0.05
_G = 9.81


def support_margin(stance: Stance, mass: float, *, radius: float = SUPPORT_RADIUS, bound_scale: float = 1.0) -> float:
    """The stance's static support margin for a centre of mass free to move ``radius`` [m].

    Args:
        stance: The contacts (soles: corner forces in friction pyramids; grasps: wrench boxes).
        mass: The robot's mass [kg].
        radius: The centre of mass is held anywhere within this of a common centre (at 4 points).
        bound_scale: Grasp bounds as a fraction of the hand's (the planner's ``load_safety``).

    Returns:
        The largest uniform slack of every force row (soles' rows in units of the weight, grasp
        bounds as fractions) with which all four centres of mass are held; ``-inf`` when none is.
    """
    weight = mass * _G
    blocks = []  # per contact: world wrench map, inequality rows (C f >= lo, <= hi), row scales
    for c in stance.contacts:
        xm = c.pose.toDualActionMatrix()  # a force at the contact frame -> the world origin
        g = xm @ c.wrench_map()
        rows, lo, hi = c.force_rows()
        if isinstance(c, FootContact):
            scale = np.full(len(lo), weight)
        elif isinstance(c, HandGrasp):
            lo, hi = bound_scale * lo, bound_scale * hi
            scale = hi - 0.0
        else:  # pragma: no cover - the two contact kinds there are
            raise TypeError(f"unknown contact kind {type(c).__name__}")
        blocks.append((g, rows, lo, hi, scale))
    n = sum(b[0].shape[1] for b in blocks)
    offsets = ((radius, 0.0), (-radius, 0.0), (0.0, radius), (0.0, -radius))
    k = len(offsets)
    nv = k * n + 3  # forces per centre of mass, then c_x, c_y and the margin s
    a_eq, b_eq, a_ub, b_ub = [], [], [], []
    for j, (dx, dy) in enumerate(offsets):
        eq = np.zeros((6, nv))
        col = j * n
        for g, rows, lo, hi, scale in blocks:
            m = g.shape[1]
            eq[:, col : col + m] = g
            for r, lo_r, hi_r, sc in zip(rows, lo, hi, scale, strict=True):
                if np.isfinite(lo_r):  # rows . f - s sc >= lo  ->  -rows . f + s sc <= -lo
                    row = np.zeros(nv)
                    row[col : col + m] = -r
                    row[-1] = sc
                    a_ub.append(row)
                    b_ub.append(-lo_r)
                if np.isfinite(hi_r):
                    row = np.zeros(nv)
                    row[col : col + m] = r
                    row[-1] = sc
                    a_ub.append(row)
                    b_ub.append(hi_r)
            col += m
        rhs = np.array([0.0, 0.0, weight, weight * dy, -weight * dx, 0.0])
        eq[3, -3 + 1] = -weight  # moment x: m g (c_y + dy)
        eq[4, -3] = weight  # moment y: -m g (c_x + dx)
        a_eq.append(eq)
        b_eq.append(rhs)
    center = np.mean([c.pose.translation[:2] for c in stance.contacts], axis=0)
    bounds = [(None, None)] * (k * n) + [(center[0] - 3, center[0] + 3), (center[1] - 3, center[1] + 3), (None, 1.0)]
    cost = np.zeros(nv)
    cost[-1] = -1.0
    res = linprog(cost, A_ub=np.array(a_ub), b_ub=np.array(b_ub), A_eq=np.vstack(a_eq), b_eq=np.concatenate(b_eq),
                  bounds=bounds, method="highs")  # fmt: skip
    return float(res.x[-1]) if res.status == 0 else -np.inf
