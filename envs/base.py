"""The humanoid MuJoCo environment both tasks share (ladder climbing, flat-ground walking).

Physics: a :class:`natmo.envs.simulator.Simulator` (``env.sim``: the scene, MuJoCo's model and data,
actuation, grasp welds, contact queries) at the MJCF's time step (0.002 s, implicit-fast
integrator); one environment step is ``frame_skip`` physics steps (default 10: the policy acts at
50 Hz, ``dt = 0.02 s``).

Action (``float32`` Box in [-1, 1], shape ``(n_joints + n_grasps,) = (32,)`` for HRP-2):

* ``action[:n_joints]`` (joints in Pinocchio order, :attr:`natmo.robot.Robot.joint_names`): joint
  position targets, piecewise linear about the nominal posture ``q_nom`` (half sitting):
  ``a >= 0 -> q_nom + a (upper - q_nom)``, ``a < 0 -> q_nom + a (q_nom - lower)``, so 0 holds the
  posture and +-1 reach the joint limits. The targets feed MuJoCo position actuators, a PD at the
  physics rate: ``tau = kp (q_target - q) - kd q_dot`` clipped to the joint's torque limit, with
  ``kp = torque_limit / 0.1 rad`` and ``kd = 2 sqrt(kp (armature + 0.5 kg m^2))``
  (:class:`natmo.envs.scene.PDGains`; e.g. knee 3000 N m/rad and 98 N m s/rad).
* ``action[n_joints:]``: one grasp command per hand (``right_hand``, ``left_hand``): ``> 0`` closes
  the hand. A closing hand attaches to a rung -- a MuJoCo weld equality between the hand body and
  the world, at the hand's current pose -- only if its grasp frame is within ``grasp_tolerance``
  (default 0.03 m) of the rung's axis segment and slower than ``grasp_speed`` (default 0.1 m/s)
  relative to it; otherwise nothing attaches (``info["grasp_refused"]`` names the hand). ``<= 0`` releases the weld.

Actions must be finite and of the right shape (else :class:`~natmo.errors.ConfigurationError`,
raised before anything is written into the simulation); finite values outside [-1, 1] are clipped.

Observation (``float64`` Box), in this order:

* base position (3, world) [m] and orientation (4, quaternion ``xyzw``);
* joint positions (n_joints) [rad];
* base linear (3) and angular (3) velocity in the base frame (Pinocchio's ``v[:6]``) [m/s, rad/s];
* joint velocities (n_joints) [rad/s];
* contact states (one per robot contact, in the robot description's order ``right_foot,
  left_foot, right_hand, left_hand``): 1 if the sole touches the terrain / the grasp weld is on;
* the next target contacts, each a position relative to the base, in the base frame [m] (ladder:
  the ``n_target_rungs`` lowest rungs above the feet; flat ground: the goal's centre).

``env.observation_structure`` gives each part's size, as Gymnasium's MuJoCo environments do.

Reward (``reward="task"``) = ratchet progress - stall penalty + alive - torque cost - angular
momentum cost - fall penalty (+ success bonus), each term in ``info`` (``reward_progress``,
``reward_stall``...; :mod:`natmo.envs.rewards`): ``progress_weight * d(best progress so far)/dt``
(ladder: base height; flat: minus the distance to the goal), ``stall_penalty`` (of ``progress_reward``, a
:class:`~natmo.envs.rewards.ProgressReward`) per step that does
not raise the best-so-far by ``min_progress_rate * dt``, ``alive_reward`` per step while not
fallen (default 0), ``torque_cost_weight * mean_j (tau_j / tau_max_j)^2`` (averaged over the
physics steps), ``angular_momentum_cost_weight * |L_G|^2`` with ``L_G`` the angular momentum about
the centre of mass [kg m^2/s] (``Robot.angular_momentum``), ``fall_penalty`` once on a fall.
Standing still for a whole episode thus earns less than reaching the goal. ``reward="imitation"``
replaces progress, stall and alive by DeepMimic-style tracking terms against a Plan
(``reference_plan`` or ``reset(options={"plan": ...})``; :mod:`natmo.envs.reference`).
:meth:`HumanoidEnv.reward_terms` scores the current state with this reward for a controller that
drives the physics itself (the Plan validator's run is scored so: ``ValidationReport.reward``).

Reference-state initialization: ``reset(options={"plan": plan_or_path, "phase": f})`` puts the
robot at the Plan's configuration and velocity at fraction ``f`` of its duration (default 0), on
the Plan's own terrain, with the hands that the Plan holds then welded to their rungs.

Termination: a fall or success. A fall is any of: base (``WAIST``) below ``min_base_height`` above
the ground; the base's z axis tilted more than ``max_tilt_deg`` from vertical; a robot geom other
than a sole or a hand touching the floor; a non-finite state (diverged simulation). Success is the
goal stance (task specific, see the subclasses).

Rendering: ``render_mode="rgb_array"`` returns frames from a fixed camera (headless, see
:mod:`natmo.envs.render`); ``"human"`` opens Gymnasium's MuJoCo window, and where there is no display it
warns once and goes on without a window.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pinocchio as pin
from gymnasium import spaces
from gymnasium.utils import EzPickle

from natmo.envs.config import SimulatorConfig
from natmo.envs.reference import PlanReference, episode_reference, imitation_reward, phase_range
from natmo.envs.render import EnvRendering
from natmo.envs.rewards import ImitationWeights, ProgressReward, Ratchet, StepOutcome, check_reward_arguments
from natmo.envs.scene import PDGains
from natmo.envs.simulator import Simulator
from natmo.errors import ConfigError, ConfigurationError
from natmo.robot.model import Robot
from natmo.world.terrain import Terrain, load_terrain

__all__ = ["HumanoidEnv", "SimulatorAPI", "EnvReward", "check_action"]


def _check_arguments(a: dict) -> None:
    """Refuse bad constructor arguments (ConfigError) before anything is built (the simulator's
    settings are checked when their :class:`~natmo.envs.config.SimulatorConfig` is made)."""
    if a["simulator"] is not None and not isinstance(a["simulator"], SimulatorConfig):
        raise ConfigError(f"simulator must be a SimulatorConfig or None, got {type(a['simulator']).__name__}")
    check_reward_arguments(a)
    phase_range(a["reference_phase"])
    if a["render_mode"] not in (None, "human", "rgb_array"):
        raise ConfigError(f"render_mode must be None, 'human' or 'rgb_array', got {a['render_mode']!r}")


def check_action(action, shape: tuple[int, ...]) -> np.ndarray:
    """A finite numeric action of ``shape``, clipped to [-1, 1] (ConfigurationError otherwise: not
    numbers, the wrong shape, a non-finite entry named by its index in ``action``)."""
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(f"action: not a numeric array ({exc})") from None
    if a.shape != shape:
        raise ConfigurationError(f"action: expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = np.flatnonzero(~np.isfinite(a)).tolist()
        raise ConfigurationError(f"action: non-finite entries at indices {bad}; nothing was applied")
    return np.clip(a, -1.0, 1.0)


def _check_options(options: dict | None, keys: frozenset[str]) -> dict:
    """``reset``'s options (``{}`` for None), refused (ConfigError) unless a dict of known keys."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise ConfigError(f"options must be a dict, got {type(options).__name__}")
    unknown = sorted(set(options) - keys)
    if unknown:
        raise ConfigError(f"reset options: unknown key(s) {unknown}; this environment takes {sorted(keys)}")
    return options


