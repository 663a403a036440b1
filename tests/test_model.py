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


def test_half_sitting_puts_soles_flat_on_the_ground(robot, q_half):
    for frame in ("l_sole", "r_sole"):
        m = robot.frame_placement(q_half, frame)
        assert m.translation[2] == pytest.approx(0.0, abs=1e-12)
        assert np.allclose(m.rotation, np.eye(3), atol=1e-12)
    com = robot.com(q_half)
    assert abs(com[1]) < 1e-9 and 0.6 < com[2] < 0.9


def _mj_data(robot, q, v=None):
    d = mujoco.MjData(robot.mj_model)
    robot.to_mujoco(q, d, v)
    return d


def test_engines_agree_on_mass_com_mass_matrix_and_inverse_dynamics(robot):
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


def test_conversions_round_trip(robot):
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


def test_mujoco_kinematics_of_sites_match_pinocchio(robot):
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
    with pytest.raises(FrameError, match="unknown frame 'l_soel'"):
        Robot.load(_write_config(tmp_path, contacts=bad_contact, postures={}))
    with pytest.raises(ConfigError, match=r"robot.yaml: contacts.left_foot.friction: must be a number > 0, got -0.5$"):
        Robot.load(_write_config(tmp_path, contacts={"left_foot": dict(bad_contact["left_foot"], friction=-0.5)}))
    with pytest.raises(ConfigError, match=r"joint_groups.legs: unknown joint 'KNEE'"):
        Robot.load(
            _write_config(tmp_path, joint_groups={"legs": ["KNEE"]}, velocity_limits={"default": 1.0}, postures={})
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
