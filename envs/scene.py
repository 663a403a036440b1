"""MuJoCo scenes built with ``MjSpec`` around the robot's one MJCF model.

The robot's bodies come first in every scene (so its ``qpos``/``qvel`` occupy the first ``nq``/
``nv`` entries, as :meth:`natmo.robot.Robot.to_mujoco` expects), followed by the terrain.
Joints are driven by position actuators, a PD at the physics rate:
``tau = kp (q_target - q) - kd q_dot``, clipped to the joint's torque limit, with
``kp = torque_limit / stiffness_angle`` (the joint reaches its torque limit at that error) and
``kd = 2 zeta sqrt(kp (armature + 0.5))`` (about critically damped for a 0.5 kg m^2 link).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from natmo.errors import ConfigError
from natmo.robot.config import GraspSpec
from natmo.world.surfaces import Bar, Patch, polygon_area

if TYPE_CHECKING:
    from natmo.robot.model import Robot

__all__ = [
    "ACTUATIONS",
    "PDGains",
    "robot_spec",
    "flat_ground_scene",
    "terrain_scene",
    "SceneNames",
    "grasp_bodies",
    "geom_name",
    "CAMERAS",
]


@dataclass(frozen=True)
class PDGains:
    """Gains of the joint position actuators.

    Attributes:
        stiffness_angle: Position error [rad] at which a joint's PD reaches its torque limit.
        damping_ratio: Damping ratio zeta of the PD.
    """

    stiffness_angle: float = 0.1
    damping_ratio: float = 1.0

    def gains(self, robot: Robot, armature: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-joint ``(kp [N m/rad], kd [N m s/rad])``."""
        kp = robot.torque_limit / self.stiffness_angle
        kd = 2.0 * self.damping_ratio * np.sqrt(kp * (armature + 0.5))
        return kp, kd


ACTUATIONS = ("position", "motor")
#: The fixed cameras every scene has (:func:`terrain_scene`).
CAMERAS = ("side", "oblique", "back", "track")
IMPRATIO = 50.0


def robot_spec(robot: Robot, *, gains: PDGains = PDGains(), actuation: str = "position") -> mujoco.MjSpec:
    """An ``MjSpec`` of the robot with one actuator per joint (named as the joint), in joint order.

    Args:
        robot: The robot.
        gains: PD gains of position actuators.
        actuation: ``"position"`` (a PD at the physics rate; the environments' default, for RL) or
            ``"motor"`` (the control is the joint torque [N m], clipped to the torque limit; the
            validator's whole-body controller drives these).
    """
    if actuation not in ACTUATIONS:
        raise ConfigError(f"actuation must be one of {ACTUATIONS}, got {actuation!r}")
    spec = mujoco.MjSpec.from_file(str(robot.config.model_path))
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # Elliptic friction cones with frictional constraints 50x stiffer than the normal ones (MuJoCo's
    # advice against slip): with the default soft pyramids a sole that pushes sideways at half its
    # friction limit creeps at ~4 cm/s (measured: a foot on a rung carrying the robot on a ladder).
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = IMPRATIO
    armature = robot.mj_model.dof_armature[robot.mj_dof_indices]
    kp, kd = gains.gains(robot, armature)
    for i, name in enumerate(robot.joint_names):
        act = spec.add_actuator()
        act.name = name
        act.target = name
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        if actuation == "position":
            act.set_to_position(kp=float(kp[i]), kv=float(kd[i]))
            act.ctrlrange = [float(robot.lower[i]), float(robot.upper[i])]
        else:
            act.set_to_motor()
            act.ctrlrange = [-float(robot.torque_limit[i]), float(robot.torque_limit[i])]
        act.ctrllimited = 1
        act.forcerange = [-float(robot.torque_limit[i]), float(robot.torque_limit[i])]
        act.forcelimited = 1
    return spec


def add_floor(spec: mujoco.MjSpec, friction: float):
    """An infinite floor plane at z = 0 named ``floor`` (sliding friction ``friction``); returns its geom."""
    floor = spec.worldbody.add_geom()
    floor.name = "floor"
    floor.type = mujoco.mjtGeom.mjGEOM_PLANE
    floor.size = [0.0, 0.0, 0.05]
    floor.contype = 1
    floor.conaffinity = 1
    floor.friction = [friction, 0.02, 0.001]
    return floor


