"""``natmo/LadderReach-v0``: one step of the climb -- reach the next rung with one hand and grasp it.

The full ladder climb (``natmo/LadderClimb-v0``: both feet four rungs up, 32 joint and grasp
commands, 1000 steps) is far out of reach of a model-free policy at a budget of minutes on two
cores. This task is the first motion of a climb, on the same scene, robot, physics and controller:

* start: standing in half sitting at the foot of the (uneven, re-drawn per seed) ladder;
* goal: the reaching hand's grasp weld on rung ``target_rung`` (0-based; default 2, the rung just
  above the hanging hand, 0.85 m nominal) -- the hand must come within the environment's grasp
  tolerance (0.03 m) of the rung's axis with its grasp command on;
* action: only the torso and the reaching arm's joint targets plus that hand's grasp command
  (``(2 + 6 + 1,) = (9,)`` for HRP-2), in the same normalized form as the base environment
  (:mod:`natmo.envs.base`); every other joint holds its nominal target (action 0);
* observation: the base environment's, with two target points: the target rung's centre relative
  to the base, and the nearest point of the rung's axis relative to the reaching hand's grasp frame,
  both in the base frame [m];
* reward: the base terms with progress = minus the distance from the grasp frame to the rung's
  axis [m] (``progress_weight * d(progress)/dt``, ``progress_reward="delta"``: no ratchet) and its
  own defaults (progress weight 2, alive 0.05 per step, success 50, no stall or fall penalty: the
  reward its figures were measured with), so that reaching early beats standing still; plus an
  **approach-speed cost** (``reward_approach``: the grasp frame's speed above a limit that falls
  with the distance to the rung, ``v_lim(d) = approach_speed_floor + approach_speed_gain * d``) and a
  small **closing bonus** (``reward_closing``: the grasp command closed within ``arrival_radius``)
  and a **proximity bonus** per step near the rung (``reward_proximity``; the success step pays it
  for the rest of the episode),
  so that the hand learns to arrive slowly enough for the grasp speed rule, which stays as it is;
* joint targets: low-pass filtered (``target_time_constant``, default 0.2 s) and rate limited
  (``max_target_rate``, default 1 rad/s) between the commanded and the applied targets
  (:class:`TargetFilter`; 0 and ``inf`` turn them off);
* termination: success or a fall (as the base); 150 steps (3 s) per episode.

Registered by importing :mod:`natmo.rl` (``gymnasium.make("natmo/LadderReach-v0")``). Nothing
in ``envs/`` changes: this is a subclass of :class:`natmo.envs.ladder.LadderClimbEnv` and an action
wrapper.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import pinocchio as pin
from gymnasium import spaces

from natmo.envs.base import check_action
from natmo.envs.ladder import LadderClimbEnv
from natmo.envs.rewards import ProgressReward
from natmo.errors import ConfigError
from natmo.planner import PlannerOptions, load_terrain, plan_sequence
from natmo.world.plan import Plan
from natmo.world.terrain import terrain_from_dict

__all__ = [
    "LadderReachEnv",
    "TargetFilter",
    "JointSubsetAction",
    "make_ladder_reach",
    "make_rung_climb",
    "rung_climb_plan",
    "register_rl_envs",
    "REACH_ENV_ID",
    "RUNG_ENV_ID",
]

REACH_ENV_ID = "natmo/LadderReach-v0"
RUNG_ENV_ID = "natmo/RungClimbRSI-v0"
_RUNG_STEPS = 400
_REACH_STEPS = 150
# The reach keeps its own reward (the climb's and the walk's ratchet would change what its figures measure).
_REACH_DEFAULTS = {
    "progress_weight": 2.0,
    "alive_reward": 0.05,
    "success_reward": 50.0,
    "progress_reward": ProgressReward("delta", stall_penalty=0.0),
    "fall_penalty": 0.0,
}
# The approach shaping and target filter of the registered task (the setting its README figures were measured with).
_APPROACH = {
    "approach_speed_weight": 4.0,
    "approach_speed_floor": 0.05,
    "approach_speed_gain": 2.5,
    "closing_reward": 0.05,
    "proximity_reward": 2.0,
    "proximity_radius": 0.1,
    "target_time_constant": 0.2,
    "max_target_rate": 1.0,
}
_ARM_OF_HAND = {"right_hand": "right_arm", "left_hand": "left_arm"}


def _nonnegative(name: str, value: Any, *, allow_inf: bool = False) -> float:
    """``value`` as a float, refused (ConfigError) unless a number >= 0 (finite unless ``allow_inf``)."""
    ok = isinstance(value, int | float) and not isinstance(value, bool) and value >= 0
    if not ok or not (math.isfinite(value) or (allow_inf and value == math.inf)):
        raise ConfigError(f"{name} must be a {'' if allow_inf else 'finite '}number >= 0, got {value!r}")
    return float(value)


class TargetFilter:
    """Joint targets between the policy's command and the actuators: a first-order low-pass filter
    (time constant ``time_constant`` [s]; 0: none) followed by a rate limit (at most ``max_rate``
    [rad/s], i.e. ``max_rate * dt`` per step, per joint; ``inf``: none). With both off the applied
    targets are the commanded ones. A slam (one big jump of the command) then moves the targets
    gradually, and exploration noise on the command is smoothed.

    Args:
        dt: The environment step [s].
        time_constant: Low-pass time constant [s] (each step moves ``1 - exp(-dt / time_constant)``
            of the way to the command).
        max_rate: Largest target speed [rad/s].
    """

    def __init__(self, dt: float, *, time_constant: float = 0.0, max_rate: float = math.inf):
        self.dt = float(dt)
        self.time_constant = _nonnegative("target_time_constant", time_constant)
        self.max_rate = _nonnegative("max_target_rate", max_rate, allow_inf=True)
        if self.max_rate == 0:
            raise ConfigError("max_target_rate must be > 0 (inf: no limit), got 0")
        self.alpha = 1.0 - math.exp(-self.dt / self.time_constant) if self.time_constant > 0 else 1.0
        self.targets: np.ndarray | None = None

    @property
    def active(self) -> bool:
        """Whether the filter changes anything."""
        return self.alpha < 1.0 or math.isfinite(self.max_rate)

    def reset(self, targets: np.ndarray) -> None:
        """Start from the targets the actuators hold now [rad]."""
        self.targets = np.array(targets, dtype=float)

    def __call__(self, commanded: np.ndarray) -> np.ndarray:
        """The applied targets [rad] for this step's ``commanded`` ones (advances the filter)."""
        commanded = np.asarray(commanded, dtype=float)
        if self.targets is None or not self.active:
            self.targets = commanded.copy()
            return commanded
        step = self.alpha * (commanded - self.targets)
        if math.isfinite(self.max_rate):
            limit = self.max_rate * self.dt
            step = np.clip(step, -limit, limit)
        self.targets = self.targets + step
        return self.targets.copy()


