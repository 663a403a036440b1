"""Static equilibrium of a configuration under a stance, with a margin.

A configuration q is in static equilibrium under a stance when some contact force inside the
friction pyramids and grasp bounds holds it still (``g(q) = [0; tau] + J_c^T G f``) with every
joint torque within its limit. :class:`Equilibrium` answers with a *margin*: the largest ``s``
such that every admissible-force row and every torque limit holds with slack ``s``, each row
measured in its own scale (friction rows in units of the robot's weight, grasp bounds and torque
limits as fractions of the bound). ``margin >= 0`` means in equilibrium; the more negative, the
farther from it. It is the LP ``max s`` (solved as a QP with a small regularization).

**What binds** is read from the LP's multipliers, not from the smallest slack (at a max-min
optimum many rows tie, and which one is smallest is floating-point noise). ``s`` enters every
inequality row with a unit coefficient, so the multipliers' magnitudes sum to 1 at the optimum:
each is that row's share of the margin, ``d margin / d (slack of that row)``. Summed per *group*
they say how much relaxing that group alone would raise the margin
(:attr:`EquilibriumResult.limits`):

* ``friction`` of a foot: its corners' pyramid rows, which hold both its friction and its centre
  of pressure (a corner that would have to pull binds both sides of its pyramid). The multipliers
  cannot tell the two apart (measured: splitting each pyramid's weight into a one-sided part and
  a both-sided part named 94 % "sole edge" on the slippery ladder's failing weight shifts, where a
  1.5x larger sole gains nothing and friction 0.8 gains 0.07-0.15), so
  :attr:`EquilibriumResult.cause` tests it physically (:meth:`Equilibrium.foot_gains`) and says
  ``sole edge`` where a larger sole helps more than more friction;
* ``grasp bound`` of a hand (its six axes);
* ``torque limit`` of a joint.

:meth:`Equilibrium.relaxed_margin` re-solves with one group relaxed: the check of the
multipliers, and the diagnosis where a solver gives none (qpsolvers back ends).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.errors import ConfigError, InfeasibleError
from natmo.robot.contacts import FootContact, HandGrasp, Stance
from natmo.robot.qp import StructuredQP

if TYPE_CHECKING:
    from natmo.robot.model import Robot

__all__ = [
    "Equilibrium",
    "EquilibriumResult",
    "Limit",
    "KINDS",
    "FRICTION",
    "SOLE_EDGE",
    "GRASP_BOUND",
    "TORQUE_LIMIT",
]

_REG = 1e-5
FRICTION, SOLE_EDGE, GRASP_BOUND, TORQUE_LIMIT = "friction", "sole edge", "grasp bound", "torque limit"
#: The kinds of constraint group, in the order ties between kinds are broken.
KINDS = (FRICTION, SOLE_EDGE, GRASP_BOUND, TORQUE_LIMIT)


@dataclass(frozen=True)
class Limit:
    """A group of the equilibrium constraints and its share of the margin.

    Attributes:
        kind: ``"friction"``, ``"sole edge"``, ``"grasp bound"`` or ``"torque limit"``.
        where: The contact (``"left_foot"``) or joint (``"RLEG_JOINT3"``); for
            :attr:`EquilibriumResult.cause`, the names that share the kind's weight, comma-separated.
        share: Its share of the margin's multipliers (0..1; the shares of a result sum to 1): how
            much a uniform relaxation of the group by ``d`` raises the margin, per ``d``.
    """

    kind: str
    where: str
    share: float

    def __str__(self) -> str:
        return f"{self.kind} {self.where}"


@dataclass(frozen=True)
class EquilibriumResult:
    """Outcome of an equilibrium test.

    Attributes:
        feasible: ``margin >= 0``.
        margin: Largest uniform slack of the force and torque constraints (see the module doc).
        forces: Contact force variables at the max-margin solution [N].
        tau: Joint torques at that solution [N m].
        q: The configuration tested.
        duals: The LP's multipliers (None where the solver gives none).
    """

    feasible: bool
    margin: float
    forces: np.ndarray
    tau: np.ndarray
    test: Equilibrium = field(repr=False, compare=False)
    q: np.ndarray | None = field(default=None, repr=False, compare=False)
    duals: np.ndarray | None = field(default=None, repr=False, compare=False)

    def __bool__(self) -> bool:
        return self.feasible

    @cached_property
    def shares(self) -> np.ndarray:
        """Each constraint group's share of the margin (``test.groups`` order; summing to 1)."""
        return self.test._shares(self)

    @cached_property
    def limits(self) -> tuple[Limit, ...]:
        """Every constraint group with a share of the margin, largest first (computed on first use)."""
        return self.test._as_limits(self.shares)

    @cached_property
    def binding(self) -> Limit:
        """What binds by the multipliers alone (cheap): :attr:`cause` without its sole-edge test."""
        return self.test._binding(self.shares)

    @cached_property
    def cause(self) -> Limit:
        """The kind of constraint that binds, with the contacts or joints that carry it.

        The kind whose groups hold the largest share (ties within 1e-6 broken in :data:`KINDS`'
        order); ``where`` lists its groups holding at least half of the kind's largest group
        share (sorted by name), so that two feet bound alike are both named whatever the noise.
        A foot's pyramid rows hold both its friction and its centre of pressure; when they bind,
        the feet named are tested physically (:meth:`Equilibrium.foot_gains`): ``"sole edge"``
        when a 1.5x larger sole raises the margin more than a 4x larger friction coefficient.
        """
        cause = self.binding
        if cause.kind == FRICTION and self.q is not None:
            friction, sole = self.test.foot_gains(self.q, cause.where.split(", "), self.margin)
            if sole > friction:
                return Limit(SOLE_EDGE, cause.where, cause.share)
        return cause

    @property
    def limiting(self) -> str:
        """What binds, as text (``"friction left_foot, right_foot"``, ``"torque limit RLEG_JOINT3"``)."""
        return str(self.cause)


