"""The simulator: natmo's robot in the MuJoCo scene of a planner terrain, as a physics service.

:class:`Simulator` owns the scene (:func:`natmo.envs.scene.terrain_scene`), the MuJoCo model and
data, the actuation (joint position targets or torques), the hands' grasp welds, the contact
queries (foot contacts, centres of pressure, friction ratio, grasp wrenches), site and base poses,
and the fall and divergence checks. The Gymnasium environments (:class:`natmo.envs.base.HumanoidEnv`,
which holds one as ``env.sim``) and the Plan validator (:mod:`natmo.envs.validation`) drive the
physics through it.

Physics: MuJoCo at the MJCF's time step (0.002 s, implicit-fast integrator, elliptic friction
cones); :meth:`Simulator.step_physics` advances it with the current controls. The terrain's
friction is the scene's: the ground plane and each rung carry their ``Terrain``'s sliding friction
(:meth:`Simulator.surface_friction`).

Grasps: a closing hand attaches to a rung -- a MuJoCo weld equality between the hand body and the
world, at the hand's current pose -- only if its grasp frame is within ``grasp_tolerance`` of the
rung's axis segment and slower than ``grasp_speed`` relative to it (:meth:`Simulator.set_grasp`;
:attr:`Simulator.grasp_refusal` says why a hand did not attach).

Falls (:meth:`Simulator.fall_reason`): the base (``WAIST``) below ``min_base_height`` above the
ground; the base's z axis tilted more than ``max_tilt_deg`` from vertical; a robot geom other than
a sole or a hand touching the floor; a non-finite state (diverged simulation).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from natmo.envs.scene import ACTUATIONS, PDGains, SceneNames, grasp_bodies, terrain_scene
from natmo.errors import ConfigError
from natmo.robot.config import FootSpec, GraspSpec
from natmo.robot.model import Robot
from natmo.world.terrain import Terrain

__all__ = ["Simulator", "SceneIndex", "segment_distance"]


def segment_distance(p: np.ndarray, center: np.ndarray, half_length: float) -> float:
    """Distance from point p to the segment along world y through ``center`` of half-length ``half_length``."""
    d = p - center
    y = min(max(d[1], -half_length), half_length)
    return float(math.sqrt(d[0] ** 2 + (d[1] - y) ** 2 + d[2] ** 2))


@dataclass(frozen=True)
class SceneIndex:
    """MuJoCo ids of what the simulator looks up in a compiled scene (:meth:`build`).

    Attributes:
        floor: The floor geom.
        rung_geoms: The rung geoms, bottom up (empty on flat ground).
        base_body: The floating base's body (the free joint's).
        robot_geom: Boolean mask over the geoms: the robot's.
        may_touch_floor: Boolean mask over the geoms: the soles' and the hands' (no fall when they touch the floor).
        foot_of_geom: Per geom, the index of the foot (in ``feet``) whose sole it belongs to, else -1.
        sole_geoms: Foot contact -> its sole's geoms.
        contact_site: Contact -> its frame's site (sole or grasp site).
        weld: Hand -> its grasp weld equality.
        feet, grasps: The robot's foot contacts and hand grasps, in the description's order.
    """

    floor: int
    rung_geoms: np.ndarray
    base_body: int
    robot_geom: np.ndarray
    may_touch_floor: np.ndarray
    foot_of_geom: np.ndarray
    sole_geoms: dict[str, np.ndarray]
    contact_site: dict[str, int]
    weld: dict[str, int]
    feet: tuple[str, ...]
    grasps: tuple[str, ...]

    @classmethod
    def build(cls, model: mujoco.MjModel, names: SceneNames, robot: Robot) -> SceneIndex:
        """Index a scene of :func:`~natmo.envs.scene.terrain_scene` (its robot's bodies first)."""
        m, r = model, robot
        gid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n)  # noqa: E731
        robot_geom = m.geom_bodyid < r.mj_model.nbody  # the robot's bodies come first (world = 0)
        robot_geom[m.geom_bodyid == 0] = False
        sole_geoms: dict[str, np.ndarray] = {}
        contact_site: dict[str, int] = {}
        allowed = np.zeros(m.ngeom, dtype=bool)
        for name in r.contact_names:
            spec = r.contact_spec(name)
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, spec.frame)
            contact_site[name] = sid
            if isinstance(spec, FootSpec):
                geoms = np.flatnonzero(m.geom_bodyid == m.site_bodyid[sid])
                sole_geoms[name] = geoms
                allowed[geoms] = True
            else:
                bodies = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in grasp_bodies(r, name)]
                allowed[np.isin(m.geom_bodyid, bodies)] = True
        feet = tuple(n for n in r.contact_names if isinstance(r.contact_spec(n), FootSpec))
        foot_of_geom = np.full(m.ngeom, -1, dtype=int)
        for k, foot in enumerate(feet):
            foot_of_geom[sole_geoms[foot]] = k
        return cls(
            floor=gid(names.floor),
            rung_geoms=np.array([gid(n) for n in names.rungs], dtype=int),
            base_body=int(m.jnt_bodyid[0]),  # the free joint's body: the floating base
            robot_geom=robot_geom,
            may_touch_floor=allowed,
            foot_of_geom=foot_of_geom,
            sole_geoms=sole_geoms,
            contact_site=contact_site,
            weld={g: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, w) for g, w in names.welds.items()},
            feet=feet,
            grasps=tuple(n for n in r.contact_names if isinstance(r.contact_spec(n), GraspSpec)),
        )