def _forwarded(name: str, doc: str) -> property:
    """A property of the environment that is its simulator's attribute ``name`` (read and set)."""
    return property(lambda self: getattr(self.sim, name), lambda self, value: setattr(self.sim, name, value), doc=doc)


class SimulatorAPI:
    """The physics service of an environment: one-line delegations to its ``self.sim``.

    Each method and property is :class:`~natmo.envs.simulator.Simulator`'s of the same name (see
    there): those that the environments' own code, :class:`~natmo.envs.rewards.RewardScore`,
    :mod:`natmo.rl`'s environments and the tests use on an environment. Everything else of the
    physics is ``env.sim``'s only (the Plan validator, :mod:`natmo.envs.validation`, drives
    ``env.sim`` directly).
    """

    sim: Simulator

    model = property(lambda self: self.sim.model, doc="The MuJoCo model (``self.sim.model``).")
    data = property(lambda self: self.sim.data, doc="The MuJoCo data (``self.sim.data``).")
    names = property(lambda self: self.sim.names, doc="The scene's names (``self.sim.names``).")
    time = property(lambda self: self.sim.time, doc="Simulated time since the last reset [s].")
    floor_geom = property(lambda self: self.sim.floor_geom, doc="MuJoCo id of the floor geom.")
    rung_geoms = property(lambda self: self.sim.rung_geoms, doc="MuJoCo ids of the rung geoms, bottom up.")
    grasp_refusal = property(lambda self: self.sim.grasp_refusal, doc="Hand -> why its last closing did not attach.")
    feet = property(lambda self: self.sim.feet, doc="The robot's foot contacts.")
    grasps = property(lambda self: self.sim.grasps, doc="The robot's hand grasps.")
    actuation = property(lambda self: self.sim.actuation, doc="``position`` or ``motor`` (the scene's actuators).")
    grasp_tolerance = _forwarded("grasp_tolerance", "Largest grasp-frame distance to a rung axis that attaches [m].")
    grasp_speed = _forwarded("grasp_speed", "Largest grasp-frame speed relative to the rung that attaches [m/s].")

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        return self.sim.state()

    def base_pose(self) -> pin.SE3:
        return self.sim.base_pose()

    def base_height(self) -> float:
        return self.sim.base_height()

    def site_position(self, contact: str) -> np.ndarray:
        return self.sim.site_position(contact)

    def apply_torques(self, tau: np.ndarray) -> None:
        self.sim.apply_torques(tau)

    def apply_base_force(self, force) -> None:
        self.sim.apply_base_force(force)

    def step_physics(self, n: int = 1) -> None:
        self.sim.step_physics(n)

    def torque_cost(self) -> float:
        return self.sim.torque_cost()

    def fall_reason(self) -> str | None:
        return self.sim.fall_reason()

    def foot_contacts(self) -> dict[str, set[int]]:
        return self.sim.foot_contacts()

    def grasped(self) -> dict[str, bool]:
        return self.sim.grasped()

    def nearest_rung(self, hand: str) -> tuple[int, float]:
        return self.sim.nearest_rung(hand)

    def grasp_speed_of(self, hand: str) -> float:
        return self.sim.grasp_speed_of(hand)

    def set_grasp(self, hand: str, close: bool) -> bool:
        return self.sim.set_grasp(hand, close)


