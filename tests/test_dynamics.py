"""Inverse dynamics with contact forces, static equilibrium and projection onto a stance."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import linprog

from natmo.envs.scene import flat_ground_scene
from natmo.errors import ConfigError, ContactError, InfeasibleError, ProjectionError
from natmo.robot import CoM, ContactDynamics, CoordinateSet, Equilibrium, Posture, Stance, make_contact, project
from natmo.robot.configuration import base_tilt

from .conftest import perturb

G = 9.81


def _admissible(stance, f, tol=1e-6):
    c, lo, hi = stance.force_rows()
    cf = c @ f
    return bool(np.all(cf >= lo - tol) and np.all(cf <= hi + tol))


def _project_com(robot, q, stance, com_xy):
    return project(robot, q, stance, coordinates=CoordinateSet(robot, [CoM("xy")]), targets=com_xy).q


def test_standing_still_the_feet_carry_the_weight(robot, q_half, double_support):
    z = np.zeros(robot.nv)
    res = ContactDynamics(robot, double_support).inverse_dynamics(q_half, z, z)
    w = res.wrenches
    assert w["left_foot"][2] + w["right_foot"][2] == pytest.approx(robot.mass * G, rel=1e-9)
    assert w["left_foot"][2] == pytest.approx(w["right_foot"][2], rel=1e-6)  # symmetric posture
    assert res.base_residual < 1e-9 and _admissible(double_support, res.forces)
    # tau is what the joints must add: the generalized forces balance (eq. 1).
    full = pin.rnea(robot.model, robot.model.createData(), q_half, z, z)
    gen = double_support.frame_jacobians(robot.configuration(q_half)).T @ double_support.wrench_map() @ res.forces
    assert np.allclose(full - gen, np.concatenate([np.zeros(6), res.tau]), atol=1e-8)


def test_contact_qp_keeps_forces_in_cones_where_least_norm_would_not(robot, q_half, double_support):
    """Decelerating hard (CoP near the toes): least-norm corner forces break the heels' friction
    pyramids, the QP's shift the tangential load to the toes."""
    z = np.zeros(robot.nv)
    a = np.zeros(robot.nv)
    a[0] = -1.3  # base acceleration [m/s^2] along -x
    a6 = (double_support.frame_jacobians(robot.configuration(q_half)).T @ double_support.wrench_map())[:6]
    least_norm = np.linalg.lstsq(a6, pin.rnea(robot.model, robot.model.createData(), q_half, z, a)[:6], rcond=None)[0]
    assert not _admissible(double_support, least_norm)
    results = {
        s: ContactDynamics(robot, double_support, solver=s).inverse_dynamics(q_half, z, a) for s in ("osqp", "daqp")
    }
    for res in results.values():
        assert _admissible(double_support, res.forces, tol=1e-4)
        assert res.base_residual < 1e-3
    assert np.allclose(results["osqp"].tau, results["daqp"].tau, atol=1e-2)
    a[0] = -3.0  # beyond what the feet can hold: the CoP would leave the soles
    with pytest.raises(InfeasibleError, match="contact-force QP"):
        ContactDynamics(robot, double_support).inverse_dynamics(q_half, z, a)


def test_a_robot_hanging_from_its_hands_pulls_on_the_grasps(robot, q_half):
    """Arms up, CoM under the rung line: the two grasps carry the weight by pulling."""
    q = q_half.copy()
    q[7 + robot.joint_indices(["RARM_JOINT0", "LARM_JOINT0"])] = -np.pi
    hands = Stance.from_configuration(robot, q, ["left_hand", "right_hand"])
    mid = 0.5 * (hands["left_hand"].pose.translation + hands["right_hand"].pose.translation)
    q = _project_com(robot, q, hands, mid[:2])
    z = np.zeros(robot.nv)
    res = ContactDynamics(robot, hands).inverse_dynamics(q, z, z)
    world = res.world_forces(robot, q)
    assert world["left_hand"][2] + world["right_hand"][2] == pytest.approx(robot.mass * G, rel=1e-6)
    assert Equilibrium(robot, hands).check(q).feasible  # 2 x 400 N of grip hold 569 N
    one = Stance([hands["left_hand"]])
    res = Equilibrium(robot, one).check(q)
    assert not res.feasible and (res.cause.kind, res.cause.where) == ("grasp bound", "left_hand")  # 400 N < 569 N