def flat_ground_scene(robot: Robot, *, friction: float = 0.8, gains: PDGains = PDGains()) -> mujoco.MjModel:
    """The robot on an infinite flat floor at z = 0 (floor friction ``friction``)."""
    spec = robot_spec(robot, gains=gains)
    add_floor(spec, friction)
    light = spec.worldbody.add_light()
    light.pos = [0.0, 0.0, 4.0]
    light.dir = [0.0, 0.0, -1.0]
    return spec.compile()


# ---------------------------------------------------------------------------------------------
# Terrain-aware scenes (ladder, flat ground with a goal region)
# ---------------------------------------------------------------------------------------------

LADDER_BODY = "bars"  # the static body of every bar (rungs, rails, handrails): no collision with grasping hands


@dataclass(frozen=True)
class SceneNames:
    """Names of the elements :func:`terrain_scene` adds, for lookups in the compiled model.

    Attributes:
        floor: The floor plane geom.
        rungs: A ladder's rung geoms, bottom first (``rung_0``...).
        rails: A ladder's rail geoms.
        goal: The goal region (a visual-only geom) or None.
        welds: Grasp contact name -> its weld equality constraint (inactive until a grasp).
        cameras: Fixed cameras.
        surfaces: Terrain surface name -> its geom (patches, bars; the ground: the floor).
    """

    floor: str = "floor"
    rungs: tuple[str, ...] = ()
    rails: tuple[str, ...] = ()
    goal: str | None = None
    welds: dict[str, str] | None = None
    cameras: tuple[str, ...] = ()
    surfaces: dict[str, str] | None = None


def _look_at_quat(pos, target) -> list[float]:
    """Quaternion (w, x, y, z) of a MuJoCo camera at ``pos`` looking at ``target`` with world z up."""
    fwd = np.asarray(target, float) - np.asarray(pos, float)
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    mat = np.column_stack([right, up, -fwd])  # camera looks along its -z, y up
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, mat.flatten())
    return quat.tolist()


def grasp_bodies(robot: Robot, grasp: str) -> tuple[str, ...]:
    """Bodies of a hand: the body carrying the grasp frame's site and its descendants (MuJoCo names)."""
    m = robot.mj_model
    frame = robot.contact_spec(grasp).frame
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, frame)
    root = int(m.site_bodyid[sid])
    out = [root]
    for b in range(root + 1, m.nbody):
        if int(m.body_parentid[b]) in out:
            out.append(b)
    return tuple(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in out)


def geom_name(surface: str) -> str:
    """The MuJoCo geom name of a terrain surface (``"rung 3"`` -> ``"rung_3"``)."""
    return surface.replace(" ", "_")


def terrain_scene(
    robot: Robot,
    terrain,
    *,
    gains: PDGains = PDGains(),
    ctrl_limited: bool = True,
    actuation: str = "position",
) -> tuple[mujoco.MjModel, SceneNames]:
    """The robot in the scene of a planner :class:`~natmo.world.terrain.Terrain`.

    Built from the same ``Terrain`` value the planner uses, so both see identical geometry:

    * the floor: an infinite plane at ``terrain.floor`` with the terrain's ground friction;
    * every patch but the ground a box (a rectangle) or a convex mesh (another polygon) of its
      ``thickness`` below it, with its friction (``tread_1``, ``stone_left_3``, ``landing``...);
    * every bar (rungs, rails, handrails) a capsule of its radius between its ends, in one static
      body ``"bars"``: the hands do not collide with bars (a grasp is a weld, see below), the
      rest of the robot does;
    * every obstacle a box;
    * a visual-only disc marking the goal region;
    * one inactive weld equality per hand grasp (``grasp_<contact>``: the hand body to the
      world), switched on by the environment when the hand closes within tolerance of a bar;
    * fixed cameras: ``side`` (from -y), ``oblique`` (front-left, above), ``back`` (behind the
      robot) and ``track`` (follows the robot's centre of mass).

    Args:
        robot: The robot (its DOFs stay first in ``qpos``/``qvel``).
        terrain: The terrain.
        gains: Gains of the joints' position actuators.
        ctrl_limited: Keep the actuators' control range (joint range / torque limit).
        actuation: ``"position"`` or ``"motor"`` actuators (see :func:`robot_spec`).

    Returns:
        The compiled model and the names of what was added.
    """
    spec = robot_spec(robot, gains=gains, actuation=actuation)
    if not ctrl_limited:
        for act in spec.actuators:
            act.ctrllimited = 0
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960
    _add_floor_and_lights(spec, terrain)
    surfaces = _add_surfaces(spec, robot, terrain)
    goal = _add_goal(spec, terrain)
    views, targets = _views(terrain)
    cameras = _add_cameras(spec, views, targets)
    welds = _add_grasp_welds(spec, robot)
    model = spec.compile()
    names = [s.name for s in terrain.bars]
    rungs = tuple(geom_name(n) for n in names if n.startswith("rung "))
    rails = tuple(geom_name(n) for n in names if n.startswith("rail "))
    return model, SceneNames("floor", rungs, rails, goal, welds, cameras, surfaces)