class LadderReachEnv(LadderClimbEnv):
    """Reach rung ``target_rung`` with ``hand`` and grasp it (full 32-command action; see
    :func:`make_ladder_reach` for the registered task with the arm-and-torso action).

    Args:
        hand: The reaching hand (``"right_hand"`` or ``"left_hand"``).
        target_rung: 0-based index of the rung to grasp.
        arrival_speed_weight: Cost per m/s of the grasp frame's speed over the env's ``grasp_speed``
            while it is within ``arrival_radius`` [m] of the rung's axis (``info["reward_arrival"]``):
            the grasp speed rule refuses a hand that arrives fast, and this term says so. Default 0
            (off): measured at 1, PPO learns to stop the hand just outside ``arrival_radius``
            (the documentation's *RL baseline* page, ``docs/rl.md``).
        arrival_radius: Where the arrival cost and the closing bonus apply [m].
        approach_speed_weight: Cost per m/s of the grasp frame's speed over the approach limit
            ``v_lim(d) = approach_speed_floor + approach_speed_gain * d``, ``d`` the distance to the
            rung's axis (``info["reward_approach"]``): the limit falls smoothly to the floor at the
            rung, so there is no radius to stop short of; above 2 (the progress weight) a motion
            faster than the limit costs more than its progress earns. 0: off.
        approach_speed_floor: ``v_lim`` at the rung's axis [m/s] (default 0.05, half the grasp
            speed rule's 0.1 m/s, so that a hand that follows the limit is slow enough within the
            grasp tolerance).
        approach_speed_gain: The slope of ``v_lim`` [1/s] (a hand that follows the limit closes the
            distance exponentially, time constant ``1 / gain``).
        closing_reward: Bonus per step while the reaching hand's grasp command is closed within
            ``arrival_radius`` of the rung's axis (``info["reward_closing"]``), whether or not the
            grasp attaches: it keeps the command closed where a slow hand grasps. 0: off.
        proximity_reward: Bonus per step for the grasp frame near the rung's axis,
            ``proximity_reward * max(0, 1 - d / proximity_radius)`` (``info["reward_proximity"]``);
            the success step also pays it for the episode's remaining steps (``episode_time``), so
            that hovering at the rung never beats grasping it. Unlike the progress term (paid once
            per metre), it pays every step: a hand that comes closer while slowing down earns more
            per step than the approach cost charges for the policy's exploration noise there. 0: off.
        proximity_radius: Where the proximity bonus starts [m].
        episode_time: The episode's length [s] (the registration's 150 steps of 0.02 s), for the
            success step's proximity bonus.
        target_time_constant: Low-pass filter of the joint targets [s] (:class:`TargetFilter`; 0: none).
        max_target_rate: Rate limit of the joint targets [rad/s] (:class:`TargetFilter`; inf: none).
        **kwargs: As :class:`~natmo.envs.ladder.LadderClimbEnv` (``n_target_rungs`` is fixed to 2,
            the two target points above). Reward weights default to ``progress_weight=2``,
            ``alive_reward=0.05``, ``success_reward=50``, ``progress_reward="delta"``, no stall or fall penalty.
    """

    def __init__(
        self,
        *,
        hand: str = "right_hand",
        target_rung: int = 2,
        arrival_speed_weight: float = 0.0,
        arrival_radius: float = 0.1,
        approach_speed_weight: float = _APPROACH["approach_speed_weight"],
        approach_speed_floor: float = _APPROACH["approach_speed_floor"],
        approach_speed_gain: float = _APPROACH["approach_speed_gain"],
        closing_reward: float = _APPROACH["closing_reward"],
        proximity_reward: float = _APPROACH["proximity_reward"],
        proximity_radius: float = _APPROACH["proximity_radius"],
        episode_time: float = _REACH_STEPS * 0.02,
        target_time_constant: float = _APPROACH["target_time_constant"],
        max_target_rate: float = _APPROACH["max_target_rate"],
        **kwargs: Any,
    ):
        own = {
            "arrival_speed_weight": arrival_speed_weight,
            "arrival_radius": arrival_radius,
            "approach_speed_weight": approach_speed_weight,
            "approach_speed_floor": approach_speed_floor,
            "approach_speed_gain": approach_speed_gain,
            "closing_reward": closing_reward,
            "proximity_reward": proximity_reward,
            "proximity_radius": proximity_radius,
            "episode_time": episode_time,
        }
        for name, value in own.items():
            setattr(self, name, _nonnegative(name, value))
        if self.proximity_radius <= 0:
            raise ConfigError(f"proximity_radius must be > 0, got {proximity_radius!r}")
        self._closing = False
        filter_args = {"time_constant": target_time_constant, "max_rate": max_target_rate}
        TargetFilter(0.02, **filter_args)  # refuses bad values before the scene is built
        if not isinstance(hand, str) or hand not in _ARM_OF_HAND:
            raise ConfigError(f"hand must be one of {sorted(_ARM_OF_HAND)}, got {hand!r}")
        if "n_target_rungs" in kwargs:
            raise ConfigError("LadderReachEnv fixes n_target_rungs (its two target points); do not pass it")
        for key, value in _REACH_DEFAULTS.items():
            kwargs.setdefault(key, value)
        self.hand = hand
        self.target_rung = target_rung
        super().__init__(n_target_rungs=2, **kwargs)
        n_rungs = len(self.terrain.ladder.rungs)
        if not isinstance(target_rung, int) or isinstance(target_rung, bool) or not 0 <= target_rung < n_rungs:
            raise ConfigError(f"target_rung must be an integer in [0, {n_rungs - 1}], got {target_rung!r}")
        args = {k: v for k, v in self.constructor_arguments.items() if k != "n_target_rungs"}
        self.target_filter = TargetFilter(self.dt, **filter_args)
        args.update(own, hand=hand, target_rung=target_rung)
        args.update(target_time_constant=target_time_constant, max_target_rate=max_target_rate)
        self.record_constructor_arguments(args)

    def approach_speed_limit(self, distance: float) -> float:
        """``v_lim(d)`` [m/s]: the grasp frame's speed above which ``reward_approach`` charges."""
        return self.approach_speed_floor + self.approach_speed_gain * float(distance)

    def approach_terms(
        self, distance: float, speed: float, closing: bool, *, success: bool = False, remaining_steps: int = 0
    ) -> dict[str, float]:
        """The reach's own reward terms for the grasp frame at ``distance`` [m] from the rung's axis,
        moving at ``speed`` [m/s], with its grasp command ``closing``: ``reward_arrival``,
        ``reward_approach``, ``reward_closing`` and ``reward_proximity`` (see the constructor's
        arguments; a ``success`` step pays the proximity bonus also for ``remaining_steps``)."""
        near = distance <= self.arrival_radius
        arrival = self.arrival_speed_weight * max(0.0, speed - self.grasp_speed) if near else 0.0
        approach = self.approach_speed_weight * max(0.0, speed - self.approach_speed_limit(distance))
        proximity = self.proximity_reward * max(0.0, 1.0 - distance / self.proximity_radius)
        if success:
            proximity += self.proximity_reward * max(0, int(remaining_steps))
        return {
            "reward_arrival": -arrival,
            "reward_approach": -approach,
            "reward_closing": self.closing_reward if closing and near else 0.0,
            "reward_proximity": proximity,
        }

    def remaining_steps(self) -> int:
        """Environment steps left in the episode (``episode_time`` less the simulated time)."""
        return max(0, int(round((self.episode_time - self.time) / self.dt)))

    def reward_terms(self, torque_cost: float = 0.0):
        """The base terms plus :meth:`approach_terms` (0 on a diverged state)."""
        out = super().reward_terms(torque_cost)
        if out.q is None:
            names = ("reward_arrival", "reward_approach", "reward_closing", "reward_proximity")
            out.terms.update(dict.fromkeys(names, 0.0))
        else:
            distance, speed = self.hand_distance(), self.grasp_speed_of(self.hand)
            out.terms.update(
                self.approach_terms(
                    distance, speed, self._closing, success=out.success, remaining_steps=self.remaining_steps()
                )
            )
        return out

    def set_grasp(self, hand: str, close: bool) -> bool:
        """As the simulator's; records the reaching hand's command for ``reward_closing``."""
        if hand == self.hand:
            self._closing = bool(close)
        return super().set_grasp(hand, close)

    def action_to_targets(self, action: np.ndarray) -> np.ndarray:
        """The commanded joint targets through :attr:`target_filter` (advances it: one call per step)."""
        return self.target_filter(super().action_to_targets(action))

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._closing = False
        out = super().reset(seed=seed, options=options)
        self.target_filter.reset(self.data.ctrl[: self.n_joints])
        return out

    def _nearest_axis_point(self) -> np.ndarray:
        rung = self.terrain.ladder.rungs[self.target_rung]
        p = self.site_position(self.hand)
        c = np.asarray(rung.center, dtype=float)
        half = 0.5 * rung.length
        return c + np.array([0.0, min(max(p[1] - c[1], -half), half), 0.0])

    def hand_distance(self) -> float:
        """Distance from the reaching hand's grasp frame to the target rung's axis segment [m]."""
        return float(np.linalg.norm(self._nearest_axis_point() - self.site_position(self.hand)))

    def _progress(self) -> float:
        return -self.hand_distance()

    def _targets(self, base: pin.SE3) -> np.ndarray:
        rung = np.asarray(self.terrain.ladder.rungs[self.target_rung].center, dtype=float)
        to_rung = base.rotation.T @ (self._nearest_axis_point() - self.site_position(self.hand))
        return np.array([base.actInv(rung), to_rung])

    def _success(self) -> bool:
        if not self.grasped()[self.hand]:
            return False
        return self.nearest_rung(self.hand)[0] == self.terrain.ladder.rungs[self.target_rung].index


