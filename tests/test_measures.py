"""The measures (natmo.world.measures), each on a hand-made motion with a known answer, and where they are used."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from natmo.errors import ConfigurationError
from natmo.robot import ContactDynamics, Stance
from natmo.world.measures import (
    MEASURES,
    Motion,
    MotionRecorder,
    base_tilt_deg,
    executed,
    grasp_load,
    measure,
    plan_measures,
    torque_integral,
    trapezoid,
)
from natmo.world.plan import ContactChange, Plan, PlanStep

FEET = ["left_foot", "right_foot"]


def _standing_plan(robot, terrain, q, times) -> Plan:
    """One step standing still at q (both feet), ending by 'adding' the right foot where it is."""
    feet = Stance.from_configuration(robot, q, FEET)
    path = np.repeat(q[None, :], len(times), axis=0)
    change = ContactChange("add", "right_foot", feet["right_foot"].pose, "ground")
    step = PlanStep({c.name: c.pose for c in feet.contacts}, change, path, np.asarray(times, float))
    return Plan(robot.model_hash, terrain.to_dict(), [step], sampler="hand-made", seed=None, robot=robot.config.name)


def _with_base_rotation(q, rotation: np.ndarray) -> np.ndarray:
    q = q.copy()
    q[3:7] = pin.Quaternion(rotation).coeffs()  # x, y, z, w
    return q


def _inertia_about_com(robot, q) -> np.ndarray:
    """The whole robot's rotational inertia about its CoM, world axes, summed link by link (parallel axes)."""
    model, data = robot.model, robot.model.createData()
    pin.forwardKinematics(model, data, q)
    parts = []
    for i in range(1, model.njoints):
        inertia, placement = model.inertias[i], data.oMi[i]
        rot = placement.rotation
        parts.append((inertia.mass, placement.act(inertia.lever), rot @ inertia.inertia @ rot.T))
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    total = np.zeros((3, 3))
    for m, c, inertia in parts:
        r = c - com
        total += inertia + m * (r @ r * np.eye(3) - np.outer(r, r))
    return total


# ---------------------------------------------------------------------------------------- known answers
def test_standing_still_planned(robot, q_half, flat):
    """Travel 0, |L| 0, tilt 0, grasp load 0, and the torque integral = static torque squared x duration."""
    times = np.linspace(0.0, 2.0, 51)
    m = plan_measures(_standing_plan(robot, flat, q_half, times), robot)
    z = np.zeros(robot.nv)
    tau = ContactDynamics(robot, Stance.from_configuration(robot, q_half, FEET)).inverse_dynamics(q_half, z, z).tau
    assert float(tau @ tau) > 100.0  # half sitting holds its weight on bent knees
    assert m["torque_integral"] == pytest.approx(float(tau @ tau) * 2.0, rel=1e-9)  # a rectangle rule gives 2.04x
    for k in ("joint_travel_arms", "joint_travel_legs", "joint_travel_torso", "still_limb_travel"):
        assert m[k] == 0.0, k
    assert m["ang_mom_peak"] == pytest.approx(0.0, abs=1e-12) and m["ang_mom_mean"] == pytest.approx(0.0, abs=1e-12)
    assert m["base_tilt_max"] == pytest.approx(0.0, abs=1e-6) and m["grasp_load_peak"] == 0.0
    assert set(m) == set(MEASURES)


@pytest.mark.parametrize(
    ("rpy_deg", "tilt"),
    [((12.0, 0.0, 0.0), 12.0), ((0.0, -25.0, 0.0), 25.0), ((0.0, 0.0, 70.0), 0.0), ((0.0, 30.0, 90.0), 30.0)],
)
def test_a_base_rotated_by_a_known_angle_tilts_by_it(robot, q_half, rpy_deg, tilt):
    q = _with_base_rotation(q_half, pin.rpy.rpyToMatrix(*np.radians(rpy_deg)))
    assert base_tilt_deg(q)[0] == pytest.approx(tilt, abs=1e-9)  # a yaw does not tilt
    path = np.array([q_half, q, q_half])
    m = measure(robot, Motion(np.array([0.0, 1.0, 2.0]), path, v=np.zeros((3, robot.nv))))
    assert m["base_tilt_max"] == pytest.approx(tilt, abs=1e-9)