def _add_floor_and_lights(spec: mujoco.MjSpec, terrain) -> None:
    """The checkered floor plane ``floor`` (the terrain's ground friction, at its floor height) and two lights."""
    tex = spec.add_texture()
    tex.name = "grid"
    tex.type = mujoco.mjtTexture.mjTEXTURE_2D
    tex.builtin = mujoco.mjtBuiltin.mjBUILTIN_CHECKER
    tex.rgb1 = [0.32, 0.34, 0.38]
    tex.rgb2 = [0.26, 0.28, 0.32]
    tex.width = 256
    tex.height = 256
    mat = spec.add_material()
    mat.name = "grid"
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    mat.texrepeat = [8.0, 8.0]
    mat.reflectance = 0.0
    floor = add_floor(spec, float(terrain.ground_friction))
    floor.material = "grid"
    floor.pos = [0.0, 0.0, float(terrain.floor)]
    for pos, diffuse in (([0.0, -2.0, 4.0], 0.6), ([2.0, 2.0, 4.0], 0.4)):
        light = spec.worldbody.add_light()
        light.pos = pos
        light.dir = (-np.asarray(pos) / np.linalg.norm(pos)).tolist()
        light.diffuse = [diffuse] * 3
        light.castshadow = False


def _add_surfaces(spec: mujoco.MjSpec, robot: Robot, terrain) -> dict[str, str]:
    """The terrain's patches (boxes or convex meshes), bars (capsules in the static body ``"bars"``,
    excluded from collisions with the grasping hands) and obstacles (boxes); surface -> geom name."""
    out: dict[str, str] = {}
    bars = spec.worldbody.add_body()
    bars.name = LADDER_BODY
    for s in terrain.surfaces:
        if isinstance(s, Patch) and s.infinite:
            out[s.name] = "floor"
            continue
        body = bars if isinstance(s, Bar) else spec.worldbody
        g = body.add_geom()
        g.name = geom_name(s.name)
        g.friction = [float(s.friction), 0.02, 0.001]
        g.contype = 1
        g.conaffinity = 1
        if isinstance(s, Bar):
            g.type = mujoco.mjtGeom.mjGEOM_CAPSULE
            g.fromto = [*map(float, s.a), *map(float, s.b)]
            g.size = [float(s.radius), 0.0, 0.0]
            g.rgba = [0.78, 0.55, 0.28, 1.0] if s.standable else [0.55, 0.38, 0.2, 1.0]
        elif isinstance(s, Patch):
            _patch_geom(spec, g, s, polygon_area)
        out[s.name] = g.name
    for o in terrain.obstacles:
        g = spec.worldbody.add_geom()
        g.name = geom_name(o.name)
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.pos = o.center.tolist()
        g.size = o.half_size.tolist()
        g.quat = [float(np.cos(o.yaw / 2)), 0.0, 0.0, float(np.sin(o.yaw / 2))]
        g.rgba = [0.7, 0.3, 0.3, 1.0]
    for grasp in _grasp_names(robot):
        for b in grasp_bodies(robot, grasp):
            ex = spec.add_exclude()
            ex.bodyname1 = b
            ex.bodyname2 = LADDER_BODY
    return out