class JointSubsetAction(gymnasium.ActionWrapper):
    """Expose only some joint groups and grasp commands of a natmo humanoid environment.

    The wrapped environment's action is the full normalized command (joint targets, then one grasp
    command per hand); the others are held at 0 (nominal posture; hand open).

    Args:
        env: A natmo :class:`~natmo.envs.base.HumanoidEnv` (possibly wrapped).
        groups: Joint groups of the robot description that the action drives.
        grasps: Hands (grasp contact names) whose grasp command the action carries, after the joints.
    """

    def __init__(self, env: gymnasium.Env, groups: Sequence[str], grasps: Sequence[str] = ()):
        super().__init__(env)
        base = env.unwrapped
        joints = np.concatenate([base.robot.joint_indices(g) for g in groups]).astype(int) if groups else np.zeros(0)
        unknown = [g for g in grasps if g not in base.grasps]
        if unknown:
            raise ConfigError(f"grasps: unknown hand(s) {unknown}; this robot has {list(base.grasps)}")
        hands = [base.n_joints + base.grasps.index(g) for g in grasps]
        self.index = np.concatenate([np.sort(joints), np.array(hands, dtype=int)]).astype(int)
        if self.index.size == 0:
            raise ConfigError("JointSubsetAction: no joint group and no grasp selected")
        self.full_size = int(base.action_space.shape[0])
        self.groups, self.hands = tuple(groups), tuple(grasps)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self.index.size,), dtype=np.float32)

    def action(self, action):
        full = np.zeros(self.full_size)
        # checked as the env checks its own (ConfigurationError), entries named in this action's indices
        full[self.index] = check_action(action, self.action_space.shape)
        return full