class Equilibrium:
    """Static-equilibrium test for one stance (structure built once, numbers updated per call).

    Args:
        robot: The robot.
        stance: The stance.
        solver: ``"daqp"`` (default: exact active set, ~2x faster here than OSQP on this LP-like
            problem, whose tightest rows OSQP only meets to its tolerance), ``"osqp"`` or another
            qpsolvers name.
        torque_limits: Include joint torque limits (default True).
        bound_scale: The grasp wrench bounds and joint torque limits are this fraction (0, 1] of the
            robot's (a load safety: the planner keeps what physics adds to a static posture within
            reach, as the controller keeps its grasps within ``WBCSettings.grasp_safety``).
    """

    def __init__(
        self,
        robot: Robot,
        stance: Stance,
        *,
        solver: str = "daqp",
        torque_limits: bool = True,
        bound_scale: float = 1.0,
    ):
        if not 0.0 < bound_scale <= 1.0:
            raise ConfigError(f"Equilibrium: bound_scale must be in (0, 1], got {bound_scale!r}")
        self.robot = robot
        self.stance = stance
        self.torque_limits = torque_limits
        self.bound_scale = float(bound_scale)
        self.weight = robot.mass * 9.81
        self._g = stance.wrench_map()
        c, lo, hi = stance.force_rows()
        bounded = np.isfinite(lo) & np.isfinite(hi)  # the grasp bounds (friction rows are one-sided)
        lo, hi = np.where(bounded, lo * bound_scale, lo), np.where(bounded, hi * bound_scale, hi)
        self._limit = robot.torque_limit * bound_scale
        self._row_scale = np.where(np.isfinite(lo) & np.isfinite(hi), (hi - lo) / 2.0, self.weight)
        # Each admissible-force row l <= c f <= u gives "(u - c f)/scale >= s" and/or
        # "(c f - l)/scale >= s"; with x = f / weight and y = (x, s) these are rows  A y >= lower.
        coefs, lower, lp_row = [], [], []
        w = self.weight
        for r, (ci, li, ui, si) in enumerate(zip(c, lo, hi, self._row_scale, strict=True)):
            if np.isfinite(ui):
                coefs.append(np.append(-ci * w / si, -1.0))
                lower.append(-ui / si)
                lp_row.append(r)
            if np.isfinite(li):
                coefs.append(np.append(ci * w / si, -1.0))
                lower.append(li / si)
                lp_row.append(r)
        n = stance.n_force
        # Only joints on a chain from the base to a contact feel the contact forces; the others'
        # torque is their gravity torque alone, and they bound s through one row.
        chains = set()
        for ct in stance.contacts:
            chains.update(robot.model.supports[robot.model.frames[ct.frame_id].parentJoint])
        self._coupled = np.array(sorted(j - 2 for j in chains if j >= 2), dtype=int)
        self._uncoupled = np.setdiff1d(np.arange(robot.n_joints), self._coupled)
        n_torque = 2 * len(self._coupled) + 1 if torque_limits else 0
        self._qp = StructuredQP(
            np.eye(n + 1) * _REG,
            np.array(coefs),
            np.array(lower),
            np.full(len(coefs), np.inf),
            n_dynamic=6 + n_torque,
            n_equality=6,
            solver=solver,
        )
        self._n = n
        self._cost = np.zeros(n + 1)
        self._cost[-1] = -1.0
        # Dynamic rows, laid out once: 6 base-balance equalities, then +-tau/tl + s <= 1 for the
        # coupled joints, then s <= s_max for the uncoupled ones.
        self._rows = np.zeros((6 + n_torque, n + 1))
        self._lo_dyn = np.full(6 + n_torque, -np.inf)
        self._hi_dyn = np.zeros(6 + n_torque)
        if torque_limits:
            self._rows[6:, n] = 1.0
            self._tl = self._limit[self._coupled]
        self._index_groups(np.array(lp_row, dtype=int))
        self._variants: dict[tuple, Equilibrium] = {}

    def _index_groups(self, lp_row: np.ndarray) -> None:
        """The constraint groups (:class:`Limit`) and, per LP row, where its multiplier goes."""
        groups: list[tuple[str, str]] = []

        def group(kind: str, where: str) -> int:
            if (kind, where) not in groups:
                groups.append((kind, where))
            return groups.index((kind, where))

        owner = []  # force row -> contact index
        for k, ct in enumerate(self.stance.contacts):
            owner += [k] * ct.force_rows()[0].shape[0]
        owner = np.array(owner, dtype=int)
        nd = self._qp.n_dynamic
        rows, gids = [], []
        for k, ct in enumerate(self.stance.contacts):
            mine = nd + np.flatnonzero(owner[lp_row] == k)  # this contact's LP rows
            rows += list(mine)
            gids += [group(GRASP_BOUND if isinstance(ct, HandGrasp) else FRICTION, ct.name)] * len(mine)
        self._force_lp_rows, self._force_gid = np.array(rows, dtype=int), np.array(gids, dtype=int)
        names = self.robot.joint_names
        self._torque_gid = np.array([group(TORQUE_LIMIT, names[j]) for j in self._coupled], dtype=int)
        self._unc_gid = {j: group(TORQUE_LIMIT, names[j]) for j in self._uncoupled} if self.torque_limits else {}
        self._groups = groups
        self._group_kind = np.array([KINDS.index(kind) for kind, _ in groups], dtype=int)
        self._kind_groups = [np.flatnonzero(self._group_kind == k) for k in range(len(KINDS))]
        self._lp_row = lp_row  # LP static row -> force row

    def check(self, q) -> EquilibriumResult:
        """Test configuration q (at rest) for static equilibrium.

        Raises:
            ConfigurationError: q of the wrong size or with NaN.
        """
        return self._solve(q)

    def relaxed_margin(self, q, kind: str, where: str | None = None, *, delta: float = 1e-3) -> float:
        """The margin with one group relaxed: every row of it given ``delta`` more slack.

        Args:
            q: Configuration.
            kind: ``"friction"`` (a foot's pyramid rows), ``"grasp bound"`` or ``"torque limit"``.
            where: A contact or joint name; None: every group of that kind.
            delta: The relaxation, in the margin's units.

        Returns:
            The relaxed LP's margin (``(relaxed - margin) / delta`` is the group's gain).
        """
        nd = self._qp.n_dynamic
        static = np.zeros(len(self._lp_row))
        dyn = np.zeros(nd)
        if kind in (FRICTION, SOLE_EDGE, GRASP_BOUND):
            want = FRICTION if kind != GRASP_BOUND else GRASP_BOUND
            hit = [k for k, (gk, gw) in enumerate(self._groups) if gk == want and where in (None, gw)]
            static[self._force_lp_rows[np.isin(self._force_gid, hit)] - nd] = delta
        elif kind == TORQUE_LIMIT and self.torque_limits:
            names = self.robot.joint_names
            k = len(self._coupled)
            sel = np.array([where in (None, names[j]) for j in self._coupled], dtype=bool)
            dyn[6 : 6 + k][sel] = delta
            dyn[6 + k : 6 + 2 * k][sel] = delta
            dyn[-1] = delta if where is None or where == self._uncoupled_binding(q) else 0.0
        return self._solve(q, static_relax=static, dynamic_relax=dyn).margin

    def foot_gains(self, q, feet, margin: float) -> tuple[float, float]:
        """How much the margin rises with the named feet's friction x4, and with their soles x1.5.

        Each variant is an :class:`Equilibrium` of its own, built on first use and kept.
        """
        gains = []
        for change in ("friction", "sole"):
            key = (change, tuple(feet))
            if key not in self._variants:
                contacts = [_enlarged(c, change) if c.name in feet else c for c in self.stance.contacts]
                self._variants[key] = Equilibrium(
                    self.robot,
                    Stance(contacts),
                    solver=self._qp.solver,
                    torque_limits=self.torque_limits,
                    bound_scale=self.bound_scale,
                )
            gains.append(self._variants[key].check(q).margin - margin)
        return gains[0], gains[1]

    def _uncoupled_binding(self, q) -> str | None:
        """The uncoupled joint whose gravity torque bounds the margin (the one row they share)."""
        if not len(self._uncoupled):
            return None
        robot = self.robot
        grav = pin.computeGeneralizedGravity(robot.model, robot.data, robot.check_q(q))[6 + self._uncoupled]
        return robot.joint_names[int(self._uncoupled[np.argmax(np.abs(grav) / self._limit[self._uncoupled])])]

    def _solve(self, q, *, static_relax=None, dynamic_relax=None) -> EquilibriumResult:
        robot = self.robot
        q = robot.check_q(q)
        jg = self.stance.frame_jacobians(robot.work_configuration(q)).T @ self._g
        grav = pin.computeGeneralizedGravity(robot.model, robot.data, q)
        n, w, k = self._n, self.weight, len(self._coupled)
        rows, lo, hi = self._rows, self._lo_dyn, self._hi_dyn
        rows[:6, :n] = jg[:6]
        lo[:6] = hi[:6] = grav[:6] / w
        if self.torque_limits:
            cj, tl = self._coupled, self._tl
            b = jg[6 + cj] * (w / tl[:, None])  # tau/tl = grav/tl - b x on the coupled joints
            rows[6 : 6 + k, :n] = -b
            rows[6 + k : 6 + 2 * k, :n] = b
            g_rel = grav[6 + cj] / tl
            hi[6 : 6 + k] = 1.0 - g_rel
            hi[6 + k : 6 + 2 * k] = 1.0 + g_rel
            g_unc = grav[6 + self._uncoupled] / self._limit[self._uncoupled]
            hi[-1] = 1.0 - np.abs(g_unc).max(initial=0.0)
        try:
            if static_relax is None:
                y = self._qp.solve(rows, lo, hi, self._cost)
            else:
                y = self._qp.solve_relaxed(rows, lo, hi + dynamic_relax, self._cost, static_lower_shift=-static_relax)
        except InfeasibleError:  # no force balances the base at all (e.g. every support on one line)
            zero = np.zeros(n)
            return EquilibriumResult(False, -np.inf, zero, grav[6:].copy(), self, q.copy(), None)
        x, s = y[:n], float(y[n])
        f = x * w
        tau = grav[6:] - jg[6:] @ f
        return EquilibriumResult(s >= 0.0, s, f, tau, self, q.copy(), self._qp.duals)

    def _shares(self, res: EquilibriumResult) -> np.ndarray:
        """Each group's share of the multipliers (see the module doc), normalized to sum 1."""
        if not np.isfinite(res.margin):  # nothing balances the base: no group to blame
            return np.zeros(len(self._groups))
        if res.duals is None:
            return self._shares_by_relaxation(res)
        lam = np.abs(res.duals)
        weight = np.bincount(self._force_gid, lam[self._force_lp_rows], len(self._groups))
        if self.torque_limits:
            k = len(self._coupled)
            weight[self._torque_gid] += lam[6 : 6 + k] + lam[6 + k : 6 + 2 * k]
            if self._unc_gid:
                g_unc = np.abs(res.tau[self._uncoupled]) / self._limit[self._uncoupled]
                weight[self._unc_gid[int(self._uncoupled[int(np.argmax(g_unc))])]] += lam[6 + 2 * k]
        total = weight.sum()
        return weight / total if total > 0.0 else weight

    def _shares_by_relaxation(self, res: EquilibriumResult, delta: float = 1e-3) -> np.ndarray:
        """Shares from re-solving with each contact's rows, or each joint's limit, relaxed (no multipliers)."""
        weight = np.zeros(len(self._groups))
        for g, (kind, where) in enumerate(self._groups):
            weight[g] = max(self.relaxed_margin(res.q, kind, where, delta=delta) - res.margin, 0.0) / delta
        total = weight.sum()
        return weight / total if total > 0.0 else weight

    def _as_limits(self, shares: np.ndarray) -> tuple[Limit, ...]:
        some = np.flatnonzero(shares > 1e-9)
        some = some[np.argsort(-shares[some], kind="stable")]
        return tuple(Limit(*self._groups[g], float(shares[g])) for g in some)

    def _binding(self, shares: np.ndarray) -> Limit:
        """The kind with the largest share (ties within 1e-6 in :data:`KINDS`' order) and its groups
        holding at least half of that kind's largest group share (see :attr:`EquilibriumResult.cause`)."""
        per_kind = np.bincount(self._group_kind, shares, len(KINDS))
        top = per_kind.max()
        if top <= 0.0:
            return Limit("none", "", 0.0)
        k = int(np.argmax(per_kind >= top - 1e-6))
        mine = self._kind_groups[k]
        held = shares[mine]
        names = sorted(self._groups[g][1] for g in mine[held >= 0.5 * held.max()])
        return Limit(KINDS[k], ", ".join(names), float(per_kind[k]))


def _enlarged(contact, change: str):
    """A foot with 4x its friction coefficient (``"friction"``) or its corners 1.5x farther out (``"sole"``)."""
    if not isinstance(contact, FootContact):
        return contact
    if change == "friction":
        return replace(contact, friction=4.0 * contact.friction)
    return replace(contact, corners=1.5 * contact.corners)
