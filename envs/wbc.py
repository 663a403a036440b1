"""Whole-body torque control: task-space inverse dynamics as one QP per control step.

The formulation is the field's standard one (Del Prete's TSID; the QP controllers of HRP-2's
vertical-ladder climb, Vaillant et al. 2016), written here on Pinocchio and a dense QP solver.
Each :meth:`WholeBodyController.compute` solves, in the joint accelerations ``a`` (nv) and the
contact force variables ``f`` (per foot corner a 3-D point force, per grasp a 6-D wrench; in
units of the robot's weight), ::

    min  sum_k w_k |J_k a + Jdot_k v - a*_k|^2  +  w_f |f|^2  +  eps |a|^2
    s.t. M_b a + h_b = (J_c^T G)_b f                              floating-base rows of the EOM
         J_c a + Jdot_c v = -K_c J_c v                              held contacts do not accelerate
         C f >= 0 (friction pyramids; CoP inside the sole),  |w| <= load * bounds (grasps)
         f_z(corner) <= load * F_max                                load ramps at contact changes
         -tau_max <= M_j a + h_j - (J_c^T G)_j f <= tau_max         torque limits

with the contacts' force rows from :mod:`natmo.robot.contacts` (the same friction pyramids and
grasp boxes as the planner's equilibrium test), and the torque read off the actuated rows,
``tau = M_j a + h_j - (J_c^T G)_j f``. The tasks ``a*_k`` are PD laws on the *measured* state
(``kd = 2 sqrt(kp)``): the centre of mass, the base orientation, each swinging limb's frame
(6-D, world axes) and the posture (every joint) towards the reference ``(q, v, a)`` of the Plan.

A QP without a solution is retried without the torque limits (torques then clipped, counted in
:attr:`WBCResult.relaxed`); if that has none either, :class:`WBCResult` says so and names the
constraint group whose removal makes the problem solvable -- the controller never raises on a
bad state.

Solvers: ``"daqp"`` calls DAQP's dense API directly (the default: no conversion on each call);
any other name goes through ``qpsolvers.solve_qp`` (``"proxqp"``, ``"osqp"``, ``"qpsolvers:daqp"``
for DAQP through qpsolvers). ``benchmarks/bench_control.py`` measures them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pinocchio as pin

from natmo.errors import ConfigError
from natmo.robot.contacts import FootContact, HandGrasp

if TYPE_CHECKING:
    from natmo.robot.contacts import Contact
    from natmo.robot.model import Robot

__all__ = ["WBCSettings", "WBCResult", "WholeBodyController", "ContactLoad", "SwingTarget", "shrunk_contact"]

_INF = 1e20


@dataclass(frozen=True)
class WBCSettings:
    """Gains and weights of the whole-body controller (``kd = 2 sqrt(kp)`` for every PD task).

    Attributes:
        com_kp, com_weight: Centre-of-mass task stiffness [1/s^2] and weight.
        base_kp, base_weight: Base orientation task.
        swing_kp, swing_weight: Swinging limb frame task (position and orientation).
        posture_kp, posture_weight: Joint posture task (each joint).
        contact_kp: Stiffness [1/s^2] pulling a held contact frame back to its placement (a sole
            rolling on a rung's round top or on an edge); with ``contact_kd`` the contact rows are
            ``J_c a + Jdot_c v = -kp log6(T_0^-1 T) - kd J_c v``.
        contact_kd: Damping of a held contact's velocity [1/s].
        force_weight: Regularization of the contact forces (in units of the robot's weight).
        accel_weight: Regularization of all accelerations (keeps the cost strictly convex).
        max_corner_force: Largest normal force of one sole corner at full load [robot weights].
        cop_margin: The controller's soles are this much smaller than the real ones on every side [m],
            so that the centre of pressure it asks for keeps off the edges (a sole on an edge rolls).
            Well inside the plan's margins (postures on soles shrunk by 2 cm, timed on 3 cm), so
            that where a step's planned CoP runs along its margin the controller can still push it
            out to correct the CoM: measured with validation, at 1.5 cm ``natmo bench`` of 10
            ``stairs`` seeds executed 7 (three tipped over in long single-support swings up a
            tread, the CoM drifting off while the CoP sat at the controller's edge) and 10
            ``walk`` seeds 9; at 0.5 cm 10 and 10.
        line_cop_margin: The same for a sole on a bar, a line contact, at each end of its line [m]
            (measured: with the line's ends at 0.5 cm, ``ladder-6`` seeds 7 and 11 overloaded a
            grasp's moment, 5.0 N m against its 5 N m; at 1.5 cm both climbed).
        grasp_safety: The controller keeps grasp wrenches within this fraction of their bounds.
        torque_limits: Impose the joint torque limits in the QP.
        torque_weight: Weight of the joint torques' ``|tau / W|^2`` (W the robot's weight in N, so a
            torque in units of W m); it spreads the contact forces over the contacts the way that
            costs the least torque.
        grasp_bound_scaling: Regularize each force variable in the units loads are shared in
            (True: :meth:`~natmo.robot.contacts.Contact.force_units`, a grasp's wrench in units of
            its bounds, as the planner's inverse dynamics does) or all in units of the robot's
            weight (False).
    """

    com_kp: float = 60.0
    com_weight: float = 10.0
    base_kp: float = 100.0
    base_weight: float = 3.0
    swing_kp: float = 400.0
    swing_weight: float = 10.0
    posture_kp: float = 100.0
    posture_weight: float = 0.5
    contact_kp: float = 100.0
    contact_kd: float = 20.0
    force_weight: float = 1e-3
    accel_weight: float = 1e-6
    max_corner_force: float = 1.0
    cop_margin: float = 0.005
    line_cop_margin: float = 0.015
    grasp_safety: float = 0.8
    torque_limits: bool = True
    torque_weight: float = 0.0
    grasp_bound_scaling: bool = True

    def sole_margin(self, contact: Contact) -> float:
        """How much the controller shrinks a foot contact [m]: ``line_cop_margin`` for a sole on a bar
        (a line: zero width across it), else ``cop_margin``."""
        half = 0.5 * np.ptp(np.asarray(contact.corners, float), axis=0)
        return self.line_cop_margin if float(np.min(half)) < 1e-9 else self.cop_margin

    def __post_init__(self):
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if name not in ("torque_limits", "grasp_bound_scaling") and not (np.isfinite(value) and value >= 0):
                raise ConfigError(f"WBCSettings.{name} must be a finite number >= 0, got {value!r}")


class ContactLoad(NamedTuple):
    """A held contact, the fraction of its full force bounds it may use now (0..1), and the placement
    its frame is held at (None: only its velocity is damped; e.g. where it was when it was loaded)."""

    contact: Contact
    load: float = 1.0
    pose: pin.SE3 | None = None


class SwingTarget(NamedTuple):
    """A frame to track: its reference placement, spatial velocity and acceleration (world axes).

    ``velocity``/``acceleration`` are 6-vectors (linear, angular) of the frame origin in world axes
    (Pinocchio's ``LOCAL_WORLD_ALIGNED`` classical velocity/acceleration).
    """

    frame_id: int
    pose: pin.SE3
    velocity: np.ndarray
    acceleration: np.ndarray


class WBCResult(NamedTuple):
    """One control step's outcome.

    Attributes:
        tau: Joint torques [N m] (n_joints), within the limits.
        a: Generalized accelerations of the QP's solution (nv).
        forces: Contact name -> force variables [N] (local frames: per corner 3, per grasp 6).
        ok: Whether the QP (possibly relaxed) had a solution.
        relaxed: The torque limits had to be dropped (the torques were clipped).
        message: Why not ok: the failing constraint group, or "".
    """

    tau: np.ndarray
    a: np.ndarray
    forces: dict[str, np.ndarray]
    ok: bool
    relaxed: bool
    message: str


def shrunk_contact(contact: Contact, margin: float) -> Contact:
    """A foot contact whose corners are moved ``margin`` [m] inwards (towards the sole's centre)."""
    if not isinstance(contact, FootContact) or margin <= 0:
        return contact
    from dataclasses import replace

    corners = np.array(contact.corners, float)
    centre = 0.5 * (corners.max(axis=0) + corners.min(axis=0))
    half = 0.5 * (corners.max(axis=0) - corners.min(axis=0))
    shrink = np.where(half > 2 * margin, margin, 0.0)  # a line contact keeps its zero width
    return replace(
        contact, corners=centre + np.sign(corners - centre) * np.maximum(np.abs(corners - centre) - shrink, 0)
    )


def _kd(kp: float) -> float:
    """The critically damped gain of a PD task."""
    return 2.0 * np.sqrt(kp)


class _ContactBlock:
    """Static rows of one contact: wrench map, force rows, normal-force rows, bound vector."""

    def __init__(
        self,
        contact: Contact,
        cop_margin: float = 0.0,
        *,
        weight: float = 1.0,
        grasp_safety: float = 1.0,
        bound_scaling: bool = True,
    ):
        self.contact = contact
        self.g = shrunk_contact(contact, cop_margin).wrench_map()
        self.c, self.lo, self.hi = contact.force_rows()
        self.n = contact.n_force
        self.is_foot = isinstance(contact, FootContact)
        # forces in the units loads are shared in (the planner's inverse dynamics uses the same)
        self.reg = (weight / contact.force_units(weight)) ** 2 if bound_scaling else np.ones(self.n)
        if not self.is_foot:
            self.lo, self.hi = grasp_safety * self.lo, grasp_safety * self.hi
        if self.is_foot:
            k = len(contact.corners)
            self.normal = np.zeros((k, self.n))
            for i in range(k):
                self.normal[i, 3 * i + 2] = 1.0
        else:
            self.normal = np.zeros((0, self.n))


class WholeBodyController:
    """Task-space inverse dynamics for the robot's free-floating model (see the module docstring).

    Args:
        robot: The robot (its Pinocchio model is the controller's model).
        settings: Gains and weights.
        solver: ``"daqp"`` (DAQP's own API, default) or a qpsolvers name.

    Raises:
        ConfigError: Unknown solver.
    """

    def __init__(self, robot: Robot, *, settings: WBCSettings | None = None, solver: str = "daqp"):
        import qpsolvers

        name = solver.removeprefix("qpsolvers:")
        if name not in qpsolvers.available_solvers:
            raise ConfigError(f"unknown QP solver {solver!r}; available: {sorted(qpsolvers.available_solvers)}")
        self.robot = robot
        self.settings = settings if settings is not None else WBCSettings()
        self.solver = solver
        self.model = robot.model
        self.data = robot.model.createData()
        self.ref_data = robot.model.createData()
        self.weight = robot.mass * 9.81
        self.nv = robot.nv
        self.nj = robot.n_joints
        self._blocks: dict[int, _ContactBlock] = {}
        self._zero = np.zeros(robot.nv)
        self.base_frame = 1  # the free flyer's joint frame (Pinocchio frame 1 is the root joint)
        self.last: WBCResult | None = None
        self.failures = 0
        self.relaxations = 0

    def _block(self, contact: Contact) -> _ContactBlock:
        b = self._blocks.get(id(contact))
        if b is None or b.contact is not contact:
            b = self._blocks[id(contact)] = _ContactBlock(
                contact,
                self.settings.sole_margin(contact) if isinstance(contact, FootContact) else 0.0,
                weight=self.weight,
                grasp_safety=self.settings.grasp_safety,
                bound_scaling=self.settings.grasp_bound_scaling,
            )
        return b

    # ------------------------------------------------------------------ reference quantities
    def reference(self, q_ref, v_ref, a_ref, frame_ids=()) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
        """CoM position/velocity/acceleration of the reference and the reference frames' motion."""
        m, d = self.model, self.ref_data
        pin.centerOfMass(m, d, q_ref, v_ref, a_ref)
        targets = []
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for fid in frame_ids:
            pose = pin.updateFramePlacement(m, d, fid).copy()
            vel = pin.getFrameVelocity(m, d, fid, lwa).vector.copy()
            acc = pin.getFrameClassicalAcceleration(m, d, fid, lwa).vector.copy()
            targets.append(SwingTarget(fid, pose, vel, acc))
        return d.com[0].copy(), d.vcom[0].copy(), d.acom[0].copy(), targets

    # ------------------------------------------------------------------ the control step
    def compute(
        self,
        q: np.ndarray,
        v: np.ndarray,
        q_ref: np.ndarray,
        v_ref: np.ndarray,
        a_ref: np.ndarray,
        contacts: list[ContactLoad],
        swing: list[SwingTarget] = (),
        com_ref: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> WBCResult:
        """Joint torques for the measured state (q, v) tracking the reference.

        Args:
            q, v: Measured state (Pinocchio convention).
            q_ref, v_ref, a_ref: Reference configuration, velocity and acceleration.
            contacts: The held contacts with their load factors.
            swing: Frames to track (the swinging limbs), from :meth:`reference`.
            com_ref: Reference CoM (position, velocity, acceleration); from the reference if None.
        """
        m, d, nv = self.model, self.data, self.nv
        if com_ref is None:
            com_ref = self.reference(q_ref, v_ref, a_ref)[:3]
        pin.computeAllTerms(m, d, q, v)
        M = d.M
        nle = d.nle.copy()
        jcom = d.Jcom.copy()
        com, vcom = d.com[0].copy(), d.vcom[0].copy()
        pin.centerOfMass(m, d, q, v, self._zero)  # second-order kinematics with a = 0: drift terms
        acom_drift = d.acom[0].copy()
        blocks = [(self._block(cl.contact), float(np.clip(cl.load, 0.0, 1.0))) for cl in contacts]
        n = nv + sum(b.n for b, _ in blocks)
        P, c = np.zeros((n, n)), np.zeros(n)
        self._com_and_posture_costs(P, c, q, v, q_ref, v_ref, a_ref, com_ref, (jcom, com, vcom, acom_drift))
        self._swing_and_force_costs(P, c, v, swing, blocks)
        A, lo, hi, jg, r_tau = self._constraints(M, nle, v, contacts, blocks, n)
        if self.settings.torque_weight > 0:  # tau = [M_j, -(J_c^T G)_j] x + h_j
            t = A[r_tau:] / self.weight
            P += self.settings.torque_weight * (t.T @ t)
            c += self.settings.torque_weight * (t.T @ (nle[6:] / self.weight))
        return self._solve_step(P, c, A, lo, hi, jg, M, nle, blocks, r_tau)

    def _com_and_posture_costs(self, P, c, q, v, q_ref, v_ref, a_ref, com_ref, com_state) -> None:
        """Add the CoM, base-orientation and posture PD tasks to the cost (P, c), in place."""
        s, nv = self.settings, self.nv
        jcom, com, vcom, acom_drift = com_state
        idx = np.arange(nv)
        P[idx, idx] += s.accel_weight
        c_ref, vc_ref, ac_ref = com_ref
        des = ac_ref + s.com_kp * (c_ref - com) + _kd(s.com_kp) * (vc_ref - vcom) - acom_drift
        P[:nv, :nv] += s.com_weight * (jcom.T @ jcom)
        c[:nv] -= s.com_weight * (jcom.T @ des)
        # base orientation: Pinocchio's free-flyer angular velocity/acceleration are v[3:6], a[3:6] (local)
        r = pin.Quaternion(q[6], q[3], q[4], q[5]).normalized().toRotationMatrix()
        r_ref = pin.Quaternion(q_ref[6], q_ref[3], q_ref[4], q_ref[5]).normalized().toRotationMatrix()
        e_rot = pin.log3(r.T @ r_ref)
        des = a_ref[3:6] + s.base_kp * e_rot + _kd(s.base_kp) * (r.T @ r_ref @ v_ref[3:6] - v[3:6])
        P[3:6, 3:6] += s.base_weight * np.eye(3)
        c[3:6] -= s.base_weight * des
        # posture
        des = a_ref[6:] + s.posture_kp * (q_ref[7:] - q[7:]) + _kd(s.posture_kp) * (v_ref[6:] - v[6:])
        jidx = idx[6:]
        P[jidx, jidx] += s.posture_weight
        c[6:nv] -= s.posture_weight * des

    def _swing_and_force_costs(self, P, c, v, swing, blocks) -> None:
        """Add the swinging frames' PD tasks and the force regularization to the cost (P, c), in place."""
        s, m, d, nv = self.settings, self.model, self.data, self.nv
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for t in swing:
            pose = pin.updateFramePlacement(m, d, t.frame_id)
            jac = pin.getFrameJacobian(m, d, t.frame_id, lwa)
            vel = jac @ v
            drift = pin.getFrameClassicalAcceleration(m, d, t.frame_id, lwa).vector
            des = np.empty(6)
            des[:3] = t.acceleration[:3] + s.swing_kp * (t.pose.translation - pose.translation)
            des[:3] += _kd(s.swing_kp) * (t.velocity[:3] - vel[:3])
            des[3:] = t.acceleration[3:] + s.swing_kp * pin.log3(t.pose.rotation @ pose.rotation.T)
            des[3:] += _kd(s.swing_kp) * (t.velocity[3:] - vel[3:])
            des -= drift
            P[:nv, :nv] += s.swing_weight * (jac.T @ jac)
            c[:nv] -= s.swing_weight * (jac.T @ des)
        # force regularization: |f / W|^2 for sole corners, |w_i / bound_i|^2 for grasp wrenches
        col = nv
        for b, _ in blocks:
            sl = np.arange(col, col + b.n)
            P[sl, sl] += s.force_weight * b.reg
            col += b.n

    def _contact_rows(self, v, contacts, blocks) -> tuple[np.ndarray, list, list]:
        """Per held contact: its columns of J_c^T G (scaled by W), its Jacobian rows and their right-hand side."""
        s, m, d, nv, W = self.settings, self.model, self.data, self.nv, self.weight
        jg = np.zeros((nv, sum(b.n for b, _ in blocks)))
        rows_c, drift_c = [], []
        col = 0
        for (b, _), cl in zip(blocks, contacts, strict=True):
            fid = b.contact.frame_id
            placement = pin.updateFramePlacement(m, d, fid)
            jl = pin.getFrameJacobian(m, d, fid, pin.ReferenceFrame.LOCAL)
            jg[:, col : col + b.n] = (jl.T @ b.g) * W
            acc = pin.getFrameAcceleration(m, d, fid, pin.ReferenceFrame.LOCAL).vector
            rows_c.append(jl)
            rhs = -acc - s.contact_kd * (jl @ v)
            if cl.pose is not None and s.contact_kp > 0:
                rhs -= s.contact_kp * pin.log6(cl.pose.actInv(placement)).vector
            drift_c.append(rhs)
            col += b.n
        return jg, rows_c, drift_c

    def _constraints(self, M, nle, v, contacts, blocks, n):
        """(A, lo, hi, J_c^T G, first torque row): [eq: base, contacts] [ineq: force rows, normal bounds, torques]."""
        s, nv, nj, W = self.settings, self.nv, self.nj, self.weight
        jg, rows_c, drift_c = self._contact_rows(v, contacts, blocks)
        n_eq = 6 + 6 * len(blocks)
        n_force_rows = sum(b.c.shape[0] + b.normal.shape[0] for b, _ in blocks)
        A = np.zeros((n_eq + n_force_rows + nj, n))
        lo = np.empty(A.shape[0])
        hi = np.empty(A.shape[0])
        A[:6, :nv] = M[:6]
        A[:6, nv:] = -jg[:6]
        lo[:6] = hi[:6] = -nle[:6]
        r0 = 6
        for jl, rhs in zip(rows_c, drift_c, strict=True):
            A[r0 : r0 + 6, :nv] = jl
            lo[r0 : r0 + 6] = hi[r0 : r0 + 6] = rhs
            r0 += 6
        col = nv
        for b, load in blocks:
            k = b.c.shape[0]
            A[r0 : r0 + k, col : col + b.n] = b.c
            if b.is_foot:
                lo[r0 : r0 + k] = b.lo / W
                hi[r0 : r0 + k] = np.minimum(b.hi / W, _INF)
                r0 += k
                kn = b.normal.shape[0]
                A[r0 : r0 + kn, col : col + b.n] = b.normal
                lo[r0 : r0 + kn] = -_INF
                hi[r0 : r0 + kn] = load * s.max_corner_force
                r0 += kn
            else:
                lo[r0 : r0 + k] = load * b.lo / W
                hi[r0 : r0 + k] = load * b.hi / W
                r0 += k
            col += b.n
        A[r0 : r0 + nj, :nv] = M[6:]
        A[r0 : r0 + nj, nv:] = -jg[6:]
        tmax = self.robot.torque_limit
        lo[r0:] = -tmax - nle[6:]
        hi[r0:] = tmax - nle[6:]
        return A, lo, hi, jg, r0

    def _solve_step(self, P, c, A, lo, hi, jg, M, nle, blocks, r_tau) -> WBCResult:
        """Solve the QP (retried without the torque rows if infeasible) and read off the torques."""
        nv, W = self.nv, self.weight
        n_eq = 6 + 6 * len(blocks)
        n_tau = 2 * self.nj if self.settings.torque_limits else 0
        n_rows = A.shape[0] if n_tau else r_tau
        x, ok = self._solve(P, c, A[:n_rows], lo[:n_rows], hi[:n_rows], n_eq)
        relaxed, message = False, ""
        if not ok and n_tau:
            x, ok = self._solve(P, c, A[:r_tau], lo[:r_tau], hi[:r_tau], n_eq)
            relaxed = ok
            if ok:
                self.relaxations += 1
        tmax = self.robot.torque_limit
        if not ok:
            self.failures += 1
            message = self._diagnose(P, c, A, lo, hi, n_eq, blocks, r_tau)
            x = np.zeros(P.shape[0])
            a = np.zeros(nv)
            tau = np.clip(nle[6:], -tmax, tmax)  # gravity and bias compensation only
        else:
            a = x[:nv]
            tau = M[6:] @ a + nle[6:] - jg[6:] @ x[nv:]
            tau = np.clip(tau, -tmax, tmax)
        forces, col = {}, nv
        for b, _ in blocks:
            forces[b.contact.name] = x[col : col + b.n] * W
            col += b.n
        self.last = WBCResult(tau, a, forces, ok, relaxed, message)
        return self.last

    def _solve(self, P, c, A, lo, hi, n_eq) -> tuple[np.ndarray, bool]:
        if self.solver == "daqp":
            import daqp

            sense = np.zeros(A.shape[0], dtype=np.int32)
            sense[:n_eq] = 5
            x, _, flag, _ = daqp.solve(P, c, A, hi, lo, sense)
            ok = flag >= 1 and np.all(np.isfinite(x))
            return np.asarray(x, float), bool(ok)
        import qpsolvers

        eq = slice(0, n_eq)
        ineq_a = A[n_eq:]
        up = hi[n_eq:] < _INF / 2
        dn = lo[n_eq:] > -_INF / 2
        g = np.vstack([ineq_a[up], -ineq_a[dn]])
        h = np.concatenate([hi[n_eq:][up], -lo[n_eq:][dn]])
        try:
            x = qpsolvers.solve_qp(P, c, G=g, h=h, A=A[eq], b=lo[eq], solver=self.solver.removeprefix("qpsolvers:"))
        except Exception:  # a solver error is a failed control step, never a crash
            x = None
        if x is None or not np.all(np.isfinite(x)):
            return np.zeros(P.shape[0]), False
        return np.asarray(x, float), True

    def _diagnose(self, P, c, A, lo, hi, n_eq, blocks, r_tau) -> str:
        """Name the constraint group whose removal makes the QP solvable (rare path)."""
        n_rows = A.shape[0]
        keep = np.ones(n_rows, bool)
        groups: list[tuple[str, slice]] = []
        r0 = n_eq
        for b, _ in blocks:
            k = b.c.shape[0] + b.normal.shape[0]
            kind = "friction/CoP" if isinstance(b.contact, FootContact) else "grasp wrench bounds"
            groups.append((f"{kind} of {b.contact.name}", slice(r0, r0 + k)))
            r0 += k
        groups.append(("torque limits", slice(r_tau, n_rows)))
        for name, sl in groups:
            mask = keep.copy()
            mask[sl] = False
            _, ok = self._solve(P, c, A[mask], lo[mask], hi[mask], n_eq)
            if ok:
                return f"controller QP infeasible: {name} cannot be met"
        return "controller QP infeasible: the equation of motion with the held contacts has no solution"


def contact_kinds(contacts) -> tuple[int, int]:
    """(feet, grasps) among contacts."""
    feet = sum(isinstance(c.contact if isinstance(c, ContactLoad) else c, FootContact) for c in contacts)
    hands = sum(isinstance(c.contact if isinstance(c, ContactLoad) else c, HandGrasp) for c in contacts)
    return feet, hands