def test_equilibrium_cog_inside_passes_outside_fails(robot, q_half, double_support):
    eq = Equilibrium(robot, double_support)
    # The soles span x in [-0.12, 0.12] m about the origin (0.24 m feet).
    margins = {}
    for x in (0.0, 0.08, -0.08, 0.16, -0.16):
        margins[x] = eq.check(_project_com(robot, q_half, double_support, [x, 0.0])).margin
    assert margins[0.0] > margins[0.08] > 0 and margins[-0.08] > 0
    assert margins[0.16] < 0 and margins[-0.16] < 0
    sideways = eq.check(_project_com(robot, q_half, double_support, [0.0, 0.2]))
    assert not sideways.feasible and sideways.cause.kind == "sole edge"  # beyond the soles' outer edges


def test_equilibrium_margin_is_the_lp_optimum(robot, q_half, double_support):
    """The QP's margin equals scipy's exact LP optimum (max s) at random projected postures."""
    rng = np.random.default_rng(9)
    eq = Equilibrium(robot, double_support)
    c, lo, hi = double_support.force_rows()
    w = robot.mass * G
    for _ in range(3):
        q = project(robot, perturb(robot, q_half, rng, 0.15), double_support).q
        res = eq.check(q)
        jg = double_support.frame_jacobians(robot.configuration(q)).T @ double_support.wrench_map()
        grav = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q)
        n = double_support.n_force
        # variables (f, s): max s s.t. base balance, c f >= s w (lo = 0 rows), |tau| <= tl (1 - s)
        tl = robot.torque_limit
        a_ub = np.vstack(
            [
                np.hstack([-c, w * np.ones((len(c), 1))]),
                np.hstack([-jg[6:] / tl[:, None], np.ones((len(tl), 1))]),
                np.hstack([jg[6:] / tl[:, None], np.ones((len(tl), 1))]),
            ]
        )
        b_ub = np.concatenate([-lo, 1 - grav[6:] / tl, 1 + grav[6:] / tl])
        lp = linprog(
            np.append(np.zeros(n), -1.0),
            A_ub=a_ub,
            b_ub=b_ub,
            A_eq=np.hstack([jg[:6], np.zeros((6, 1))]),
            b_eq=grav[:6],
            bounds=[(None, None)] * (n + 1),
            method="highs",
        )
        assert lp.status == 0
        assert res.margin == pytest.approx(-lp.fun, abs=1e-4)
        assert np.all(hi == np.inf)


def test_equilibrium_respects_torque_limits(fresh_robot, q_half):
    stance = Stance.from_configuration(fresh_robot, q_half, ["left_foot", "right_foot"])
    assert Equilibrium(fresh_robot, stance).check(q_half).feasible
    fresh_robot.torque_limit[fresh_robot.joint_indices(["LLEG_JOINT3", "RLEG_JOINT3"])] = 5.0  # knees: 5 N m
    res = Equilibrium(fresh_robot, stance).check(q_half)
    assert not res.feasible and (res.cause.kind, res.cause.where) == ("torque limit", "LLEG_JOINT3, RLEG_JOINT3")
    assert Equilibrium(fresh_robot, stance, torque_limits=False).check(q_half).feasible


def test_projection_reaches_the_stance_from_random_perturbations(robot, q_half):
    rng = np.random.default_rng(10)
    stance = Stance.from_configuration(robot, q_half, ["left_foot", "right_foot", "right_hand"])
    for _ in range(20):
        res = project(robot, perturb(robot, q_half, rng, 0.1), stance)
        for c in stance.contacts:
            assert np.linalg.norm(robot.frame_placement(res.q, c.frame).translation - c.pose.translation) < 1e-6
        assert np.all(res.q[7:] >= robot.lower) and np.all(res.q[7:] <= robot.upper)


