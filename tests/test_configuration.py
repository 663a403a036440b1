"""natmo.robot.Configuration: its queries equal Pinocchio's direct computations, and two
configurations of one robot (or the robot's own scratch data) never disturb each other."""

import numpy as np
import pinocchio as pin
import pytest

from natmo.errors import ConfigurationError, FrameError
from natmo.robot import Configuration
from tests.conftest import perturb

FRAMES = ("l_sole", "r_sole", "r_grasp", "LARM_JOINT0_link")
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _direct(robot, q, frame):
    """Placement, local and world-aligned Jacobians of a frame, CoM and its Jacobian, from scratch."""
    model = robot.model
    data = model.createData()
    fid = model.getFrameId(frame)
    pin.forwardKinematics(model, data, q)
    placement = pin.updateFramePlacement(model, data, fid).copy()
    local = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL)
    aligned = pin.computeFrameJacobian(model, data, q, fid, LWA)
    com = pin.centerOfMass(model, data, q)
    jcom = pin.jacobianCenterOfMass(model, data, q)
    return placement, local, aligned, com.copy(), jcom.copy()


@pytest.mark.parametrize("frame", FRAMES)
def test_queries_equal_pinocchio(robot, q_half, frame):
    rng = np.random.default_rng(3)
    q = perturb(robot, q_half, rng, 0.4)
    config = robot.configuration(q)
    placement, local, aligned, com, jcom = _direct(robot, q, frame)
    assert np.allclose(config.frame_placement(frame).homogeneous, placement.homogeneous, atol=1e-12)
    assert np.allclose(config.frame_placement(robot.frame_id(frame)).homogeneous, placement.homogeneous, atol=1e-12)
    assert np.allclose(config.frame_jacobian(frame), local, atol=1e-12)
    assert np.allclose(config.frame_jacobian(frame, LWA), aligned, atol=1e-12)
    assert np.allclose(config.com(), com, atol=1e-12)
    assert np.allclose(config.com_jacobian(), jcom, atol=1e-12)
    assert np.allclose(config.com(), robot.com(q), atol=1e-12)


def test_stance_error_and_jacobian_at_a_configuration(robot, q_half, double_support):
    q = perturb(robot, q_half, np.random.default_rng(4), 0.2)
    config = robot.configuration(q)
    e, jac = double_support.error(config), double_support.jacobian(config)
    for i, c in enumerate(double_support.contacts):
        m = robot.frame_placement(q, c.frame)
        assert np.allclose(e[6 * i : 6 * i + 6], pin.log6(c.pose.actInv(m)).vector, atol=1e-12)
        local = pin.computeFrameJacobian(robot.model, robot.model.createData(), q, c.frame_id)
        assert np.allclose(double_support.frame_jacobians(config)[6 * i : 6 * i + 6], local, atol=1e-12)
        assert np.allclose(jac[6 * i : 6 * i + 6], pin.Jlog6(c.pose.actInv(m)) @ local, atol=1e-12)
    assert np.max(np.abs(e)) > 1e-3  # the perturbation moved the feet: the comparison is not of zeros


def test_two_configurations_do_not_interfere(robot, q_half, double_support):
    rng = np.random.default_rng(5)
    qa, qb = perturb(robot, q_half, rng, 0.3), perturb(robot, q_half, rng, 0.3)
    a = robot.configuration(qa)
    e_a, j_a, com_a = double_support.error(a), double_support.jacobian(a), a.com()
    b = robot.configuration(qb)
    robot.frame_placement(qb, "r_grasp")  # the robot's scratch data moves to qb as well
    robot.work_configuration(qb)
    assert np.array_equal(double_support.error(a), e_a)
    assert np.array_equal(double_support.jacobian(a), j_a)
    assert np.array_equal(a.com(), com_a)
    assert np.array_equal(a.q, robot.check_q(qa))
    assert not np.allclose(double_support.error(b), e_a, atol=1e-3)
    b.update(qa)  # moving b to qa gives a's numbers, a untouched
    assert np.allclose(double_support.error(b), e_a, atol=1e-14)
    assert np.allclose(b.com(), com_a, atol=1e-14)


def test_update_recomputes_and_q_is_read_only(robot, q_half):
    config = Configuration(robot)
    assert np.array_equal(config.q, robot.neutral())
    z0 = config.com()[2]
    config.update(q_half)
    assert config.com()[2] != pytest.approx(z0, abs=1e-3)
    assert np.allclose(config.com(), robot.com(q_half), atol=1e-12)
    with pytest.raises(ValueError):
        config.q[0] = 1.0
    dq = np.zeros(robot.nv)
    dq[0] = 0.1
    assert np.allclose(config.integrate(dq), pin.integrate(robot.model, q_half, dq))


def test_bad_input(robot, q_half):
    with pytest.raises(ConfigurationError, match="expected shape"):
        robot.configuration(q_half[:-1])
    q = q_half.copy()
    q[9] = np.nan
    with pytest.raises(ConfigurationError, match="non-finite"):
        robot.configuration(q)
    config = robot.configuration(q_half)
    with pytest.raises(FrameError, match="unknown frame"):
        config.frame_placement("no_such_site")
    with pytest.raises(FrameError, match="out of range"):
        config.frame_jacobian(robot.model.nframes)
    with pytest.raises(FrameError, match="out of range"):
        config.placement(-1)
    with pytest.raises(ConfigurationError, match="dq"):
        config.integrate(np.zeros(3))
