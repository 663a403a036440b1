"""The humanoid MuJoCo environment both tasks share (ladder climbing, flat-ground walking).

Physics: MuJoCo at the MJCF's time step (0.002 s, implicit-fast integrator); one environment step
is ``frame_skip`` physics steps (default 10: the policy acts at 50 Hz, ``dt = 0.02 s``).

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

Reward (``reward="task"``) = ratchet progress - stall penalty + alive - torque cost - angular
momentum cost - fall penalty (+ success bonus), each term in ``info`` (``reward_progress``,
``reward_stall``...; :mod:`natmo.envs.rewards`): ``progress_weight * d(best progress so far)/dt``
(ladder: base height; flat: minus the distance to the goal), ``stall_penalty`` per step that does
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

import math
import warnings
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pinocchio as pin
from gymnasium import spaces
from gymnasium.utils import EzPickle
from natmo.envs.reference import PlanReference, phase_range
from natmo.envs.render import HumanViewer, OffscreenRenderer, RenderError
from natmo.envs.rewards import (
    IMITATION_TERMS,
    ImitationWeights,
    Ratchet,
    StepOutcome,
    check_reward_arguments,
    imitation_terms,
)
from natmo.envs.scene import PDGains, SceneNames, grasp_bodies, terrain_scene

from natmo.errors import ConfigError, ConfigurationError
from natmo.robot.config import FootSpec, GraspSpec
from natmo.robot.model import Robot

__all__ = ["HumanoidEnv"]


def _segment_distance(p: np.ndarray, center: np.ndarray, half_length: float) -> float:
    """Distance from point p to the segment along world y through ``center`` of half-length ``half_length``."""
    d = p - center
    y = min(max(d[1], -half_length), half_length)
    return float(math.sqrt(d[0] ** 2 + (d[1] - y) ** 2 + d[2] ** 2))


def _check_arguments(a: dict) -> None:
    """Refuse bad constructor arguments (ConfigError) before anything is built."""
    frame_skip = a["frame_skip"]
    if not isinstance(frame_skip, int) or frame_skip < 1:
        raise ConfigError(f"frame_skip must be an integer >= 1, got {frame_skip!r}")
    for name in ("reset_noise_scale", "grasp_tolerance", "grasp_speed", "min_base_height"):
        value = a[name]
        if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
            raise ConfigError(f"{name} must be a finite number >= 0, got {value!r}")
    check_reward_arguments(a)
    phase_range(a["reference_phase"])
    if a["render_mode"] not in (None, "human", "rgb_array"):
        raise ConfigError(f"render_mode must be None, 'human' or 'rgb_array', got {a['render_mode']!r}")


class HumanoidEnv(gym.Env, EzPickle):
    """A humanoid (natmo's robot) in a MuJoCo scene built from a planner terrain.

    Subclasses set the task: :meth:`_progress`, :meth:`_targets`, :meth:`_success`.

    Besides Gymnasium's API, a controller may drive the physics directly (the Plan validator,
    :mod:`natmo.envs.validation`, does, at every physics step): :meth:`apply_torques` (motor
    actuation), :meth:`apply_base_force`, :meth:`step_physics`, :meth:`set_grasp` (attach/release a
    hand's weld); and query it: :meth:`state`, :meth:`base_pose`, :meth:`base_height`,
    :meth:`base_tilt`, :meth:`site_pose`, :meth:`foot_contacts` (touchdown), :meth:`grasped`,
    :meth:`grasp_wrenches`, :meth:`centers_of_pressure`, :meth:`friction_ratio`,
    :meth:`fall_reason`, :meth:`diverged`, :attr:`robot_geoms`, :meth:`foot_of_geom`.

    Args:
        robot: Shipped robot name or robot YAML path (or a loaded :class:`~natmo.robot.Robot`).
        terrain: Terrain config (shipped name, YAML path, mapping) or a planner ``Terrain`` value
            (then fixed: its rungs are not redrawn at reset).
        frame_skip: Physics steps per environment step.
        gains: Joint PD gains.
        posture: Name of the nominal posture (action 0) and the initial posture.
        reset_noise_scale: Half-width of the uniform noise on the initial joint angles [rad].
        grasp_tolerance: Largest distance from the grasp frame to a rung's axis at which a hand
            attaches [m].
        grasp_speed: Largest speed of the grasp frame relative to the rung at which a hand attaches
            [m/s].
        grasp_torquescale: The grasp weld's ``torquescale`` (MuJoCo): 1 holds the hand's orientation as
            firmly as its position, 0 leaves it free (a ball joint at the grasp point).
        actuation: Joint actuators: ``"position"`` (PD on joint targets, the action space below) or
            ``"motor"`` (torques; used by the Plan validator's whole-body controller).
        min_base_height: Fall criterion: lowest base height above the ground [m].
        max_tilt_deg: Fall criterion: largest tilt of the base's z axis from vertical [deg].
        progress_weight, alive_reward, torque_cost_weight, angular_momentum_cost_weight,
        success_reward: Reward weights (see the module docstring).
        progress_reward: ``"ratchet"`` (best-so-far progress, APEX) or ``"delta"`` (every change).
        stall_penalty: Cost of a step that does not raise the best-so-far progress (ratchet).
        min_progress_rate: The least rate of the best-so-far progress [m/s] that is not a stall.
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
        width, height: Frame size for ``rgb_array`` [pixels].
        camera: Camera for ``rgb_array``: ``side``, ``oblique``, ``back`` or ``track``.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}
    _option_keys: frozenset[str] = frozenset({"q", "v", "plan", "phase"})

    def __init__(
        self,
        *,
        robot: str | Robot = "hrp2",
        terrain: Any = "flat",
        frame_skip: int = 10,
        gains: PDGains | None = None,
        posture: str = "half_sitting",
        reset_noise_scale: float = 0.01,
        grasp_tolerance: float = 0.03,
        grasp_speed: float = 0.1,
        grasp_torquescale: float = 1.0,
        actuation: str = "position",
        min_base_height: float = 0.35,
        max_tilt_deg: float = 60.0,
        progress_weight: float = 1.0,
        alive_reward: float = 0.0,
        torque_cost_weight: float = 0.1,
        angular_momentum_cost_weight: float = 0.01,
        success_reward: float = 100.0,
        progress_reward: str = "ratchet",
        stall_penalty: float = 0.05,
        min_progress_rate: float = 0.01,
        fall_penalty: float = 100.0,
        success_hold: float = 0.0,
        reward: str = "task",
        reference_plan: Any = None,
        reference_phase: float | tuple[float, float] | str = 0.0,
        imitation_weights: ImitationWeights | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "side",
    ):
        args = dict(locals())
        args.pop("self")
        args.pop("__class__", None)
        self.record_constructor_arguments(args)
        _check_arguments(args)
        self._set_options(args)
        self._build_scene(posture)
        if self.camera not in self.names.cameras:  # refused now, not at the first render()
            raise ConfigError(f"camera: unknown camera {self.camera!r}; the scene has {list(self.names.cameras)}")
        self._init_runtime_state()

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
        self.terrain = self._initial_terrain(a["terrain"])
        self.frame_skip = a["frame_skip"]
        self.gains = a["gains"] if a["gains"] is not None else PDGains()
        self.reset_noise_scale = float(a["reset_noise_scale"])
        self.grasp_tolerance = float(a["grasp_tolerance"])
        self.grasp_speed = float(a["grasp_speed"])
        self.actuation = a["actuation"]
        self.grasp_torquescale = float(a["grasp_torquescale"])
        self.min_base_height = float(a["min_base_height"])
        self.max_tilt = math.radians(a["max_tilt_deg"])
        self.progress_weight = a["progress_weight"]
        self.alive_reward = a["alive_reward"]
        self.torque_cost_weight = a["torque_cost_weight"]
        self.angular_momentum_cost_weight = a["angular_momentum_cost_weight"]
        self.success_reward = a["success_reward"]
        self.progress_reward, self.reward = a["progress_reward"], a["reward"]
        self.stall_penalty, self.fall_penalty = float(a["stall_penalty"]), float(a["fall_penalty"])
        self.min_progress_rate = float(a["min_progress_rate"])
        self.success_hold = float(a["success_hold"])
        self.imitation_weights = a["imitation_weights"] or ImitationWeights()
        self.imitation_weights.check()
        self.reference_phase = a["reference_phase"]
        self.reference = None if a["reference_plan"] is None else PlanReference(a["reference_plan"], self.robot)
        self.render_mode = a["render_mode"]
        self.width, self.height, self.camera = a["width"], a["height"], a["camera"]

    def _build_scene(self, posture: str) -> None:
        """Compile the MuJoCo scene, index it, and size the action and observation spaces."""
        self.model, self.names = self._build_model()
        self.data = mujoco.MjData(self.model)
        self.dt = self.model.opt.timestep * self.frame_skip
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}
        self.q_nominal = self.robot.posture(posture)
        self._index_model()
        r = self.robot
        self.n_joints = r.n_joints
        self.grasps = tuple(n for n in r.contact_names if isinstance(r.contact_spec(n), GraspSpec))
        self.feet = tuple(n for n in r.contact_names if isinstance(r.contact_spec(n), FootSpec))
        self.action_space = spaces.Box(-1.0, 1.0, shape=(r.n_joints + len(self.grasps),), dtype=np.float32)
        obs_size = 7 + r.n_joints + 6 + r.n_joints + len(r.contact_names) + 3 * self.n_targets
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(obs_size,), dtype=np.float64)

    def _init_runtime_state(self) -> None:
        self._renderer: OffscreenRenderer | None = None
        self._viewer: HumanViewer | None = None
        self._viewer_failed = False
        self._last_refused: list[str] = []
        self.grasp_refusal: dict[str, str] = {}  # hand -> why its last closing did not attach
        self._n_physics = 0  # counts resets and physics steps (cache key)
        self._fc_key: tuple | None = None
        self._fc_value: dict[str, set[int]] = {}
        self._pin_data = self.robot.model.createData()  # workspace of grasp_wrenches

    # ------------------------------------------------------------------ task hooks
    n_targets: int = 1

    def _initial_terrain(self, terrain):
        from natmo.world.terrain import Terrain, load_terrain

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

    # ------------------------------------------------------------------ model
    def _build_model(self) -> tuple[mujoco.MjModel, SceneNames]:
        return terrain_scene(self.robot, self.terrain, gains=self.gains, actuation=self.actuation)

    def _index_model(self) -> None:
        m, r = self.model, self.robot
        gid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n)  # noqa: E731
        self._floor = gid(self.names.floor)
        self._rung_geoms = np.array([gid(n) for n in self.names.rungs], dtype=int)
        self._base_body = int(m.jnt_bodyid[0])  # the free joint's body: the floating base
        n_robot_bodies = r.mj_model.nbody  # the robot's bodies come first (world = 0)
        self._robot_geom = m.geom_bodyid < n_robot_bodies
        self._robot_geom[m.geom_bodyid == 0] = False
        self._sole_geoms: dict[str, np.ndarray] = {}
        self._sole_site: dict[str, int] = {}
        allowed = np.zeros(m.ngeom, dtype=bool)
        for name in r.contact_names:
            spec = r.contact_spec(name)
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, spec.frame)
            self._sole_site[name] = sid
            if isinstance(spec, FootSpec):
                geoms = np.flatnonzero(m.geom_bodyid == m.site_bodyid[sid])
                self._sole_geoms[name] = geoms
                allowed[geoms] = True
            else:
                bodies = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in grasp_bodies(r, name)]
                allowed[np.isin(m.geom_bodyid, bodies)] = True
        self._may_touch_floor = allowed
        self._foot_of_geom = np.full(m.ngeom, -1, dtype=int)
        feet = [n for n in r.contact_names if isinstance(r.contact_spec(n), FootSpec)]
        for k, foot in enumerate(feet):
            self._foot_of_geom[self._sole_geoms[foot]] = k
        self._weld = {g: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, w) for g, w in self.names.welds.items()}
        self._weld_site = {g: self._sole_site[g] for g in self._weld}
        self._limit = r.torque_limit
        self._inv_limit2 = 1.0 / r.torque_limit**2
        self._lower, self._upper = r.lower, r.upper

    # ------------------------------------------------------------------ state helpers
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The robot's (q, v) in Pinocchio's convention."""
        return self.robot.from_mujoco(self.data)

    def base_pose(self) -> pin.SE3:
        """World placement of the floating base (``WAIST``)."""
        d = self.data
        return pin.SE3(d.xmat[self._base_body].reshape(3, 3).copy(), d.xpos[self._base_body].copy())

    def site_position(self, contact: str) -> np.ndarray:
        """World position of a contact's frame (sole or grasp site) [m]."""
        return self.data.site_xpos[self._sole_site[contact]].copy()

    def base_height(self) -> float:
        """Height of the floating base (``WAIST``) [m]."""
        return float(self.data.xpos[self._base_body][2])

    def base_tilt(self) -> float:
        """Angle of the base's z axis from vertical [rad]."""
        return math.acos(max(-1.0, min(1.0, self.data.xmat[self._base_body][8])))

    def site_pose(self, contact: str) -> pin.SE3:
        """World placement of a contact's frame (sole or grasp site)."""
        sid = self._sole_site[contact]
        return pin.SE3(self.data.site_xmat[sid].reshape(3, 3).copy(), self.data.site_xpos[sid].copy())

    @property
    def time(self) -> float:
        """Simulated time since the last reset [s]."""
        return float(self.data.time)

    @property
    def physics_dt(self) -> float:
        """The physics time step [s] (one :meth:`step_physics`)."""
        return float(self.model.opt.timestep)

    @property
    def floor_geom(self) -> int:
        """MuJoCo id of the floor geom."""
        return self._floor

    @property
    def rung_geoms(self) -> np.ndarray:
        """MuJoCo ids of the rung geoms, bottom up (empty on flat ground)."""
        return self._rung_geoms

    @property
    def robot_geoms(self) -> np.ndarray:
        """Boolean mask over the scene's geoms: True for the robot's (read-only)."""
        view = self._robot_geom.view()
        view.flags.writeable = False
        return view

    def foot_of_geom(self, geom: int) -> str | None:
        """The foot contact whose sole a geom belongs to, or None."""
        k = int(self._foot_of_geom[geom])
        return self.feet[k] if k >= 0 else None

    # ------------------------------------------------------------------ physics (also the Plan validator's API)
    def apply_torques(self, tau: np.ndarray) -> None:
        """Set the joint torques [N m] (joints in Pinocchio order) of ``actuation="motor"`` for the next
        physics steps; the actuators clip them to the torque limits."""
        if self.actuation != "motor":
            raise ConfigError(f"apply_torques needs actuation='motor', this environment has {self.actuation!r}")
        self.data.ctrl[:] = tau

    def apply_base_force(self, force) -> None:
        """Apply an external force [N] (world axes) at the base's centre of mass until changed (0 to stop)."""
        self.data.xfrc_applied[self._base_body, :3] = force

    def step_physics(self, n: int = 1) -> None:
        """Advance the simulation ``n`` physics steps (:attr:`physics_dt` each) with the current controls.

        The environment's own :meth:`step` is ``frame_skip`` of these; a controller that sets the
        torques every physics step (the Plan validator) calls this directly.
        """
        for _ in range(n):
            mujoco.mj_step(self.model, self.data)
            self._n_physics += 1

    def joint_torques(self) -> np.ndarray:
        """The actuators' joint torques of the last physics step [N m] (joints in Pinocchio order)."""
        return self.data.actuator_force.copy()

    def diverged(self) -> bool:
        """Whether the simulated state is not finite."""
        return not (np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel)))

    def _robot_terrain_contacts(self):
        """(contact index, contact) of MuJoCo's contacts between a robot geom and a terrain geom."""
        d = self.data
        for i in range(d.ncon):
            c = d.contact[i]
            if self._robot_geom[c.geom[0]] != self._robot_geom[c.geom[1]]:
                yield i, c

    def friction_ratio(self, min_force: float = 0.0) -> float:
        """Largest ``|f_t| / (mu f_n)`` over the robot-terrain contacts carrying more than ``min_force`` [N]
        (MuJoCo's contact forces; 0 without such contacts)."""
        worst = 0.0
        f6 = np.zeros(6)
        friction = self.model.geom_friction[:, 0]
        for i, c in self._robot_terrain_contacts():
            mujoco.mj_contactForce(self.model, self.data, i, f6)
            fn = f6[0]
            if fn <= max(min_force, 1e-6):
                continue
            mu = c.friction[0] if c.friction[0] > 0 else max(friction[c.geom[0]], friction[c.geom[1]])
            worst = max(worst, float(math.hypot(f6[1], f6[2]) / (mu * fn)))
        return worst

    def centers_of_pressure(self) -> dict[str, tuple[np.ndarray, float]]:
        """Foot -> (centre of pressure (x, y) in its sole frame [m], total normal force [N]) of the soles
        pressing on the terrain now (MuJoCo's contact forces)."""
        d = self.data
        acc: dict[str, list] = {}
        f6 = np.zeros(6)
        for i, c in self._robot_terrain_contacts():
            k = max(self._foot_of_geom[c.geom[0]], self._foot_of_geom[c.geom[1]])
            if k < 0:
                continue
            mujoco.mj_contactForce(self.model, self.data, i, f6)
            if f6[0] <= 0:
                continue
            s = acc.setdefault(self.feet[k], [np.zeros(3), 0.0])
            s[0] += f6[0] * c.pos
            s[1] += f6[0]
        out = {}
        for foot, (moment, fn) in acc.items():
            sid = self._sole_site[foot]
            local = d.site_xmat[sid].reshape(3, 3).T @ (moment / fn - d.site_xpos[sid])
            out[foot] = (local[:2], float(fn))
        return out

    def grasp_wrenches(self, q: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Hand -> the wrench its grasp weld exerts on it, at the grasp frame, in grasp-frame axes [N, N m]
        (attached hands only).

        The weld's constraint forces are mapped to generalized forces (``J^T f``, MuJoCo), converted to
        Pinocchio's convention and explained as one wrench at the grasp frame (exact: the weld acts
        on the hand's body only).

        Args:
            q: The robot's configuration (default: :meth:`state`'s).
        """
        d, m, r = self.data, self.model, self.robot
        out: dict[str, np.ndarray] = {}
        if d.nefc == 0:
            return out
        if q is None:
            q = self.state()[0]
        is_eq = d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        for hand, wid in self._weld.items():
            rows = is_eq & (d.efc_id[: d.nefc] == wid)
            if not d.eq_active[wid] or not rows.any():
                continue
            gen = np.zeros(m.nv)
            mujoco.mj_mulJacTVec(m, d, gen, np.where(rows, d.efc_force[: d.nefc], 0.0))
            tau = r.tau_from_mujoco(q, gen[: r.nv])
            fid = r.frame_id(r.contact_spec(hand).frame)
            jac = pin.computeFrameJacobian(r.model, self._pin_data, q, fid, pin.ReferenceFrame.LOCAL)
            out[hand] = np.linalg.lstsq(jac.T, tau, rcond=None)[0]
        return out

    def foot_contacts(self) -> dict[str, set[int]]:
        """Foot contact name -> ids of the terrain geoms its sole touches now."""
        key = (id(self.data), self.data.time, self._n_physics)
        if self._fc_key == key:
            return self._fc_value
        out: dict[str, set[int]] = {f: set() for f in self.feet}
        self._fc_key, self._fc_value = key, out
        n = self.data.ncon
        if n == 0:
            return out
        pairs = self.data.contact.geom[:n]
        for a, b in ((0, 1), (1, 0)):
            foot = self._foot_of_geom[pairs[:, a]]
            hit = (foot >= 0) & ~self._robot_geom[pairs[:, b]]
            for k in np.flatnonzero(hit):
                out[self.feet[foot[k]]].add(int(pairs[k, b]))
        return out

    def grasped(self) -> dict[str, bool]:
        """Hand contact name -> whether its grasp weld is on."""
        return {g: bool(self.data.eq_active[i]) for g, i in self._weld.items()}

    def nearest_rung(self, hand: str) -> tuple[int, float]:
        """(rung index, distance [m]) of the rung axis nearest a hand's grasp frame; (-1, inf) without rungs."""
        if self.terrain.ladder is None:
            return -1, math.inf
        p = self.data.site_xpos[self._weld_site[hand]]
        best, dist = -1, math.inf
        for rung in self.terrain.ladder.rungs:
            dd = _segment_distance(p, rung.center, 0.5 * rung.length)
            if dd < dist:
                best, dist = rung.index, dd
        return best, dist

    def grasp_speed_of(self, hand: str) -> float:
        """Speed of a hand's grasp frame relative to the (static) rungs [m/s]."""
        res = np.empty(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self._weld_site[hand], res, 0)
        return float(np.linalg.norm(res[3:]))

    def set_grasp(self, hand: str, close: bool) -> bool:
        """Close or open a hand; a closing hand attaches only near a rung and slow relative to it.

        The grasp frame must be within ``grasp_tolerance`` [m] of a rung's axis *and* move slower than
        ``grasp_speed`` [m/s] (a hand slammed onto a rung does not close on it); otherwise nothing
        attaches and :attr:`grasp_refusal` says why.

        Returns:
            Whether the hand is attached afterwards.
        """
        eq = self._weld[hand]
        d = self.data
        if not close:
            d.eq_active[eq] = 0
            return False
        if d.eq_active[eq]:
            return True
        _, dist = self.nearest_rung(hand)
        if dist > self.grasp_tolerance:
            self.grasp_refusal[hand] = f"{dist:.3f} m from the nearest rung axis > {self.grasp_tolerance:g} m"
            return False
        speed = self.grasp_speed_of(hand)
        if speed > self.grasp_speed:
            self.grasp_refusal[hand] = f"moving at {speed:.3f} m/s > {self.grasp_speed:g} m/s relative to the rung"
            return False
        self.grasp_refusal.pop(hand, None)
        self._attach(hand)
        return True

    def _attach(self, hand: str) -> None:
        """Weld a hand to the world at its current pose (no checks: :meth:`set_grasp` checks)."""
        eq = self._weld[hand]
        d, m = self.data, self.model
        body = int(m.eq_obj1id[eq])
        sid = self._weld_site[hand]
        # weld: the point eq_data[3:6] of body1 (the grasp site, body frame) is held at the world
        # point eq_data[0:3]; body1's orientation times eq_data[6:10] is held at the identity.
        m.eq_data[eq, 0:3] = d.site_xpos[sid]
        m.eq_data[eq, 3:6] = m.site_pos[sid]
        quat = np.empty(4)
        mujoco.mju_negQuat(quat, d.xquat[body])
        m.eq_data[eq, 6:10] = quat
        m.eq_data[eq, 10] = self.grasp_torquescale
        d.eq_active[eq] = 1

    def fall_reason(self) -> str | None:
        """Why the robot counts as fallen now (None if it stands; see the module docstring)."""
        d = self.data
        if self.diverged():
            return "non-finite state (simulation diverged)"
        if d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:  # MuJoCo reset the state after a blow-up
            return "non-finite state (simulation diverged: MuJoCo's bad-qacc warning)"
        z = self.base_height()
        if z < self.min_base_height:
            return f"base height {z:.3f} m < {self.min_base_height:g} m"
        tilt = self.base_tilt()
        if tilt > self.max_tilt:
            return f"base tilt {math.degrees(tilt):.1f} deg > {math.degrees(self.max_tilt):g} deg"
        if d.ncon:
            pairs = d.contact.geom[: d.ncon]
            other = np.where(
                pairs[:, 0] == self._floor, pairs[:, 1], np.where(pairs[:, 1] == self._floor, pairs[:, 0], -1)
            )
            other = other[other >= 0]
            bad = other[self._robot_geom[other] & ~self._may_touch_floor[other]]
            if len(bad):
                return f"{mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, int(bad[0]))} touches the floor"
        return None

    # ------------------------------------------------------------------ gymnasium API
    def action_to_targets(self, action: np.ndarray) -> np.ndarray:
        """Joint position targets [rad] of the joint part of a (clipped) normalized action."""
        a = action[: self.n_joints].astype(float)
        nom = self.q_nominal[7:]
        return np.where(a >= 0, nom + a * (self._upper - nom), nom + a * (nom - self._lower))

    def _check_action(self, action) -> np.ndarray:
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ConfigurationError(f"action: not a numeric array ({exc})") from None
        if a.shape != self.action_space.shape:
            raise ConfigurationError(f"action: expected shape {self.action_space.shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            bad = np.flatnonzero(~np.isfinite(a)).tolist()
            raise ConfigurationError(f"action: non-finite entries at indices {bad}; nothing was applied")
        return np.clip(a, -1.0, 1.0)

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

    def _check_options(self, options: dict | None) -> dict:
        if options is None:
            return {}
        if not isinstance(options, dict):
            raise ConfigError(f"options must be a dict, got {type(options).__name__}")
        unknown = sorted(set(options) - self._option_keys)
        if unknown:
            raise ConfigError(
                f"reset options: unknown key(s) {unknown}; this environment takes {sorted(self._option_keys)}"
            )
        return options

    def _reference_for(self, options: dict) -> tuple[PlanReference | None, float]:
        """The Plan reference of this episode (reset's ``plan``, else ``reference_plan``) and its start time [s]."""
        if "plan" in options:
            ref = options["plan"]
            ref = ref if isinstance(ref, PlanReference) else PlanReference(ref, self.robot)
        elif "phase" in options and self.reference is None:
            raise ConfigError("reset options['phase'] needs a plan (options['plan'] or reference_plan)")
        else:
            ref = self.reference
        if ref is None:
            if self.reward == "imitation":
                raise ConfigError("reward='imitation' needs a plan: reference_plan=... or reset(options={'plan': ...})")
            return None, 0.0
        if "q" in options or "v" in options:
            raise ConfigError("reset options: give either a plan (reference-state init) or q/v, not both")
        if "phase" in options:
            return ref, ref.time_of(options["phase"])
        low, high = phase_range(self.reference_phase)
        return ref, ref.time_of(float(self.np_random.uniform(low, high)) if high > low else low)

    def _reset_to_reference(self, ref: PlanReference, t: float) -> None:
        """Put the simulation at the Plan's state at time ``t``, the hands it holds then welded."""
        q, v = ref.state(t)
        self.robot.to_mujoco(q, self.data, v)
        self.data.ctrl[:] = q[7:] if self.actuation == "position" else 0.0
        mujoco.mj_forward(self.model, self.data)
        for hand in self.grasps:
            if hand in ref.held(t):
                self._attach(hand)
        mujoco.mj_forward(self.model, self.data)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        options = self._check_options(options)
        super().reset(seed=seed)
        ref, t_ref = self._reference_for(options)
        self._reset_terrain(seed, options if ref is None else {**options, "terrain": ref.plan.terrain_object()})
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self._episode_reference, self._reference_t0 = ref, t_ref
        if ref is not None:
            self._reset_to_reference(ref, t_ref)
        else:
            q = self.robot.check_q(options["q"], "options['q']") if "q" in options else self.q_nominal.copy()
            v = self.robot.check_v(options["v"], "options['v']") if "v" in options else np.zeros(self.robot.nv)
            if self.reset_noise_scale > 0 and "q" not in options:
                noise = self.np_random.uniform(-self.reset_noise_scale, self.reset_noise_scale, self.n_joints)
                q[7:] = np.clip(q[7:] + noise, self._lower, self._upper)
            self.robot.to_mujoco(q, d, v)
            d.ctrl[:] = q[7:] if self.actuation == "position" else 0.0
            mujoco.mj_forward(m, d)
        self._n_physics += 1
        self._ratchet = Ratchet.start(self._progress())
        self._success_since: float | None = None
        self._progress_value = self._ratchet.last
        self._last_refused = []
        if self.render_mode == "human":
            self.render()
        return self._observation(), self._info(fall=None, success=False)

    def reference_time(self) -> float:
        """The Plan time [s] the episode is at (its reset phase's time plus the simulated time; 0 without a Plan)."""
        return self._reference_t0 + self.time if getattr(self, "_episode_reference", None) is not None else 0.0

    def torque_cost(self) -> float:
        """``mean_j (tau_j / tau_max_j)^2`` of the last physics step's actuator torques."""
        f = self.data.actuator_force[: self.n_joints]
        return float(f @ (f * self._inv_limit2)) / self.n_joints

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
            ratchet = self.progress_reward == "ratchet"
            stalled = ratchet and gain <= self.min_progress_rate * self.dt
            terms["reward_progress"] = self.progress_weight * (gain if ratchet else delta) / self.dt
            terms["reward_stall"] = -self.stall_penalty if stalled else 0.0
            terms["reward_alive"] = self.alive_reward if fall is None else 0.0
        else:
            terms.update(self._imitation_terms(q, v))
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

    def _imitation_terms(self, q, v) -> dict[str, float]:
        ref, t = self._episode_reference, self.reference_time()
        if q is None:  # a diverged simulation
            return dict.fromkeys(IMITATION_TERMS, 0.0)
        q_ref, v_ref = ref.state(t)
        held = [h for h in ref.held(t) if h in self.grasps]
        grasped = self.grasped()
        match = float(np.mean([grasped[h] for h in held])) if held else 1.0
        return imitation_terms(q, v, q_ref, v_ref, ref.frame_errors(q, t), match, self.imitation_weights)

    def step(self, action):
        a = self._check_action(action)
        self._last_refused = []
        for k, hand in enumerate(self.grasps):
            close = a[self.n_joints + k] > 0.0
            if not self.set_grasp(hand, close) and close:
                self._last_refused.append(hand)
        if self.actuation == "position":
            self.data.ctrl[:] = self.action_to_targets(a)
        else:  # motor actuators: the joint part of the action is the torque over its limit
            self.apply_torques(a[: self.n_joints] * self._limit)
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
        if self.render_mode == "rgb_array":
            if self._renderer is None:
                self._renderer = OffscreenRenderer(
                    self.model, self.data, width=self.width, height=self.height, camera=self.camera
                )
            return self._renderer.render()
        if self.render_mode == "human":
            if self._viewer is None and not self._viewer_failed:
                try:
                    self._viewer = HumanViewer(self.model, self.data)
                except RenderError as exc:  # degrade to a message, never crash the run
                    self._viewer_failed = True
                    warnings.warn(f"natmo: no human rendering: {exc}", RuntimeWarning, stacklevel=2)
            if self._viewer is not None:
                self._viewer.sync()
        return None

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