def make_ladder_reach(*, hand: str = "right_hand", **kwargs: Any) -> gymnasium.Env:
    """The registered ``natmo/LadderReach-v0``: :class:`LadderReachEnv` driven by torso + arm + grasp."""
    env = LadderReachEnv(hand=hand, **kwargs)
    return JointSubsetAction(env, ("torso", _ARM_OF_HAND[hand]), (hand,))


def rung_climb_plan(*, seed: int = 3, max_samples: int = 1500, library=None):
    """The planner's one-rung climb of the shipped ladder (its uneven rungs and the planner's seed
    ``seed``), with the library prior (the shipped primitives in the cache unless ``library``) and
    a sample budget (deterministic: the time limits never bind)."""
    terrain = load_terrain("ladder", seed=seed)
    terrain = terrain_from_dict({**terrain.to_dict(), "source": {**terrain.source, "goal": {"climb_rungs": 1}}})
    options = PlannerOptions(max_samples=max_samples)
    return plan_sequence(
        terrain, sampler="primitive", library=library, seed=seed, time_limit=600.0, total_time=3000.0, options=options
    )


def make_rung_climb(*, plan: Any = None, reference_phase: Any = (0.0, 0.5), **kwargs: Any) -> gymnasium.Env:
    """The registered ``natmo/RungClimbRSI-v0``: the one-rung move of a climb, started from the Plan.

    :class:`~natmo.envs.ladder.LadderClimbEnv` on the Plan's ladder (``climb_rungs = 1``: success is
    both soles on the lowest rung), every episode reset to the Plan's state at a phase drawn from
    ``reference_phase`` (default the first half of the Plan: from standing at the ladder's foot with
    its hands on rung 2 up to the start of the second foot's step onto rung 0; reference-state
    initialization), the task reward (ratchet progress), success only once both soles have stood on
    the rung for ``success_hold = 0.5`` s (a hop that touches it is none), the full 32-command
    action; 400 steps (8 s).

    Args:
        plan: The Plan (or its file); default :func:`rung_climb_plan` ``()``.
        reference_phase: As :class:`~natmo.envs.base.HumanoidEnv`.
        **kwargs: As :class:`~natmo.envs.ladder.LadderClimbEnv`.
    """
    plan = rung_climb_plan() if plan is None else plan
    if not isinstance(plan, Plan | str | Path):
        raise ConfigError(f"plan: expected a Plan or a plan file path, got {type(plan).__name__} {plan!r}")
    terrain = (Plan.load(plan) if not isinstance(plan, Plan) else plan).terrain_object()
    kwargs.setdefault("success_hold", 0.5)
    return LadderClimbEnv(terrain=terrain, reference_plan=plan, reference_phase=reference_phase, **kwargs)


def register_rl_envs() -> None:
    """Register ``natmo/LadderReach-v0`` and ``natmo/RungClimbRSI-v0`` with Gymnasium (idempotent)."""
    if REACH_ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=REACH_ENV_ID, entry_point="natmo.rl.envs:make_ladder_reach", max_episode_steps=_REACH_STEPS
        )
    if RUNG_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=RUNG_ENV_ID, entry_point="natmo.rl.envs:make_rung_climb", max_episode_steps=_RUNG_STEPS)
