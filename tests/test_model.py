"""The robot model: its numbers, the two engines' agreement, the conversions, bad input."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import yaml

from natmo.errors import ConfigError, ConfigurationError, FrameError, ModelError
from natmo.robot import Robot
from natmo.robot.config import builtin_config_dir

from .conftest import random_state

ROBOTS = ("hrp2", "hrp2-small")  # the shipped humanoids


@pytest.fixture(scope="module", params=ROBOTS)
def any_robot(request) -> Robot:
    """Each shipped robot in turn (for the tests that hold for any humanoid)."""
    return Robot.load(request.param)


def test_hrp2_matches_published_figures(robot):
    s = robot.summary()
    assert s.n_joints == 30 and s.nq == 37 and s.nv == 36
    assert s.mass == pytest.approx(58.0, abs=0.5)  # HRP-2: 58 kg
    assert s.height == pytest.approx(1.539, abs=0.03)  # HRP-2: 1.539 m
    assert {g: n for g, n in s.joint_groups.items()} == {
        "torso": 2,
        "head": 2,
        "right_arm": 6,
        "left_arm": 6,
        "right_gripper": 1,
        "left_gripper": 1,
        "right_leg": 6,
        "left_leg": 6,
    }
    assert s.contact_frames == {
        "right_foot": "r_sole",
        "left_foot": "l_sole",
        "right_hand": "r_grasp",
        "left_hand": "l_grasp",
    }


def test_hrp2_small_is_hrp2_scaled_by_085():
    big, small = Robot.load("hrp2").summary(), Robot.load("hrp2-small").summary()
    assert small.name == "hrp2-small" and small.model_hash != big.model_hash
    assert small.mass == pytest.approx(big.mass * 0.85**3, rel=1e-5)
    assert small.height == pytest.approx(big.height * 0.85, rel=1e-5)
    assert (small.nq, small.joint_groups, small.contact_frames) == (big.nq, big.joint_groups, big.contact_frames)
    a, b = Robot.load("hrp2"), Robot.load("hrp2-small")
    assert np.allclose(b.torque_limit, a.torque_limit * 0.85**4, rtol=1e-5) and np.array_equal(b.lower, a.lower)


def test_half_sitting_puts_soles_flat_on_the_ground(any_robot):
    robot = any_robot
    q_half = robot.posture("half_sitting")
    for frame in ("l_sole", "r_sole"):
        m = robot.frame_placement(q_half, frame)
        assert m.translation[2] == pytest.approx(0.0, abs=1e-12)
        assert np.allclose(m.rotation, np.eye(3), atol=1e-12)
    com = robot.com(q_half)
    assert abs(com[1]) < 1e-9 and 0.43 < com[2] / robot.summary().height < 0.6


def _mj_data(robot, q, v=None):
    d = mujoco.MjData(robot.mj_model)
    robot.to_mujoco(q, d, v)
    return d


def test_engines_agree_on_mass_com_mass_matrix_and_inverse_dynamics(any_robot):
    robot = any_robot
    rng = np.random.default_rng(1)
    m = robot.mj_model
    assert m.body_mass.sum() == pytest.approx(robot.mass, abs=1e-9)
    model, data = robot.model, robot.model.createData()
    for _ in range(10):
        q, v, a = random_state(robot, rng)
        d = _mj_data(robot, q, v)
        mujoco.mj_forward(m, d)
        assert np.allclose(d.subtree_com[1], pin.centerOfMass(model, data, q), atol=1e-9)
        # Kinetic energy is frame-independent: M_pin = T^T M_mj T with v_mj = T v_pin.
        m_mj = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, m_mj)
        t = np.column_stack([robot.v_to_mujoco(q, e) for e in np.eye(robot.nv)])
        assert np.allclose(t.T @ m_mj @ t, pin.crba(model, data, q), atol=1e-9)
        d.qacc[:] = robot.a_to_mujoco(q, v, a)  # after mj_forward, which overwrites qacc
        mujoco.mj_inverse(m, d)
        tau_pin = pin.rnea(model, data, q, v, a)
        assert np.allclose(robot.tau_from_mujoco(q, d.qfrc_inverse), tau_pin, atol=1e-9)


def test_conversions_round_trip(any_robot):
    robot = any_robot
    rng = np.random.default_rng(2)
    q, v, a = random_state(robot, rng)
    assert np.allclose(robot.q_from_mujoco(robot.q_to_mujoco(q)), q, atol=1e-15)
    qvel = robot.v_to_mujoco(q, v)
    assert np.allclose(robot.v_from_mujoco(q, qvel), v, atol=1e-12)
    assert np.allclose(robot.a_from_mujoco(q, qvel, robot.a_to_mujoco(q, v, a)), a, atol=1e-12)
    tau = rng.normal(size=robot.nv)
    assert np.allclose(robot.tau_from_mujoco(q, robot.tau_to_mujoco(q, tau)), tau, atol=1e-12)
    # MuJoCo's free-joint linear velocity is world-frame: the base moving along its own x axis
    # while rotated 90 deg about z moves along world y.
    q90 = robot.neutral()
    q90[3:7] = [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]  # xyzw
    vx = np.zeros(robot.nv)
    vx[0] = 1.0
    assert np.allclose(robot.v_to_mujoco(q90, vx)[:3], [0.0, 1.0, 0.0], atol=1e-12)
    assert np.allclose(robot.q_to_mujoco(q90)[3:7], [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)])


def test_mujoco_kinematics_of_sites_match_pinocchio(any_robot):
    robot = any_robot
    q, _, _ = random_state(robot, np.random.default_rng(3))
    d = _mj_data(robot, q)
    mujoco.mj_kinematics(robot.mj_model, d)
    for site in ("l_sole", "r_grasp", "l_sole_c2"):
        sid = mujoco.mj_name2id(robot.mj_model, mujoco.mjtObj.mjOBJ_SITE, site)
        m = robot.frame_placement(q, site)
        assert np.allclose(d.site_xpos[sid], m.translation, atol=1e-12)
        assert np.allclose(d.site_xmat[sid].reshape(3, 3), m.rotation, atol=1e-12)


@pytest.mark.parametrize(
    ("q", "message"),
    [
        (np.zeros(36), r"q: expected shape \(37,\), got \(36,\)"),
        (np.full(37, np.nan), r"q: non-finite entries at indices \[0, 1"),
        ("abc", "q: not a numeric vector"),
        (np.zeros(37), r"base quaternion q\[3:7\] is zero"),
    ],
)
def test_bad_configurations_are_refused_by_name(robot, q, message):
    with pytest.raises(ConfigurationError, match=message):
        robot.com(q)


def test_unknown_names_raise_frame_errors(robot):
    with pytest.raises(FrameError, match="unknown frame 'l_soel'.*'l_sole'"):
        robot.frame_id("l_soel")
    with pytest.raises(FrameError, match="unknown joint 'KNEE'"):
        robot.joint_index("KNEE")
    with pytest.raises(FrameError, match="unknown contact 'tail'"):
        robot.contact_spec("tail")
    with pytest.raises(FrameError, match="unknown joint group 'wings'"):
        robot.joint_indices("wings")
    with pytest.raises(FrameError, match="unknown posture 'yoga'"):
        robot.posture("yoga")


def _write_config(tmp_path, **changes):
    raw = yaml.safe_load((builtin_config_dir() / "hrp2.yaml").read_text())
    raw["model"] = str(builtin_config_dir() / "hrp2.xml")
    for key, value in changes.items():
        if value is None:
            raw.pop(key)
        else:
            raw[key] = value
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def test_bad_robot_descriptions_name_the_culprit(tmp_path):
    with pytest.raises(ConfigError, match="unknown robot 'hrp3'"):
        Robot.load("hrp3")
    with pytest.raises(ConfigError, match=r"robot.yaml: model: file not found: .*missing.xml, got 'missing.xml'$"):
        Robot.load(_write_config(tmp_path, model="missing.xml"))
    with pytest.raises(ConfigError, match=r"robot.yaml: format: must be 1, got 7$"):
        Robot.load(_write_config(tmp_path, format=7))
    allowed = r"allowed keys: \[.*'postures', 'velocity_limits'\]"
    with pytest.raises(ConfigError, match=rf"robot.yaml: colour: unknown key; {allowed}, got 'red'$"):
        Robot.load(_write_config(tmp_path, colour="red"))
    bad_contact = {"left_foot": {"type": "foot", "frame": "l_soel", "corners": ["a", "b", "c"], "friction": 0.5}}
    with pytest.raises(ConfigError, match=r"robot.yaml: contacts.left_foot.frame: no such site .*got 'l_soel'$"):
        Robot.load(_write_config(tmp_path, contacts=bad_contact, postures={}))
    with pytest.raises(ConfigError, match=r"robot.yaml: contacts.left_foot.friction: must be a number > 0, got -0.5$"):
        Robot.load(_write_config(tmp_path, contacts={"left_foot": dict(bad_contact["left_foot"], friction=-0.5)}))
    with pytest.raises(ConfigError, match=r"joint_groups.legs: unknown joint 'KNEE'"):
        Robot.load(
            _write_config(
                tmp_path,
                joint_groups={"legs": ["KNEE"]},
                velocity_limits={"default": 1.0},
                postures={},
                joint_roles=None,
            )
        )
    (tmp_path / "broken.yaml").write_text("format: [1\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        Robot.load(tmp_path / "broken.yaml")


def test_malformed_mjcf_is_a_model_error(tmp_path):
    xml = tmp_path / "bad.xml"
    xml.write_text("<mujoco><worldbody><body name='b'><joint type='hinge'/></worldbody></mujoco>")
    raw = yaml.safe_load((builtin_config_dir() / "hrp2.yaml").read_text())
    raw["model"] = "bad.xml"
    (tmp_path / "r.yaml").write_text(yaml.safe_dump(raw))
    with pytest.raises(ModelError, match="bad.xml: (Pinocchio|MuJoCo) cannot load"):
        Robot.load(tmp_path / "r.yaml")


def test_model_hash_changes_with_the_model(tmp_path):
    a = Robot.load("hrp2")
    xml = (builtin_config_dir() / "hrp2.xml").read_text().replace('mass="14.8"', 'mass="15.8"')
    assert 'mass="15.8"' in xml
    (tmp_path / "hrp2.xml").write_text(xml)
    raw = yaml.safe_load((builtin_config_dir() / "hrp2.yaml").read_text())
    (tmp_path / "hrp2.yaml").write_text(yaml.safe_dump(raw))
    b = Robot.load(tmp_path / "hrp2.yaml")
    assert b.mass == pytest.approx(a.mass + 1.0)
    assert a.model_hash != b.model_hash and a.model_hash == Robot.load("hrp2").model_hash


def test_cli_prints_the_summary(capsys):
    from natmo.cli import main

    assert main(["robot"]) == 0
    out = capsys.readouterr().out
    assert "mass 58.00 kg" in out and "30 joints" in out and "left_foot -> l_sole" in out
    assert main(["robot", "--robot", "nope"]) == 2
    assert "unknown robot 'nope'" in capsys.readouterr().err


def test_joint_roles_name_the_robots_joints(robot, tmp_path):
    from natmo.robot.roles import joint_body_frame, resolve_roles, role_joint

    assert role_joint(robot, "waist_yaw") == "CHEST_JOINT0" and role_joint(robot, "left_knee") == "LLEG_JOINT3"
    assert resolve_roles(robot, ["com_z", "right_elbow", "RARM_JOINT0"]) == ("com_z", "RARM_JOINT3", "RARM_JOINT0")
    assert joint_body_frame(robot, role_joint(robot, "left_shoulder_pitch")) == "LARM_JOINT0_link"
    with pytest.raises(ConfigError, match=r"hrp2.yaml: joint_roles: no joint has the role 'tail_wag'"):
        role_joint(robot, "tail_wag")
    with pytest.raises(ConfigError, match=r"joint_roles.left_knee: not a joint listed in joint_groups, got 'KNEE'"):
        Robot.load(_write_config(tmp_path, joint_roles={"left_knee": "KNEE"}))
    without = Robot.load(_write_config(tmp_path, joint_roles=None))
    with pytest.raises(ConfigError, match=r"no joint has the role 'waist_yaw'; declared roles: \[\]"):
        role_joint(without, "waist_yaw")


@pytest.mark.parametrize("name", ROBOTS)
def test_the_generator_reproduces_the_shipped_models(name):
    import subprocess
    import sys
    from pathlib import Path

    tool = Path(__file__).resolve().parents[1] / "tools" / "make_hrp2_mjcf.py"
    args = [] if name == "hrp2" else ["--scale", "0.85", "--name", name]
    out = subprocess.run([sys.executable, str(tool), *args], capture_output=True, text=True, check=True).stdout
    assert out == (builtin_config_dir() / f"{name}.xml").read_text()