for _name, _member in vars(SimulatorAPI).items():  # each delegation's documentation is Simulator's
    if callable(_member) and not _name.startswith("__"):
        _member.__doc__ = getattr(Simulator, _name).__doc__
del _name, _member


class EnvReward:
    """The reward of :class:`HumanoidEnv` (see the module docstring), a part of it: the reward's
    settings (constructor arguments), the episode's progress ratchet and success hold, and
    :meth:`reward_terms`."""

    def _set_reward_options(self, a: dict) -> None:
        self.progress_weight = a["progress_weight"]
        self.alive_reward = a["alive_reward"]
        self.torque_cost_weight = a["torque_cost_weight"]
        self.angular_momentum_cost_weight = a["angular_momentum_cost_weight"]
        self.success_reward = a["success_reward"]
        self.progress_reward, self.reward = ProgressReward.of(a["progress_reward"]), a["reward"]
        self.stall_penalty = float(self.progress_reward.stall_penalty)
        self.min_progress_rate = float(self.progress_reward.min_progress_rate)
        self.fall_penalty = float(a["fall_penalty"])
        self.success_hold = float(a["success_hold"])
        self.imitation_weights = a["imitation_weights"] or ImitationWeights()
        self.imitation_weights.check()

    def _start_reward(self) -> None:
        """Start the episode's progress ratchet (at the current progress) and success hold."""
        self._ratchet = Ratchet.start(self._progress())
        self._success_since: float | None = None
        self._progress_value = self._ratchet.last

    def reference_time(self) -> float:
        """The Plan time [s] the episode is at (its reset phase's time plus the simulated time; 0 without a Plan)."""
        return self._reference_t0 + self.time if getattr(self, "_episode_reference", None) is not None else 0.0

    def reward_terms(self, torque_cost: float = 0.0) -> StepOutcome:
        """Score the current state with the environment's reward; advances the episode's progress ratchet.

        :meth:`step` calls this once per environment step; a controller driving the physics itself
        (the Plan validator) calls it every ``frame_skip`` physics steps to score its run with this
        reward (:class:`natmo.envs.rewards.RewardScore`).

        Args:
            torque_cost: The mean of :meth:`torque_cost` over the physics steps since the last call.
        """
        fall = self.fall_reason()
        q, v = self.state() if fall is None or "non-finite" not in fall else (None, None)
        success = self._held_success(fall is None and self._success())
        gain, delta = self._ratchet.update(self._progress() if q is not None else self._ratchet.last)
        self._progress_value = self._ratchet.last
        ang = 0.0 if q is None else float(np.sum(self.robot.angular_momentum(q, v) ** 2))
        terms: dict[str, float] = {}
        if self.reward == "task":
            ratchet = self.progress_reward.kind == "ratchet"
            stalled = ratchet and gain <= self.min_progress_rate * self.dt
            terms["reward_progress"] = self.progress_weight * (gain if ratchet else delta) / self.dt
            terms["reward_stall"] = -self.stall_penalty if stalled else 0.0
            terms["reward_alive"] = self.alive_reward if fall is None else 0.0
        else:
            ref, t = self._episode_reference, self.reference_time()
            terms.update(imitation_reward(ref, t, q, v, self.grasped(), self.imitation_weights))
        terms["reward_torque"] = -self.torque_cost_weight * torque_cost
        terms["reward_angular_momentum"] = -self.angular_momentum_cost_weight * ang
        terms["reward_fall"] = -self.fall_penalty if fall is not None else 0.0
        terms["reward_success"] = self.success_reward if success else 0.0
        return StepOutcome(terms, fall, success, q, v)

    def _held_success(self, now: bool) -> bool:
        """Whether the goal stance, in place ``now``, has held for ``success_hold`` seconds."""
        if not now:
            self._success_since = None
            return False
        if self._success_since is None:
            self._success_since = self.time
        return self.time - self._success_since >= self.success_hold - 1e-9