def test_posture_regularized_projection_forgets_where_it_started(robot, q_half):
    """With a Posture the result is the stance's configuration nearest the posture, whatever the
    start: a chain of projections cannot drift. Without one it stays near each start."""
    rng = np.random.default_rng(11)
    stance = Stance.from_configuration(robot, q_half, ["left_foot", "right_foot"])
    com = CoordinateSet(robot, [CoM("xy")])
    target = stance["left_foot"].pose.translation[:2]  # the CoM over the left sole
    posture = Posture(q_half[7:])
    kw = dict(coordinates=com, targets=target, limit_margin=0.01)
    starts = [perturb(robot, q_half, rng, 0.15) for _ in range(4)]
    plain = [project(robot, q, stance, **kw).q for q in starts]
    held = [project(robot, q, stance, posture=posture, **kw).q for q in starts]
    for q in held:
        assert float(np.abs(stance.error(robot.configuration(q))).max()) < 1e-8
        assert np.linalg.norm(com.value(q) - target) < 1e-8
        assert np.linalg.norm(q[7:] - held[0][7:]) < 0.02  # one posture from every start
        assert np.degrees(base_tilt(q)) < 6.0
    spread = max(np.linalg.norm(q[7:] - plain[0][7:]) for q in plain)
    assert spread > 0.2  # the least-norm projection remembers its start
    # chained: each projection starts from the last one's result, with the base tilted 5 deg more
    q = q_half
    for _ in range(6):
        q = pin.integrate(robot.model, q, np.r_[0, 0, 0, 0, np.radians(5.0), 0, np.zeros(robot.n_joints)])
        q = project(robot, q, stance, posture=posture, **kw).q
    assert np.degrees(base_tilt(q)) < 6.0


def test_unreachable_stance_is_a_projection_error(robot, q_half):
    far = pin.SE3(np.eye(3), np.array([0.0, 3.0, 0.0]))
    stance = Stance([make_contact(robot, "left_foot", q=q_half), make_contact(robot, "right_foot", far)])
    with pytest.raises(ProjectionError, match="did not converge") as info:
        project(robot, q_half, stance)
    assert info.value.error > 0.5


def test_bad_stances_and_solvers_are_refused(robot, q_half):
    left = make_contact(robot, "left_foot", q=q_half)
    with pytest.raises(ContactError, match="distinct names"):
        Stance([left, left])
    with pytest.raises(ContactError, match="at least one contact"):
        Stance([])
    with pytest.raises(ContactError, match="give a pose or a configuration"):
        make_contact(robot, "left_foot")
    with pytest.raises(ConfigError, match="unknown QP solver 'gurobi'"):
        ContactDynamics(robot, Stance([left]), solver="gurobi")


def test_mujoco_standing_robot_settles_to_the_qp_forces(robot, q_half):
    """Physics check: PD-held half-sitting on a floor; MuJoCo's contact forces vs the QP's."""
    model = flat_ground_scene(robot)
    data = mujoco.MjData(model)
    robot.to_mujoco(q_half, data)
    data.ctrl[:] = q_half[7:]
    for _ in range(int(2.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    q, v = robot.from_mujoco(data)
    assert np.abs(v).max() < 1e-2 and abs(q[2] - q_half[2]) < 0.01  # settled, still standing
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    per_foot = {"l_sole_geom": np.zeros(3), "r_sole_geom": np.zeros(3)}
    f6 = np.zeros(6)
    for i in range(data.ncon):
        con = data.contact[i]
        assert floor in con.geom
        other = con.geom[1] if con.geom[0] == floor else con.geom[0]
        mujoco.mj_contactForce(model, data, i, f6)
        f_world = con.frame.reshape(3, 3).T @ f6[:3]  # force on geom[1] from geom[0]
        per_foot[mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, other)] += (
            f_world if con.geom[1] == other else -f_world
        )
    stance = Stance.from_configuration(robot, q, ["left_foot", "right_foot"])
    qp = (
        ContactDynamics(robot, stance)
        .inverse_dynamics(q, np.zeros(robot.nv), np.zeros(robot.nv))
        .world_forces(robot, q)
    )
    total_mj = per_foot["l_sole_geom"] + per_foot["r_sole_geom"]
    total_qp = qp["left_foot"] + qp["right_foot"]
    assert np.linalg.norm(total_mj - total_qp) < 0.02 * np.linalg.norm(total_qp)
    assert per_foot["l_sole_geom"][2] == pytest.approx(qp["left_foot"][2], rel=0.02)
    assert per_foot["r_sole_geom"][2] == pytest.approx(qp["right_foot"][2], rel=0.02)
