"""Operational-space coordinates (eqs. 2-5) and eq. 6: every Jacobian against finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from natmo.errors import ConfigurationError, FrameError
from natmo.robot import (
    CoM,
    ContactDynamics,
    CoordinateSet,
    FrameOrientation,
    FramePosition,
    Joints,
    Stance,
    coordinates_for,
    torque_from_eta,
)

from .conftest import perturb

EPS = 1e-6


def _fd_jacobian(f, robot, q):
    """Central finite differences of f along each tangent direction of q."""
    cols = []
    for e in np.eye(robot.nv):
        cols.append(
            (f(pin.integrate(robot.model, q, EPS * e)) - f(pin.integrate(robot.model, q, -EPS * e))) / (2 * EPS)
        )
    return np.column_stack(cols)


@pytest.fixture(scope="module")
def every_kind(robot):
    return CoordinateSet(
        robot,
        [
            CoM(),
            FrameOrientation("WAIST", "body"),
            FramePosition("r_grasp", "rh", "xz"),
            FrameOrientation("l_sole", "lf"),
            Joints(["torso", "RARM_JOINT3"]),
        ],
    )


def test_coordinate_names_and_split(every_kind):
    c = CoordinateSet(every_kind.robot, every_kind.items, fixed=["com_x", "com_y"])
    assert c.names[:6] == ("com_x", "com_y", "com_z", "body_roll", "body_pitch", "body_yaw")
    assert c.names[6:] == (
        "rh_x",
        "rh_z",
        "lf_roll",
        "lf_pitch",
        "lf_yaw",
        "CHEST_JOINT0",
        "CHEST_JOINT1",
        "RARM_JOINT3",
    )
    assert c.eta1.tolist() == [0, 1] and c.eta2.tolist() == list(range(2, c.dim))
    with pytest.raises(FrameError, match="unknown coordinate 'com_w'"):
        CoordinateSet(every_kind.robot, every_kind.items, fixed=["com_w"])
    with pytest.raises(FrameError, match="named twice"):
        CoordinateSet(every_kind.robot, [CoM(), CoM("z")])
    with pytest.raises(FrameError, match="unknown frame 'r_hand'"):
        CoordinateSet(every_kind.robot, [FramePosition("r_hand", "rh")])


def test_coordinate_jacobians_match_finite_differences(robot, q_half, every_kind):
    rng = np.random.default_rng(4)
    for _ in range(3):
        q = perturb(robot, q_half, rng, 0.3)
        jac = every_kind.jacobian(q)
        fd = _fd_jacobian(every_kind.value, robot, q)
        assert np.allclose(jac, fd, atol=1e-6), np.abs(jac - fd).max()


def test_coordinate_bias_is_jdot_v(robot, q_half, every_kind):
    """eta_ddot = J a + Jdot v: compare with the second derivative of eta along q(t) = q + v t + a t^2 / 2."""
    rng = np.random.default_rng(5)
    q = perturb(robot, q_half, rng, 0.3)
    v, a = rng.normal(scale=0.5, size=robot.nv), rng.normal(scale=0.5, size=robot.nv)
    h = 1e-4

    def eta(t):
        return every_kind.value(pin.integrate(robot.model, q, v * t + 0.5 * a * t * t))

    fd = (eta(h) - 2 * eta(0.0) + eta(-h)) / h**2
    pred = every_kind.jacobian(q) @ a + every_kind.bias(q, v)
    assert np.allclose(pred, fd, atol=2e-4), np.abs(pred - fd).max()


def test_stance_jacobian_matches_finite_differences(robot, q_half):
    rng = np.random.default_rng(6)
    stance = Stance.from_configuration(robot, q_half, ["left_foot", "right_foot", "right_hand"])
    q = perturb(robot, q_half, rng, 0.2)
    jac = stance.jacobian(robot.configuration(q))
    fd = _fd_jacobian(lambda x: stance.error(robot.configuration(x)), robot, q)
    assert np.allclose(jac, fd, atol=1e-6), np.abs(jac - fd).max()


@pytest.mark.parametrize(
    ("contacts", "arms"),
    [
        (["left_foot", "right_foot"], "pose"),
        (["left_foot"], "joints"),
        (["left_foot", "right_foot", "left_hand", "right_hand"], "pose"),
    ],
)
def test_paper_coordinate_choice_makes_eq4_square(robot, q_half, contacts, arms):
    stance = Stance.from_configuration(robot, q_half, contacts)
    coords = coordinates_for(robot, stance, arms=arms)
    assert coords.dim + 6 * len(stance) == robot.nv
    q = perturb(robot, q_half, np.random.default_rng(7), 0.2)
    t = np.vstack([coords.jacobian(q), stance.jacobian(robot.configuration(q))])
    assert np.linalg.matrix_rank(t) == robot.nv


def test_torque_from_eta_realizes_the_requested_accelerations(robot, q_half, double_support):
    """Eq. 6: the acceleration found gives eta_ddot, keeps the feet still, and balances the base."""
    coords = coordinates_for(robot, double_support)
    v = np.zeros(robot.nv)
    eta_ddot = np.zeros(coords.dim)
    eta_ddot[coords.indices(["com_z", "rh_x", "lh_z"])] = [0.3, -1.0, 0.5]
    dyn = ContactDynamics(robot, double_support)
    a, res = torque_from_eta(dyn, coords, q_half, v, eta_ddot)
    assert np.allclose(coords.jacobian(q_half) @ a + coords.bias(q_half, v), eta_ddot, atol=1e-9)
    assert np.allclose(double_support.jacobian(robot.configuration(q_half)) @ a, 0.0, atol=1e-9)
    assert res.base_residual < 1e-6
    # Raising the CoM needs more vertical force than the weight: m (g + z_ddot).
    total_z = sum(w[2] for w in res.wrenches.values())
    assert total_z == pytest.approx(robot.mass * (9.81 + 0.3), rel=1e-6)
    with pytest.raises(ConfigurationError, match="eta_ddot: expected shape"):
        torque_from_eta(dyn, coords, q_half, v, np.zeros(3))