class HumanoidEnv(EnvReward, SimulatorAPI, gym.Env, EzPickle):
    """A humanoid (natmo's robot) in a MuJoCo scene built from a planner terrain.

    Subclasses set the task: :meth:`_progress`, :meth:`_targets`, :meth:`_success`.

    The physics is ``self.sim``, a :class:`~natmo.envs.simulator.Simulator`; a controller may drive
    it directly (the Plan validator, :mod:`natmo.envs.validation`, does, at every physics step,
    through ``env.sim``); the environment forwards the part of it used on an environment
    (:class:`SimulatorAPI`).

    Args:
        robot: Shipped robot name or robot YAML path (or a loaded :class:`~natmo.robot.Robot`).
        terrain: Terrain config (shipped name, YAML path, mapping) or a planner ``Terrain`` value
            (then fixed: its rungs are not redrawn at reset).
        simulator: The simulation's settings (:class:`~natmo.envs.config.SimulatorConfig`: frame
            skip, actuation and PD gains, grasp welds, fall criteria, nominal posture and reset
            noise, the ``rgb_array`` frame size and camera); ``SimulatorConfig()`` when None.
        progress_weight: Weight of the progress term (see the module docstring).
        alive_reward: Reward per step while not fallen.
        torque_cost_weight: Weight of the torque cost.
        angular_momentum_cost_weight: Weight of the angular momentum cost.
        success_reward: Reward on success.
        progress_reward: ``"ratchet"`` (best-so-far progress, APEX) or ``"delta"`` (every change),
            or a :class:`~natmo.envs.rewards.ProgressReward` that also sets the ratchet's stall rule
            (``stall_penalty`` 0.05 per step that does not raise the best-so-far progress by
            ``min_progress_rate`` 0.01 m/s).
        fall_penalty: Cost of a fall (once, at the terminating step).
        success_hold: How long the goal stance must hold before it counts as success [s] (0: at
            once; a hop that touches the goal for an instant is no success with a hold).
        reward: ``"task"`` or ``"imitation"`` (needs a Plan: ``reference_plan`` or reset's ``plan``).
        reference_plan: A Plan (or its file) for reference-state initialization at every reset
            and for the imitation reward (reset's ``options["plan"]`` overrides it).
        reference_phase: Phase of that initialization: a fraction of the Plan's duration in
            [0, 1], a range ``(low, high)`` of them drawn uniformly (from the env's ``np_random``),
            or ``"random"`` (the range ``(0, 1)``).
        imitation_weights: The imitation terms' weights and scales
            (:class:`~natmo.envs.rewards.ImitationWeights`).
        render_mode: ``None``, ``"rgb_array"`` or ``"human"``.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}
    _option_keys: frozenset[str] = frozenset({"q", "v", "plan", "phase"})

    def __init__(
        self,
        *,
        robot: str | Robot = "hrp2",
        terrain: Any = "flat",
        simulator: SimulatorConfig | None = None,
        progress_weight: float = 1.0,
        alive_reward: float = 0.0,
        torque_cost_weight: float = 0.1,
        angular_momentum_cost_weight: float = 0.01,
        success_reward: float = 100.0,
        progress_reward: str | ProgressReward = "ratchet",
        fall_penalty: float = 100.0,
        success_hold: float = 0.0,
        reward: str = "task",
        reference_plan: Any = None,
        reference_phase: float | tuple[float, float] | str = 0.0,
        imitation_weights: ImitationWeights | None = None,
        render_mode: str | None = None,
    ):
        args = dict(locals())
        args.pop("self")
        args.pop("__class__", None)
        self.record_constructor_arguments(args)
        _check_arguments(args)
        self._set_options(args)
        self._build_scene()
        if self.camera not in self.names.cameras:  # refused now, not at the first render()
            raise ConfigError(f"camera: unknown camera {self.camera!r}; the scene has {list(self.names.cameras)}")
        self._rendering = EnvRendering(
            self.model, self.data, self.render_mode, width=self.width, height=self.height, camera=self.camera
        )
        self._last_refused: list[str] = []

    def record_constructor_arguments(self, arguments: dict[str, Any]) -> None:
        """Record the keyword arguments that rebuild this environment (:attr:`constructor_arguments`;
        Gymnasium's ``EzPickle``: pickling and copying). A subclass with arguments of its own records
        them all again after this constructor."""
        self.constructor_arguments = dict(arguments)
        EzPickle.__init__(self, **self.constructor_arguments)

    def _set_options(self, a: dict) -> None:
        """Store the (checked) constructor arguments as attributes."""
        self.robot = a["robot"] if isinstance(a["robot"], Robot) else Robot.load(a["robot"])
        self.terrain_config = a["terrain"]
        self._terrain0 = self._initial_terrain(a["terrain"])
        self.simulator_config = cfg = a["simulator"] if a["simulator"] is not None else SimulatorConfig()
        self.frame_skip = cfg.frame_skip
        self.gains = cfg.gains if cfg.gains is not None else PDGains()
        self.reset_noise_scale = float(cfg.reset_noise_scale)
        self._set_reward_options(a)
        self.reference_phase = a["reference_phase"]
        self.reference = None if a["reference_plan"] is None else PlanReference(a["reference_plan"], self.robot)
        self.render_mode = a["render_mode"]
        self.width, self.height, self.camera = cfg.width, cfg.height, cfg.camera

    def _build_scene(self) -> None:
        """Build the simulator and size the action and observation spaces."""
        cfg = self.simulator_config
        self.sim = Simulator(self.robot, self._terrain0, **{**cfg.simulator_arguments(), "gains": self.gains})
        self.dt = self.sim.physics_dt * self.frame_skip
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}
        self.q_nominal = self.robot.posture(cfg.posture)
        r = self.robot
        self.n_joints = r.n_joints
        self.action_space = spaces.Box(-1.0, 1.0, shape=(r.n_joints + len(self.grasps),), dtype=np.float32)
        self.observation_structure = {
            "base_position": 3,
            "base_orientation": 4,
            "joint_positions": r.n_joints,
            "base_velocity": 6,
            "joint_velocities": r.n_joints,
            "contact_states": len(r.contact_names),
            "targets": 3 * self.n_targets,
        }
        obs_size = sum(self.observation_structure.values())
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(obs_size,), dtype=np.float64)

    @property
    def terrain(self) -> Terrain:
        """The terrain of the episode (the simulator's; setting it moves a ladder's rungs)."""
        return self.sim.terrain

    @terrain.setter
    def terrain(self, terrain: Terrain) -> None:
        self.sim.set_terrain(terrain)

    # ------------------------------------------------------------------ task hooks
    n_targets: int = 1

    def _initial_terrain(self, terrain) -> Terrain:
        return terrain if isinstance(terrain, Terrain) else load_terrain(terrain)

    def _reset_terrain(self, seed: int | None, options: dict) -> None:
        """Draw the terrain for a new episode (ladder: the rungs' offsets); ``options["terrain"]``: a
        reference Plan's terrain, which must be of this scene's kind."""
        if "terrain" in options:
            self.terrain = self.check_plan_terrain(options["terrain"])

    def check_plan_terrain(self, terrain):
        """A reference Plan's terrain, refused (ConfigError) unless of this environment's kind."""
        if terrain.kind != self.terrain.kind:
            raise ConfigError(
                f"reset: the plan is on a {terrain.kind!r} terrain, this environment's is {self.terrain.kind!r}"
            )
        return terrain

    def _progress(self) -> float:
        raise NotImplementedError

    def _targets(self, base: pin.SE3) -> np.ndarray:
        raise NotImplementedError

    def _success(self) -> bool:
        raise NotImplementedError

    # ------------------------------------------------------------------ gymnasium API
    def action_to_targets(self, action: np.ndarray) -> np.ndarray:
        """Joint position targets [rad] of the joint part of a (clipped) normalized action."""
        a = action[: self.n_joints].astype(float)
        nom, r = self.q_nominal[7:], self.robot
        return np.where(a >= 0, nom + a * (r.upper - nom), nom + a * (nom - r.lower))

    def _observation(self, q: np.ndarray | None = None, v: np.ndarray | None = None) -> np.ndarray:
        if q is None or v is None:
            q, v = self.state()
        contacts = self.foot_contacts()
        grasped = self.grasped()
        states = [
            float(bool(contacts[n])) if n in contacts else float(grasped.get(n, False))
            for n in self.robot.contact_names
        ]
        base = self.base_pose()
        return np.concatenate([q, v, states, self._targets(base).ravel()])

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        options = _check_options(options, self._option_keys)
        super().reset(seed=seed)
        ref, t_ref = episode_reference(
            options,
            self.reference,
            self.robot,
            imitation=self.reward == "imitation",
            reference_phase=self.reference_phase,
            rng=self.np_random,
        )
        self._reset_terrain(seed, options if ref is None else {**options, "terrain": ref.plan.terrain_object()})
        self._episode_reference, self._reference_t0 = ref, t_ref
        if ref is not None:  # the Plan's state at t_ref, the hands it holds then welded
            q, v = ref.state(t_ref)
            self.sim.reset(q, v)
            self.sim.attach_all(hand for hand in self.grasps if hand in ref.held(t_ref))
        else:
            r = self.robot
            q = r.check_q(options["q"], "options['q']") if "q" in options else self.q_nominal.copy()
            v = r.check_v(options["v"], "options['v']") if "v" in options else np.zeros(r.nv)
            if self.reset_noise_scale > 0 and "q" not in options:
                noise = self.np_random.uniform(-self.reset_noise_scale, self.reset_noise_scale, self.n_joints)
                q[7:] = np.clip(q[7:] + noise, r.lower, r.upper)
            self.sim.reset(q, v)
        self._start_reward()
        self._last_refused = []
        if self.render_mode == "human":
            self.render()
        return self._observation(), self._info(fall=None, success=False)

    def step(self, action):
        a = check_action(action, self.action_space.shape)
        self._last_refused = []
        for k, hand in enumerate(self.grasps):
            close = a[self.n_joints + k] > 0.0
            if not self.set_grasp(hand, close) and close:
                self._last_refused.append(hand)
        if self.actuation == "position":
            self.sim.set_joint_targets(self.action_to_targets(a))
        else:  # motor actuators: the joint part of the action is the torque over its limit
            self.apply_torques(a[: self.n_joints] * self.robot.torque_limit)
        torque_cost = 0.0
        for _ in range(self.frame_skip):
            self.step_physics()
            torque_cost += self.torque_cost()
        out = self.reward_terms(torque_cost / self.frame_skip)
        reward = float(sum(out.terms.values()))
        obs = self._observation(out.q, out.v) if out.q is not None else np.zeros(self.observation_space.shape)
        info = self._info(fall=out.fall, success=out.success)
        info.update(out.terms)
        if self.render_mode == "human":
            self.render()
        return obs, reward, out.fall is not None or out.success, False, info

    def _info(self, *, fall: str | None, success: bool) -> dict[str, Any]:
        contacts = self.foot_contacts()
        return {
            "fallen": fall is not None,
            "fall_reason": fall or "",
            "success": bool(success),
            "progress": float(self._progress_value),
            "base_height": self.base_height(),
            "foot_contacts": {f: sorted(g) for f, g in contacts.items()},
            "grasped": self.grasped(),
            "grasp_refused": list(self._last_refused),
            "terrain_fingerprint": self._fingerprint(),
        }

    def _fingerprint(self) -> str:
        cached = getattr(self, "_fp_cache", None)
        if cached is None or cached[0] is not self.terrain:
            self._fp_cache = cached = (self.terrain, self.terrain.fingerprint)
        return cached[1]

    def render(self):
        return self._rendering.render()

    def close(self):
        self._rendering.close()