def _patch_geom(spec: mujoco.MjSpec, g, patch, polygon_area) -> None:
    """A patch's solid: a box where it is a horizontal rectangle, else a convex mesh of its prism."""
    v = patch.vertices
    depth = max(float(patch.thickness), 0.01)
    g.rgba = [0.55, 0.6, 0.65, 1.0]
    edges = np.roll(v, -1, axis=0) - v
    rect = len(v) == 4 and abs(patch.normal[2]) > 1 - 1e-9 and abs(float(np.dot(edges[0], edges[1]))) < 1e-9
    if rect:
        lx, ly = float(np.linalg.norm(edges[0])), float(np.linalg.norm(edges[1]))
        yaw = float(np.arctan2(edges[0][1], edges[0][0]))
        c = patch.center
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.pos = [float(c[0]), float(c[1]), float(c[2]) - 0.5 * depth]
        g.size = [0.5 * lx, 0.5 * ly, 0.5 * depth]
        g.quat = [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]
        return
    mesh = spec.add_mesh()
    mesh.name = f"mesh_{g.name}"
    mesh.uservert = np.vstack([v, v - [0.0, 0.0, depth]]).flatten().tolist()
    g.type = mujoco.mjtGeom.mjGEOM_MESH
    g.meshname = mesh.name


def _add_goal(spec: mujoco.MjSpec, terrain) -> str:
    """The visual-only goal disc; its name."""
    goal = terrain.goal
    g = spec.worldbody.add_geom()
    g.name = "goal_region"
    g.type = mujoco.mjtGeom.mjGEOM_CYLINDER
    z = terrain.surface(goal.surface).height if goal.surface is not None else float(goal.position[2])
    g.pos = [float(goal.position[0]), float(goal.position[1]), z + 0.001]
    g.size = [float(goal.tolerance), 0.001, 0.0]
    g.contype = 0
    g.conaffinity = 0
    g.rgba = [0.2, 0.8, 0.3, 0.5]
    return g.name


def _views(terrain) -> tuple[dict, dict]:
    """Camera positions and targets framing the start, the surfaces and the goal."""
    pts = [np.zeros(3), np.asarray(terrain.goal.position, float)]
    pts += [s.center for s in terrain.surfaces if not getattr(s, "infinite", False)]
    pts = np.array(pts)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    mid = 0.5 * (lo + hi) + np.array([0.0, 0.0, 0.7])
    span = float(max(np.linalg.norm(hi[:2] - lo[:2]), 1.0))
    views = {
        "side": mid + np.array([-0.3, -2.6 - 0.6 * span, 0.3]),
        "oblique": mid + np.array([-1.8 - 0.4 * span, 1.8 + 0.4 * span, 1.0]),
        "back": np.array([lo[0] - 2.5, mid[1], mid[2] + 0.5]),
    }
    return views, {"side": mid, "oblique": mid, "back": mid}


def _add_cameras(spec: mujoco.MjSpec, views: dict, targets: dict) -> tuple[str, ...]:
    """Fixed cameras at ``views`` looking at ``targets``, then ``track`` (follows the CoM); their names."""
    cameras = []
    for name, pos in views.items():
        cam = spec.worldbody.add_camera()
        cam.name = name
        cam.pos = pos.tolist()
        cam.quat = _look_at_quat(pos, targets[name])
        cam.fovy = 50.0
        cameras.append(name)
    track = spec.worldbody.add_camera()
    track.name = "track"
    track.mode = mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM
    track.pos = [0.3, -3.0, 1.0]
    track.quat = _look_at_quat([0.3, -3.0, 1.0], [0.3, 0.0, 0.8])
    track.fovy = 45.0
    cameras.append("track")
    return tuple(cameras)


def _add_grasp_welds(spec: mujoco.MjSpec, robot: Robot) -> dict[str, str]:
    """One inactive weld (hand body to world) per hand grasp; grasp -> equality name."""
    welds = {}
    for grasp in _grasp_names(robot):
        eq = spec.add_equality()
        eq.name = f"grasp_{grasp}"
        eq.type = mujoco.mjtEq.mjEQ_WELD
        eq.objtype = mujoco.mjtObj.mjOBJ_BODY
        eq.name1 = grasp_bodies(robot, grasp)[0]
        eq.name2 = "world"
        eq.active = False
        welds[grasp] = eq.name
    return welds


def _grasp_names(robot: Robot) -> list[str]:

    return [n for n in robot.contact_names if isinstance(robot.contact_spec(n), GraspSpec)]