def _check_number(name: str, value) -> float:
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
        raise ConfigError(f"{name} must be a finite number >= 0, got {value!r}")
    return float(value)


class _ContactQueries:
    """The contact queries of :class:`Simulator` (a part of it: its model, data and index)."""

    model: mujoco.MjModel
    data: mujoco.MjData
    robot: Robot
    index: SceneIndex
    steps: int

    def _robot_terrain_contacts(self):
        """(contact index, contact) of MuJoCo's contacts between a robot geom and a terrain geom."""
        d, robot_geom = self.data, self.index.robot_geom
        for i in range(d.ncon):
            c = d.contact[i]
            if robot_geom[c.geom[0]] != robot_geom[c.geom[1]]:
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
        d, ix = self.data, self.index
        acc: dict[str, list] = {}
        f6 = np.zeros(6)
        for i, c in self._robot_terrain_contacts():
            k = max(ix.foot_of_geom[c.geom[0]], ix.foot_of_geom[c.geom[1]])
            if k < 0:
                continue
            mujoco.mj_contactForce(self.model, self.data, i, f6)
            if f6[0] <= 0:
                continue
            s = acc.setdefault(ix.feet[k], [np.zeros(3), 0.0])
            s[0] += f6[0] * c.pos
            s[1] += f6[0]
        out = {}
        for foot, (moment, fn) in acc.items():
            sid = ix.contact_site[foot]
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
            q: The robot's configuration (default: :meth:`Simulator.state`'s).
        """
        d, m, r = self.data, self.model, self.robot
        out: dict[str, np.ndarray] = {}
        if d.nefc == 0:
            return out
        if q is None:
            q = r.from_mujoco(d)[0]
        is_eq = d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        for hand, wid in self.index.weld.items():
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
        key = (id(self.data), self.data.time, self.steps)
        if self._fc_key == key:
            return self._fc_value
        ix = self.index
        out: dict[str, set[int]] = {f: set() for f in ix.feet}
        self._fc_key, self._fc_value = key, out
        n = self.data.ncon
        if n == 0:
            return out
        pairs = self.data.contact.geom[:n]
        for a, b in ((0, 1), (1, 0)):
            foot = ix.foot_of_geom[pairs[:, a]]
            hit = (foot >= 0) & ~ix.robot_geom[pairs[:, b]]
            for k in np.flatnonzero(hit):
                out[ix.feet[foot[k]]].add(int(pairs[k, b]))
        return out

    def floor_contact(self) -> int | None:
        """A robot geom that touches the floor and is neither a sole nor a hand, or None."""
        d, ix = self.data, self.index
        if not d.ncon:
            return None
        pairs = d.contact.geom[: d.ncon]
        other = np.where(pairs[:, 0] == ix.floor, pairs[:, 1], np.where(pairs[:, 1] == ix.floor, pairs[:, 0], -1))
        other = other[other >= 0]
        bad = other[ix.robot_geom[other] & ~ix.may_touch_floor[other]]
        return int(bad[0]) if len(bad) else None

    def surface_friction(self, geom: int) -> float:
        """The sliding friction coefficient of a geom (the terrain's: ground or rung)."""
        return float(self.model.geom_friction[geom, 0])


class _GraspWelds:
    """The hands' grasp welds of :class:`Simulator` (a part of it)."""

    model: mujoco.MjModel
    data: mujoco.MjData
    index: SceneIndex
    terrain: Terrain
    grasp_tolerance: float
    grasp_speed: float
    grasp_torquescale: float
    grasp_refusal: dict[str, str]

    def grasped(self) -> dict[str, bool]:
        """Hand contact name -> whether its grasp weld is on."""
        return {g: bool(self.data.eq_active[i]) for g, i in self.index.weld.items()}

    def nearest_rung(self, hand: str) -> tuple[int, float]:
        """(rung index, distance [m]) of the rung axis nearest a hand's grasp frame; (-1, inf) without rungs."""
        if self.terrain.ladder is None:
            return -1, math.inf
        p = self.data.site_xpos[self.index.contact_site[hand]]
        best, dist = -1, math.inf
        for rung in self.terrain.ladder.rungs:
            dd = segment_distance(p, rung.center, 0.5 * rung.length)
            if dd < dist:
                best, dist = rung.index, dd
        return best, dist

    def nearest_bar(self, hand: str) -> tuple[str, float]:
        """(name, distance [m]) of the graspable bar (rung, rail, handrail) whose axis is nearest a
        hand's grasp frame; ("", inf) on a terrain without bars."""
        p = self.data.site_xpos[self.index.contact_site[hand]]
        bars = [b for b in self.terrain.bars if b.graspable]
        if not bars:
            return "", math.inf
        best = min(bars, key=lambda b: b.distance(p))
        return best.name, best.distance(p)

    def grasp_speed_of(self, hand: str) -> float:
        """Speed of a hand's grasp frame relative to the (static) rungs [m/s]."""
        res = np.empty(6)
        sid = self.index.contact_site[hand]
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, sid, res, 0)
        return float(np.linalg.norm(res[3:]))

    def set_grasp(self, hand: str, close: bool) -> bool:
        """Close or open a hand; a closing hand attaches only near a rung and slow relative to it.

        The grasp frame must be within ``grasp_tolerance`` [m] of a rung's axis *and* move slower than
        ``grasp_speed`` [m/s] (a hand slammed onto a rung does not close on it); otherwise nothing
        attaches and :attr:`grasp_refusal` says why.

        Returns:
            Whether the hand is attached afterwards.
        """
        eq = self.index.weld[hand]
        d = self.data
        if not close:
            d.eq_active[eq] = 0
            return False
        if d.eq_active[eq]:
            return True
        _, dist = self.nearest_bar(hand)
        if dist > self.grasp_tolerance:
            self.grasp_refusal[hand] = f"{dist:.3f} m from the nearest bar's axis > {self.grasp_tolerance:g} m"
            return False
        speed = self.grasp_speed_of(hand)
        if speed > self.grasp_speed:
            self.grasp_refusal[hand] = f"moving at {speed:.3f} m/s > {self.grasp_speed:g} m/s relative to the rung"
            return False
        self.grasp_refusal.pop(hand, None)
        self.attach(hand)
        return True

    def attach(self, hand: str) -> None:
        """Weld a hand to the world at its current pose (no checks: :meth:`set_grasp` checks)."""
        eq = self.index.weld[hand]
        d, m = self.data, self.model
        body = int(m.eq_obj1id[eq])
        sid = self.index.contact_site[hand]
        # weld: the point eq_data[3:6] of body1 (the grasp site, body frame) is held at the world
        # point eq_data[0:3]; body1's orientation times eq_data[6:10] is held at the identity.
        m.eq_data[eq, 0:3] = d.site_xpos[sid]
        m.eq_data[eq, 3:6] = m.site_pos[sid]
        quat = np.empty(4)
        mujoco.mju_negQuat(quat, d.xquat[body])
        m.eq_data[eq, 6:10] = quat
        m.eq_data[eq, 10] = self.grasp_torquescale
        d.eq_active[eq] = 1