def test_one_joint_moved_by_a_known_amount(robot, q_half):
    knee = 7 + robot.joint_index(robot.config.joint_roles["right_knee"])
    path = np.repeat(q_half[None, :], 4, axis=0)
    path[:, knee] += [0.0, 0.3, 0.1, 0.1]  # out 0.3, back 0.2: travel 0.5 rad
    motion = Motion(np.arange(4.0), path, v=np.zeros((4, robot.nv)), moving="left_hand")
    m = measure(robot, motion)
    assert m["joint_travel_legs"] == pytest.approx(0.5)
    assert m["joint_travel_arms"] == 0.0 and m["joint_travel_torso"] == 0.0
    assert m["still_limb_travel"] == pytest.approx(0.5)  # the right leg keeps its contact while a hand moves
    moving_leg = measure(robot, Motion(motion.times, path, v=motion.v, moving="right_foot"))
    assert moving_leg["still_limb_travel"] == 0.0  # ... but not while its own foot steps
    assert math.isnan(measure(robot, Motion(motion.times, path, v=motion.v))["still_limb_travel"])  # no change stated


def test_a_constant_spin_has_constant_angular_momentum(robot, q_half):
    """Turning on the spot about the vertical at 0.5 rad/s: |L| = |I_G w| at every sample, so peak = mean."""
    omega, times = 0.5, np.linspace(0.0, 2.0, 21)
    q = np.array([_with_base_rotation(q_half, pin.rpy.rpyToMatrix(0.0, 0.0, omega * t)) for t in times])
    v = np.zeros((len(times), robot.nv))
    v[:, 5] = omega  # base angular velocity, base frame (upright: about the world's vertical)
    m = measure(robot, Motion(times, q, v))
    expected = np.linalg.norm(_inertia_about_com(robot, q_half) @ [0.0, 0.0, omega])
    assert expected > 0.3  # I_zz of a 58 kg humanoid ~ 1.5 kg m^2
    assert m["ang_mom_peak"] == pytest.approx(expected, rel=1e-9)
    assert m["ang_mom_mean"] == pytest.approx(m["ang_mom_peak"], rel=1e-9)
    ramp = v * (times / times[-1])[:, None]  # spinning up linearly: |L| linear in time, mean = peak / 2
    r = measure(robot, Motion(times, q, ramp))
    assert r["ang_mom_peak"] == pytest.approx(expected, rel=1e-9)
    assert r["ang_mom_mean"] == pytest.approx(expected / 2, rel=1e-9)


def test_the_torque_integral_is_the_trapezoid_rule(robot):
    tau = np.zeros((3, robot.n_joints))
    tau[:, 4] = [1.0, 2.0, 0.0]  # tau^T tau = 1, 4, 0 at t = 0, 1, 3
    assert torque_integral([0.0, 1.0, 3.0], tau) == pytest.approx(2.5 + 4.0)
    tau[1, :] = np.nan  # unknown there: left out, the neighbours joined
    assert torque_integral([0.0, 1.0, 3.0], tau) == pytest.approx(1.5)
    assert trapezoid([7.0], [0.0]) == 0.0


def test_grasp_load_is_the_largest_wrench_component_over_its_bound(robot):
    spec = robot.contact_spec("right_hand")
    w = np.zeros(6)
    w[0], w[4] = 0.3 * spec.force_limit[0], 0.6 * spec.moment_limit[1]
    assert grasp_load(robot, {"right_hand": w, "left_foot": np.full(6, 1e4)}) == pytest.approx(0.6)  # feet ignored
    assert grasp_load(robot, {"left_foot": np.full(6, 1e4)}) == 0.0


def test_a_motion_cut_into_steps_measures_as_the_whole(robot, q_half):
    """The recorder's segments share their boundary sample: no interval is lost between two steps."""
    rng = np.random.default_rng(0)
    rec, n = MotionRecorder(), 9
    q = np.repeat(q_half[None, :], n, axis=0)
    q[:, 7:] += np.cumsum(rng.normal(scale=0.01, size=(n, robot.n_joints)), axis=0)
    v, tau = rng.normal(scale=0.1, size=(n, robot.nv)), rng.normal(scale=10.0, size=(n, robot.n_joints))
    for k in range(n):
        rec.append(0.1 * k, q[k], v[k], tau[k], 0.0)
        if k == 4:
            rec.cut("left_foot")
    rec.cut("left_foot")
    whole = measure(robot, Motion(0.1 * np.arange(n), q, v, tau, "left_foot", np.zeros(n)))
    assert [len(m.times) for m in rec.motions] == [5, 5]
    assert measure(robot, rec.motions) == pytest.approx(whole, rel=1e-12, nan_ok=True)  # in place: no per-metre


