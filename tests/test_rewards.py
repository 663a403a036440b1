"""Rewards where progress and success dominate, reference-state initialization from Plans, the imitation reward.

The planned Plans here are the demo's flat course (the shipped flat terrain, the library prior, seed
3), shortened to 0.5 m (the low end of the bench's flat family), and a one-rung climb of the shipped
ladder (seed 3), both with sample budgets (the time limits never bind). (At commit 0c019c6 the 1 m
course's Plans, seeds 0-5, fall in MuJoCo in their third stride, step 6: not a reward matter.)
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from natmo.envs import validate
from natmo.envs.config import SimulatorConfig
from natmo.envs.flat import FlatWalkEnv
from natmo.envs.ladder import LadderClimbEnv
from natmo.envs.reference import PlanReference
from natmo.envs.rewards import IMITATION_TERMS, ImitationWeights, ProgressReward, Ratchet, imitation_terms
from natmo.errors import ConfigError
from natmo.planner import PlannerOptions, load_terrain, plan_sequence
from natmo.primitives.library import PrimitiveLibrary
from natmo.primitives.spec import builtin_specs, load_spec
from natmo.world.terrain import terrain_from_dict


@pytest.fixture(scope="module")
def library(robot, tmp_path_factory):
    """The shipped ladder and walking primitives, built into a fresh folder (as tests/test_provider.py)."""
    lib = PrimitiveLibrary(tmp_path_factory.mktemp("lib"), robot)
    specs = [load_spec(p, robot=robot) for p in builtin_specs() if p.stem.startswith(("ladder_", "walk_"))]
    lib.build(specs)
    return lib.load()


def _plan(robot, library, terrain):
    options = PlannerOptions(max_samples=1500)
    return plan_sequence(
        terrain, robot=robot, sampler="primitive", library=library, seed=3, time_limit=600.0, total_time=3000.0,
        options=options,
    )  # fmt: skip


def _with_goal(name: str, goal: dict):
    terrain = load_terrain(name, seed=3)
    src = dict(terrain.source)
    src["goal"] = {**src["goal"], **goal} if name == "flat" else goal
    return terrain_from_dict({**terrain.to_dict(), "source": src})


@pytest.fixture(scope="module")
def flat_plan(robot, library):
    return _plan(robot, library, _with_goal("flat", {"distance": 0.5}))


@pytest.fixture(scope="module")
def climb_plan(robot, library):
    return _plan(robot, library, _with_goal("ladder", {"climb_rungs": 1}))


def _zero_action_return(env, n: int) -> tuple[float, int, dict]:
    env.reset(seed=3)
    total, sums = 0.0, {}
    a = np.zeros(env.action_space.shape, dtype=np.float32)
    for k in range(n):
        _, r, term, trunc, info = env.step(a)
        total += r
        for key, value in info.items():
            if key.startswith("reward_"):
                sums[key] = sums.get(key, 0.0) + value
        if term or trunc:
            return total, k + 1, sums
    return total, n, sums


@pytest.mark.parametrize(("which", "cls"), [("flat_plan", FlatWalkEnv), ("climb_plan", LadderClimbEnv)])
def test_standing_still_earns_under_a_tenth_of_the_validated_plans_return(robot, request, which, cls):
    plan = request.getfixturevalue(which)
    report = validate(plan, robot=robot, print_report=False)
    assert report.success, report.failures
    assert report.reward_ended == "success" and report.reward_steps > 10
    assert report.reward["reward_success"] == pytest.approx(100.0)
    assert report.reward_return == pytest.approx(sum(report.reward.values()))
    env = cls(robot=robot, terrain=plan.terrain_object())
    n = max(1000, report.reward_steps)  # equal or longer than the scored run
    zero, steps, terms = _zero_action_return(env, n)
    env.close()
    assert steps == n and terms["reward_fall"] == 0.0  # it stands the whole episode
    assert report.reward_return > 0
    assert zero < 0.1 * report.reward_return, (zero, report.reward_return, report.reward, terms)


def test_the_ratchet_pays_only_for_new_best_progress():
    r = Ratchet.start(0.0)
    assert r.update(0.1) == (pytest.approx(0.1), pytest.approx(0.1))
    assert r.update(0.0) == (0.0, pytest.approx(-0.1))  # falling back earns nothing (and costs nothing here)
    assert r.update(0.1)[0] == 0.0  # regaining the old best earns nothing either: swaying pays nothing
    assert r.update(0.25)[0] == pytest.approx(0.15) and r.best == pytest.approx(0.25)


def test_zero_action_is_a_stall_every_step_and_the_delta_form_is_still_there(robot):
    env = FlatWalkEnv(robot=robot, simulator=SimulatorConfig(reset_noise_scale=0.0))
    env.reset(seed=0)
    _, r, _, _, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    assert info["reward_stall"] == -env.stall_penalty  # settling: less progress than the least rate
    assert 0.0 <= info["reward_progress"] <= env.progress_weight * env.min_progress_rate
    assert info["reward_alive"] == 0.0 and r < 0
    delta = FlatWalkEnv(robot=robot, progress_reward=ProgressReward("delta", stall_penalty=0.0), alive_reward=1.0)
    delta.reset(seed=0)
    _, _, _, _, info = delta.step(np.zeros(delta.action_space.shape, dtype=np.float32))
    assert info["reward_alive"] == 1.0 and info["reward_stall"] == 0.0
    for bad in ({"progress_reward": "best"}, {"progress_reward": 1}, {"reward": "mimic"}, {"reference_phase": 2}):
        with pytest.raises(ConfigError):
            FlatWalkEnv(robot=robot, **bad)
    with pytest.raises(ConfigError, match="stall_penalty must be a finite number >= 0, got -1.0"):
        ProgressReward(stall_penalty=-1.0)
    assert ProgressReward.of("delta") == ProgressReward("delta") and delta.progress_reward.stall_penalty == 0.0


def _joint_error(env, q_ref) -> float:
    return float(np.max(np.abs(env.state()[0] - q_ref)))


@pytest.mark.parametrize("phase", [0.0, 0.37, 0.8, 1.0])
def test_reference_state_init_puts_the_robot_where_the_plan_says(robot, climb_plan, phase):
    env = LadderClimbEnv(robot=robot)
    ref = PlanReference(climb_plan, robot)
    t = phase * ref.duration
    env.reset(seed=11, options={"plan": climb_plan, "phase": phase})
    q_ref, v_ref = ref.state(t)
    q, v = env.state()
    assert _joint_error(env, q_ref) < 1e-6
    assert np.max(np.abs(v - v_ref)) < 1e-6
    assert env.terrain.fingerprint == climb_plan.terrain_object().fingerprint  # the Plan's own rungs
    held = ref.held(t)
    assert env.grasped() == {h: h in held for h in env.grasps}  # the Plan's held hands are welded
    assert env.reference_time() == pytest.approx(t)
    env.close()


def test_reference_state_init_from_a_plan_file_and_bad_options(robot, flat_plan, tmp_path):
    path = flat_plan.save(tmp_path / "flat.json")
    env = FlatWalkEnv(robot=robot)
    ref = PlanReference(flat_plan, robot)
    env.reset(options={"plan": str(path), "phase": 0.5})
    assert _joint_error(env, ref.state(0.5 * ref.duration)[0]) < 1e-6
    with pytest.raises(ConfigError, match="phase"):
        env.reset(options={"plan": flat_plan, "phase": 1.5})
    with pytest.raises(ConfigError, match="needs a plan"):
        env.reset(options={"phase": 0.5})
    with pytest.raises(ConfigError, match="not both"):
        env.reset(options={"plan": flat_plan, "q": ref.state(0.0)[0]})
    ladder = LadderClimbEnv(robot=robot)
    with pytest.raises(ConfigError, match="terrain"):
        ladder.reset(options={"plan": flat_plan})
    env.close()
    ladder.close()


def _imitation_sum(env) -> float:
    return sum(env.reward_terms().terms[k] for k in IMITATION_TERMS)


def test_the_imitation_reward_is_largest_on_the_plan(robot, climb_plan):
    weights = ImitationWeights()
    env = LadderClimbEnv(robot=robot, reward="imitation", reference_plan=climb_plan, reference_phase=0.4)
    env.reset(seed=0)
    on_plan = _imitation_sum(env)
    assert on_plan == pytest.approx(weights.maximum, rel=1e-4)  # exactly on the Plan (frames: its own samples)
    assert "reward_progress" not in env.reward_terms().terms
    q, v = env.state()
    off = q.copy()
    off[7:] += 0.1  # every joint 0.1 rad off
    env.robot.to_mujoco(off, env.data, v)
    mujoco.mj_forward(env.model, env.data)
    assert _imitation_sum(env) < on_plan - 0.1
    # driven by a zero action (the posture held, not the Plan's motion), it earns less per step
    env.reset(seed=0)
    rewards = []
    for _ in range(50):
        _, _, term, _, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        rewards.append(sum(info[k] for k in IMITATION_TERMS))
        if term:
            break
    assert len(rewards) > 5 and max(rewards[5:]) < on_plan - 1e-3
    with pytest.raises(ConfigError, match="imitation"):
        LadderClimbEnv(robot=robot, reward="imitation").reset(seed=0)
    env.close()


def test_imitation_terms_are_their_weights_at_zero_error(robot, q_half):
    w = ImitationWeights(joints=1.0, velocity=0.5, base=0.25, contacts=0.125)
    v = np.zeros(robot.nv)
    top = imitation_terms(q_half, v, q_half, v, [0.0, 0.0], 1.0, w)
    assert sum(top.values()) == pytest.approx(w.maximum)
    turned = q_half.copy()
    turned[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.0, 0.0, 0.3)).coeffs()
    lower = imitation_terms(turned, v, q_half, v, [0.02], 0.5, w)
    assert lower["reward_imitation_base"] < w.base and lower["reward_imitation_contacts"] < 0.5 * w.contacts


def test_the_rung_climb_rsi_env_starts_on_the_plan_in_its_first_half(robot, climb_plan):
    from gymnasium.utils.env_checker import check_env

    from natmo.rl.envs import make_rung_climb

    env = make_rung_climb(plan=climb_plan, robot=robot)
    ref = PlanReference(climb_plan, robot)
    times = []
    for seed in range(5):
        env.reset(seed=seed)
        t = env.reference_time()
        times.append(t)
        assert 0.0 <= t <= 0.5 * ref.duration
        assert _joint_error(env, ref.state(t)[0]) < 1e-6
    assert len(set(times)) == 5  # drawn from the env's np_random
    env.reset(seed=2)
    again = env.reference_time()
    env.reset(seed=2)
    assert env.reference_time() == again  # and seeded
    check_env(env, skip_render_check=True)
    for bad in ((0.6, 0.2), (0.0, 1.5), "all", (0.1,)):
        with pytest.raises(ConfigError, match="reference_phase"):
            LadderClimbEnv(robot=robot, reference_phase=bad)
    env.close()


def _goal_stance_phase(plan, robot) -> float:
    """A phase of the Plan inside the first ``remove`` step that starts with both soles on the goal
    rung and both hands grasping (every goal contact in place, none moving), else its end where
    the Plan ends in that stance (its last move a foot's onto the goal rung)."""
    ref = PlanReference(plan, robot)
    goal = f"rung {plan.terrain_object().climb_rungs - 1}"
    surfaces = {}
    for k, step in enumerate(plan.steps):
        feet_up = all(surfaces.get(f) == goal for f in ("left_foot", "right_foot"))
        if step.change.kind == "remove" and feet_up and {"left_hand", "right_hand"} <= set(surfaces):
            return (ref.starts[k] + 0.5 * step.duration) / ref.duration
        if step.change.kind == "add":
            surfaces[step.change.name] = step.change.target
        else:
            surfaces.pop(step.change.name, None)
    if all(surfaces.get(f) == goal for f in ("left_foot", "right_foot")) and {"left_hand", "right_hand"} <= set(
        surfaces
    ):
        return 1.0
    raise AssertionError("the Plan never holds the goal stance")


@pytest.mark.parametrize("hold", [0.0, 0.5])
def test_success_counts_once_the_goal_stance_has_held(robot, climb_plan, hold):
    env = LadderClimbEnv(robot=robot, terrain=climb_plan.terrain_object(), success_hold=hold)
    # both soles on the goal rung, the hands welded (a phase of the Plan, whatever its order of moves)
    env.reset(options={"plan": climb_plan, "phase": _goal_stance_phase(climb_plan, robot)})
    first = None
    for k in range(40):  # the Plan's posture held by the position actuators, 0.02 s per call
        env.step_physics(env.frame_skip)
        out = env.reward_terms()
        assert out.fall is None
        if out.success and first is None:
            first = k
    assert first is not None
    if hold == 0.0:
        assert first <= 3
    else:
        assert 0.5 / env.dt - 1 <= first <= 0.5 / env.dt + 4  # not before the stance held 0.5 s
    env.close()