class Simulator(_ContactQueries, _GraspWelds):
    """A humanoid (natmo's robot) in the MuJoCo scene of a planner terrain.

    Args:
        robot: The robot.
        terrain: The planner ``Terrain`` whose scene is built (a ladder's rungs may later move:
            :meth:`set_terrain`).
        gains: Joint PD gains of ``actuation="position"`` (default :class:`~natmo.envs.scene.PDGains`).
        actuation: ``"position"`` (MuJoCo position actuators: a PD on joint targets at the physics
            rate, :meth:`set_joint_targets`) or ``"motor"`` (joint torques, :meth:`apply_torques`).
        grasp_tolerance: Largest distance from the grasp frame to a rung's axis at which a hand attaches [m].
        grasp_speed: Largest speed of the grasp frame relative to the rung at which a hand attaches [m/s].
        grasp_torquescale: The grasp weld's ``torquescale`` (MuJoCo): 1 holds the hand's orientation as
            firmly as its position, 0 leaves it free (a ball joint at the grasp point).
        min_base_height: Fall criterion: lowest base height above the ground [m].
        max_tilt_deg: Fall criterion: largest tilt of the base's z axis from vertical [deg].

    Attributes:
        model, data: The MuJoCo model and data (the robot's DOFs first in ``qpos``/``qvel``).
        names: The names of the scene's elements (:class:`~natmo.envs.scene.SceneNames`).
        index: Their MuJoCo ids (:class:`SceneIndex`).
        feet, grasps: The robot's foot contacts and hand grasps.
        grasp_refusal: Hand -> why its last closing did not attach.
        steps: Physics steps and resets so far (changes whenever the state may have).
    """

    def __init__(
        self,
        robot: Robot,
        terrain: Terrain,
        *,
        gains: PDGains | None = None,
        actuation: str = "position",
        grasp_tolerance: float = 0.03,
        grasp_speed: float = 0.1,
        grasp_torquescale: float = 1.0,
        min_base_height: float = 0.35,
        max_tilt_deg: float = 60.0,
    ):
        if actuation not in ACTUATIONS:
            raise ConfigError(f"actuation must be one of {ACTUATIONS}, got {actuation!r}")
        self.robot, self.terrain, self.actuation = robot, terrain, actuation
        self.grasp_tolerance = _check_number("grasp_tolerance", grasp_tolerance)
        self.grasp_speed = _check_number("grasp_speed", grasp_speed)
        self.grasp_torquescale = float(grasp_torquescale)
        self.min_base_height = _check_number("min_base_height", min_base_height)
        self.max_tilt = math.radians(max_tilt_deg)
        self.gains = gains if gains is not None else PDGains()
        self.model, self.names = terrain_scene(robot, terrain, gains=self.gains, actuation=actuation)
        self.data = mujoco.MjData(self.model)
        self.index = SceneIndex.build(self.model, self.names, robot)
        self.feet, self.grasps = self.index.feet, self.index.grasps
        self.grasp_refusal: dict[str, str] = {}
        self.steps = 0
        self._fc_key: tuple | None = None
        self._fc_value: dict[str, set[int]] = {}
        self._pin_data = robot.model.createData()  # workspace of grasp_wrenches
        self._inv_limit2 = 1.0 / robot.torque_limit**2

    # ------------------------------------------------------------------ state
    def reset(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """Reset the simulation (MuJoCo's ``mj_resetData``: time 0, grasps open) to the robot state (q, v)
        (Pinocchio's convention; v = 0 if None), the position targets holding q, and run the forward
        dynamics. Weld hands afterwards with :meth:`attach` and :meth:`forward`."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self.robot.to_mujoco(q, d, v)
        d.ctrl[:] = q[7:] if self.actuation == "position" else 0.0
        mujoco.mj_forward(m, d)
        self.steps += 1

    def forward(self) -> None:
        """Recompute the derived quantities (poses, contacts, forces) of the current state (``mj_forward``)."""
        mujoco.mj_forward(self.model, self.data)

    def attach_all(self, hands: Iterable[str]) -> None:
        """Weld each of ``hands`` at its current pose (:meth:`attach`), then :meth:`forward`."""
        for hand in hands:
            self.attach(hand)
        self.forward()

    def set_terrain(self, terrain: Terrain) -> None:
        """Switch to another terrain of the same scene: a ladder's rungs move to its rungs' positions.

        Raises:
            ConfigError: Another kind of terrain, or another number of rungs.
        """
        if terrain.kind != self.terrain.kind:
            raise ConfigError(f"set_terrain: a {terrain.kind.value!r} terrain in a {self.terrain.kind.value!r} scene")
        rungs = terrain.ladder.rungs if terrain.ladder is not None else ()
        if len(rungs) != len(self.index.rung_geoms):
            raise ConfigError(f"set_terrain: {len(rungs)} rungs in a scene of {len(self.index.rung_geoms)}")
        self.terrain = terrain
        for gid, rung in zip(self.index.rung_geoms, rungs, strict=True):
            self.model.geom_pos[gid] = rung.center

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The robot's (q, v) in Pinocchio's convention."""
        return self.robot.from_mujoco(self.data)

    @property
    def time(self) -> float:
        """Simulated time since the last reset [s]."""
        return float(self.data.time)

    @property
    def physics_dt(self) -> float:
        """The physics time step [s] (one :meth:`step_physics`)."""
        return float(self.model.opt.timestep)

    def base_pose(self) -> pin.SE3:
        """World placement of the floating base (``WAIST``)."""
        d, b = self.data, self.index.base_body
        return pin.SE3(d.xmat[b].reshape(3, 3).copy(), d.xpos[b].copy())

    def base_height(self) -> float:
        """Height of the floating base (``WAIST``) [m]."""
        return float(self.data.xpos[self.index.base_body][2])

    def base_tilt(self) -> float:
        """Angle of the base's z axis from vertical [rad]."""
        return math.acos(max(-1.0, min(1.0, self.data.xmat[self.index.base_body][8])))

    def site_position(self, contact: str) -> np.ndarray:
        """World position of a contact's frame (sole or grasp site) [m]."""
        return self.data.site_xpos[self.index.contact_site[contact]].copy()

    def site_pose(self, contact: str) -> pin.SE3:
        """World placement of a contact's frame (sole or grasp site)."""
        sid = self.index.contact_site[contact]
        return pin.SE3(self.data.site_xmat[sid].reshape(3, 3).copy(), self.data.site_xpos[sid].copy())

    @property
    def floor_geom(self) -> int:
        """MuJoCo id of the floor geom."""
        return self.index.floor

    @property
    def rung_geoms(self) -> np.ndarray:
        """MuJoCo ids of the rung geoms, bottom up (empty on flat ground)."""
        return self.index.rung_geoms

    @property
    def robot_geoms(self) -> np.ndarray:
        """Boolean mask over the scene's geoms: True for the robot's (read-only)."""
        view = self.index.robot_geom.view()
        view.flags.writeable = False
        return view

    def foot_of_geom(self, geom: int) -> str | None:
        """The foot contact whose sole a geom belongs to, or None."""
        k = int(self.index.foot_of_geom[geom])
        return self.feet[k] if k >= 0 else None

    # ------------------------------------------------------------------ actuation and stepping
    def set_joint_targets(self, q_target: np.ndarray) -> None:
        """Set the joint position targets [rad] (joints in Pinocchio order) of ``actuation="position"``."""
        if self.actuation != "position":
            raise ConfigError(f"set_joint_targets needs actuation='position', this simulator has {self.actuation!r}")
        self.data.ctrl[:] = q_target

    def apply_torques(self, tau: np.ndarray) -> None:
        """Set the joint torques [N m] (joints in Pinocchio order) of ``actuation="motor"`` for the next
        physics steps; the actuators clip them to the torque limits."""
        if self.actuation != "motor":
            raise ConfigError(f"apply_torques needs actuation='motor', this environment has {self.actuation!r}")
        self.data.ctrl[:] = tau

    def apply_base_force(self, force) -> None:
        """Apply an external force [N] (world axes) at the base's centre of mass until changed (0 to stop)."""
        self.data.xfrc_applied[self.index.base_body, :3] = force

    def step_physics(self, n: int = 1) -> None:
        """Advance the simulation ``n`` physics steps (:attr:`physics_dt` each) with the current controls."""
        for _ in range(n):
            mujoco.mj_step(self.model, self.data)
            self.steps += 1

    def joint_torques(self) -> np.ndarray:
        """The actuators' joint torques of the last physics step [N m] (joints in Pinocchio order)."""
        return self.data.actuator_force.copy()

    def torque_cost(self) -> float:
        """``mean_j (tau_j / tau_max_j)^2`` of the last physics step's actuator torques."""
        n = self.robot.n_joints
        f = self.data.actuator_force[:n]
        return float(f @ (f * self._inv_limit2)) / n

    # ------------------------------------------------------------------ falls
    def diverged(self) -> bool:
        """Whether the simulated state is not finite."""
        return not (np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel)))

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
        geom = self.floor_contact()
        if geom is not None:
            return f"{mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, geom)} touches the floor"
        return None