def test_the_measures_per_distance_walked(robot, q_half):
    """The base 2 m further in 2 s; one joint at 1 rad/s under 10 N m (10 W), another braking (-5 W: not
    positive work): torque per metre, cost of transport and pace by hand."""
    times = np.array([0.0, 1.0, 2.0])
    q = np.repeat(q_half[None, :], 3, axis=0)
    q[:, 0] += [0.0, 1.0, 2.0]
    v, tau = np.zeros((3, robot.nv)), np.zeros((3, robot.n_joints))
    v[:, 6], tau[:, 0] = 1.0, 10.0
    v[:, 7], tau[:, 1] = 1.0, -5.0
    m = measure(robot, Motion(times, q, v, tau, "left_foot", np.zeros(3)))
    assert m["torque_integral"] == pytest.approx(125.0 * 2.0)
    assert m["torque_per_metre"] == pytest.approx(125.0)
    assert m["cost_of_transport"] == pytest.approx(20.0 / (robot.mass * 9.81 * 2.0))
    assert m["pace"] == pytest.approx(1.0)
    # cut in two steps: the distance is the whole motion's, first sample to last
    halves = [Motion(times[:2], q[:2], v[:2], tau[:2]), Motion(times[1:], q[1:], v[1:], tau[1:])]
    cut = measure(robot, halves)
    assert [cut[k] for k in ("torque_per_metre", "cost_of_transport", "pace")] == pytest.approx(
        [125.0, m["cost_of_transport"], 1.0]
    )


def test_a_malformed_motion_is_refused(robot, q_half):
    with pytest.raises(ConfigurationError, match="tau"):
        measure(robot, Motion(np.zeros(2), np.array([q_half, q_half]), tau=np.zeros((2, 3))))
    with pytest.raises(ConfigurationError, match="times"):
        measure(robot, Motion(np.array([1.0, 0.0]), np.array([q_half, q_half])))


# ---------------------------------------------------------------------------------------- where they are used
def test_the_validator_measures_the_executed_motion_beside_the_planned_one(robot, q_half, flat):
    """Standing 1 s in MuJoCo: the executed torque integral is the static one, the rest near 0."""
    from natmo.envs import validate

    plan = _standing_plan(robot, flat, q_half, np.linspace(0.0, 1.0, 26))
    rep = validate(plan, robot=robot, settle=0.5, print_report=False)
    assert rep.success, rep.failures
    planned, done = rep.planned_measures, rep.measures
    assert planned == pytest.approx(plan_measures(plan, robot), nan_ok=True)  # standing: nothing per metre
    assert math.isnan(planned["torque_per_metre"]) and math.isnan(done["cost_of_transport"]) and done["pace"] < 0.01
    assert done["torque_integral"] == pytest.approx(planned["torque_integral"], rel=0.05)  # the settle is not counted
    assert done["joint_travel_legs"] < 0.05 and done["still_limb_travel"] < 0.05 and done["base_tilt_max"] < 1.0
    assert done["ang_mom_peak"] < 0.2 and done["grasp_load_peak"] == 0.0
    assert "torque_integral" in str(rep) and rep.to_dict()["measures"]["torque_integral"] == done["torque_integral"]


def test_bench_rows_carry_planned_and_executed_columns(robot, q_half, flat, tmp_path):
    from natmo.bench.runner import COLUMNS, validation_figures
    from natmo.metrics import ResultRow

    for m in MEASURES:
        assert m in COLUMNS and executed(m) in COLUMNS
    plan = _standing_plan(robot, flat, q_half, np.linspace(0.0, 0.5, 13))
    row = ResultRow(seed=0, **validation_figures(plan, robot, video=None, out=tmp_path))
    assert row.validated and row.torque_integral_executed > 0 and row.joint_travel_arms_executed < 0.05


def test_rl_episodes_are_measured_alike():
    import gymnasium

    import natmo.envs  # noqa: F401  (registers the environments)
    from natmo.rl.metrics import EpisodeRecorder

    env = gymnasium.make("natmo/FlatWalk-v0")
    try:
        env.reset(seed=0)
        rec = EpisodeRecorder(env.unwrapped)
        rec.reset()
        for _ in range(5):
            env.step(np.zeros(env.action_space.shape, dtype=np.float32))  # hold half sitting
            rec.step()
    finally:
        env.close()
    m = rec.metrics()
    assert set(m) == set(MEASURES) | {executed(k) for k in MEASURES}
    assert math.isnan(m["still_limb_travel"]) and math.isnan(m["grasp_load_peak"])  # no contact plan, no grasp
    assert m["torque_integral"] > 0 and m["base_tilt_max"] < 2.0
    assert all(m[k] == m[executed(k)] or math.isnan(m[k]) for k in MEASURES)
