"""Small hand-made Plans for exercising the validator without the step planner.

Each plan is built by whole-body projection (:func:`natmo.robot.project`) of every sample onto its
stance, with the centre of mass brought to a target at the same time: real kinematics, quasi-static
motions of a few seconds, in the planner's :class:`~natmo.world.plan.Plan` format. They are test
and demonstration material, not planner output:

* :func:`stand_plan`: standing still in double support.
* :func:`com_shift_plan`: the CoM moves from between the feet to over one foot and back.
* :func:`foot_step_plan`: CoM over the left foot, the right foot lifted, moved forward and placed.
* :func:`reach_grasp_plan`: on the ladder terrain, the right hand reaches a rung, grasps, and lets go.
* :func:`climb_rung_plan`: on the ladder, both hands grasp a rung, then both feet step onto the
  first rung (six steps). Quasi-static; not collision-checked by construction, but its defaults
  keep the legs clear of the next rung, and it completes in physics (the base rises by the rung's
  height).

Motions use minimum-jerk time scaling; samples are ``rate`` per second.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from natmo.errors import ConfigError
from natmo.robot import CoM, CoordinateSet, Stance, make_contact, project
from natmo.world.plan import ContactChange, Plan, PlanStep

if TYPE_CHECKING:
    from natmo.robot.model import Robot
    from natmo.world.terrain import Terrain

__all__ = ["stand_plan", "com_shift_plan", "foot_step_plan", "reach_grasp_plan", "climb_rung_plan", "min_jerk"]

FEET = ("left_foot", "right_foot")


def min_jerk(s):
    """Minimum-jerk time scaling of ``s`` in [0, 1] (zero velocity and acceleration at both ends)."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def _samples(duration: float, rate: float) -> np.ndarray:
    return np.linspace(0.0, duration, max(2, int(round(duration * rate)) + 1))


def _track(robot: Robot, q, stance_at, com_at, times, *, coordinates=None, max_iter: int = 100) -> np.ndarray:
    """Project each sample: ``stance_at(s)`` the stance and ``com_at(s)`` the CoM target at phase s
    (of ``coordinates``; default the CoM's xy)."""
    com = CoordinateSet(robot, [CoM("xy")]) if coordinates is None else coordinates
    path = []
    for t in times:
        s = float(min_jerk(t / times[-1]))
        q = project(robot, q, stance_at(s), coordinates=com, targets=com_at(s), max_iter=max_iter).q
        path.append(q)
    return np.array(path)


def _plan(robot: Robot, terrain: Terrain, steps: list[PlanStep]) -> Plan:
    return Plan(robot.model_hash, terrain.to_dict(), steps, sampler="hand-made", seed=None, robot=robot.config.name)


def _feet_stance(robot: Robot, q) -> Stance:
    return Stance.from_configuration(robot, q, FEET)


def stand_plan(robot: Robot, terrain: Terrain, *, duration: float = 2.0, rate: float = 50.0) -> Plan:
    """Stand still in half sitting for ``duration`` [s]; the step ends by 'adding' the right foot where it is."""
    q = robot.posture("half_sitting")
    feet = _feet_stance(robot, q)
    times = _samples(duration, rate)
    path = np.repeat(q[None, :], len(times), axis=0)
    change = ContactChange("add", "right_foot", feet["right_foot"].pose, "ground")
    return _plan(robot, terrain, [PlanStep({c.name: c.pose for c in feet.contacts}, change, path, times)])


def com_shift_plan(
    robot: Robot, terrain: Terrain, *, fraction: float = 0.7, duration: float = 1.5, rate: float = 50.0
) -> Plan:
    """Shift the CoM ``fraction`` of the way towards the left sole's centre and back (two steps).

    A ``fraction`` above about 1.6 puts the CoM outside the support polygon: kinematically valid
    (projection keeps the feet on the ground), dynamically infeasible.
    """
    q0 = robot.posture("half_sitting")
    feet = _feet_stance(robot, q0)
    left = feet["left_foot"].pose.translation[:2]
    c0 = robot.com(q0)[:2]
    c1 = c0 + fraction * (left - c0)
    times = _samples(duration, rate)
    go = _track(robot, q0, lambda s: feet, lambda s: c0 + s * (c1 - c0), times)
    back = _track(robot, go[-1], lambda s: feet, lambda s: c1 + s * (c0 - c1), times)
    poses = {c.name: c.pose for c in feet.contacts}
    keep = ContactChange("add", "right_foot", feet["right_foot"].pose, "ground")  # a no-op change: stays
    return _plan(robot, terrain, [PlanStep(poses, keep, go, times), PlanStep(poses, keep, back, times)])


def foot_step_plan(
    robot: Robot,
    terrain: Terrain,
    *,
    forward: float = 0.10,
    lift: float = 0.04,
    place_offset=(0.0, 0.0, 0.0),
    duration: float = 1.5,
    rate: float = 50.0,
) -> Plan:
    """Shift the CoM over the left foot, then lift the right foot, move it ``forward`` [m] and place it.

    Args:
        robot: The robot.
        terrain: The terrain recorded in the plan.
        forward: Step length along +x [m].
        lift: Swing height [m].
        place_offset: Added to the *planned* placement only (not to the motion): a non-zero value
            makes a plan that claims a contact its motion does not make.
        duration: Duration of each of the two steps [s].
        rate: Samples per second.
    """
    q0 = robot.posture("half_sitting")
    feet = _feet_stance(robot, q0)
    left, right = feet["left_foot"], feet["right_foot"]
    c0 = robot.com(q0)[:2]
    c1 = c0 + 0.8 * (left.pose.translation[:2] - c0)
    times = _samples(duration, rate)
    shift = _track(robot, q0, lambda s: feet, lambda s: c0 + s * (c1 - c0), times)
    start = right.pose

    def swing(s: float) -> Stance:
        p = start.translation + np.array([forward * s, 0.0, lift * np.sin(np.pi * s) ** 2])
        return Stance([left, right.at(pin.SE3(start.rotation, p))])

    moved = _track(robot, shift[-1], swing, lambda s: c1, times)
    placed = pin.SE3(start.rotation, start.translation + np.array([forward, 0.0, 0.0]) + np.asarray(place_offset))
    steps = [
        PlanStep(
            {c.name: c.pose for c in feet.contacts}, ContactChange("remove", "right_foot", None, "ground"), shift, times
        ),
        PlanStep({"left_foot": left.pose}, ContactChange("add", "right_foot", placed, "ground"), moved, times),
    ]
    return _plan(robot, terrain, steps)


def reach_grasp_plan(
    robot: Robot, terrain: Terrain, *, rung: int = 2, duration: float = 2.0, hold: float = 1.0, rate: float = 50.0
) -> Plan:
    """On a ladder: the right hand reaches rung ``rung`` (0-based), grasps it, holds, and releases.

    The grasp frame ends on the rung's axis 0.15 m right of the ladder's centre line, its y axis along
    the rung, the forearm horizontal; the feet stay and the CoM stays between them.
    """
    if terrain.ladder is None:
        raise ConfigError("reach_grasp_plan needs a ladder terrain")
    q0 = robot.posture("half_sitting")
    feet = _feet_stance(robot, q0)
    r = terrain.ladder.rungs[rung]
    target = pin.SE3(pin.utils.rpyToMatrix(0.0, -np.pi / 2, 0.0), np.asarray(r.center) + np.array([0.0, -0.15, 0.0]))
    start = robot.frame_placement(q0, robot.contact_spec("right_hand").frame)
    delta = pin.log6(start.actInv(target))
    c0 = robot.com(q0)[:2]
    # Raise the arm forward first so that projection passes in front of the body, not through it.
    q = q0.copy()
    times = _samples(duration, rate)

    def reach(s: float) -> Stance:
        return feet.with_contact(make_contact(robot, "right_hand", start * pin.exp6(s * delta)))

    path = _track(robot, q, reach, lambda s: c0, times)
    hold_times = _samples(hold, rate)
    grasped = feet.with_contact(make_contact(robot, "right_hand", target))
    held = _track(robot, path[-1], lambda s: grasped, lambda s: c0, hold_times)
    poses = {c.name: c.pose for c in feet.contacts}
    steps = [
        PlanStep(poses, ContactChange("add", "right_hand", target, f"rung {rung}"), path, times),
        PlanStep(
            {**poses, "right_hand": target},
            ContactChange("remove", "right_hand", None, f"rung {rung}"),
            held,
            hold_times,
        ),
    ]
    return _plan(robot, terrain, steps)


def _rung_poses(lad, hand_rung: int, hand_spread: float, foot_back: float) -> tuple[pin.SE3, ...]:
    """(right hand, left hand) grasping rung ``hand_rung``, (right foot, left foot) on rung 0."""
    grip = pin.utils.rpyToMatrix(0.0, -np.pi / 2, 0.0)
    rung_h = np.asarray(lad.rungs[hand_rung].center, float)
    rh = pin.SE3(grip, rung_h + [0.0, -hand_spread, 0.0])
    lh = pin.SE3(grip, rung_h + [0.0, hand_spread, 0.0])
    r0 = lad.rungs[0]
    top = np.asarray(r0.center, float) + [-foot_back, 0.0, r0.radius]
    rf1 = pin.SE3(np.eye(3), top + [0.0, -0.1, 0.0])
    lf1 = pin.SE3(np.eye(3), top + [0.0, 0.1, 0.0])
    return rh, lh, rf1, lf1


def _grasp_rung(robot: Robot, track, com2, q0, feet: Stance, poses, target: str) -> tuple[list[PlanStep], np.ndarray]:
    """The climb's first two steps (right hand, then left hand to the rung, the CoM kept); and the last q."""
    rh, lh = poses[:2]
    lf0, rf0 = feet["left_foot"].pose, feet["right_foot"].pose
    c0 = robot.com(q0)
    start = robot.frame_placement(q0, robot.contact_spec("right_hand").frame)
    d = pin.log6(start.actInv(rh))
    path, times = track(
        q0,
        lambda s: feet.with_contact(make_contact(robot, "right_hand", start * pin.exp6(s * d))),
        lambda s: c0[:2],
        com2,
    )
    steps = [
        PlanStep({"left_foot": lf0, "right_foot": rf0}, ContactChange("add", "right_hand", rh, target), path, times)
    ]
    st = feet.with_contact(make_contact(robot, "right_hand", rh))
    start = robot.frame_placement(path[-1], robot.contact_spec("left_hand").frame)
    d = pin.log6(start.actInv(lh))
    path, times = track(
        path[-1],
        lambda s: st.with_contact(make_contact(robot, "left_hand", start * pin.exp6(s * d))),
        lambda s: c0[:2],
        com2,
    )
    held = {"left_foot": lf0, "right_foot": rf0, "right_hand": rh}
    steps.append(PlanStep(held, ContactChange("add", "left_hand", lh, target), path, times))
    return steps, path[-1]


def _feet_onto_rung(robot: Robot, track, com3, q, feet: Stance, poses, *, com_forward: float, com_back: float):
    """The climb's last four steps, from both hands on the rung: CoM over the left foot, right foot
    onto rung 0, CoM up and forward, left foot onto rung 0."""
    rh, lh, rf1, lf1 = poses
    lf0, rf0 = feet["left_foot"].pose, feet["right_foot"].pose

    def mk(name, pose):
        return make_contact(robot, name, pose)

    steps = []
    all4 = feet.with_contact(mk("right_hand", rh)).with_contact(mk("left_hand", lh))
    ca = robot.com(q)
    cb = np.r_[lf0.translation[:2] + [0.03, -0.01], ca[2]]
    path, times = track(q, lambda s: all4, lambda s: ca + s * (cb - ca), com3)
    held = {"left_foot": lf0, "right_foot": rf0, "right_hand": rh, "left_hand": lh}
    steps.append(PlanStep(held, ContactChange("remove", "right_foot", None, "ground"), path, times))

    st3 = Stance([mk("left_foot", lf0), mk("right_hand", rh), mk("left_hand", lh)])

    def swing_r(s: float) -> Stance:
        return st3.with_contact(
            mk("right_foot", pin.SE3(np.eye(3), _bezier_step(rf0.translation, rf1.translation, 0.08, s)))
        )

    path, times = track(path[-1], swing_r, lambda s: cb, com3)
    held = {"left_foot": lf0, "right_hand": rh, "left_hand": lh}
    steps.append(PlanStep(held, ContactChange("add", "right_foot", rf1, "rung 0"), path, times))

    st4 = Stance([mk("left_foot", lf0), mk("right_foot", rf1), mk("right_hand", rh), mk("left_hand", lh)])
    cc = np.r_[cb[0] + com_forward * (rf1.translation[0] - cb[0]), cb[1] + 0.5 * (-0.05 - cb[1]), cb[2] + 0.05]
    path, times = track(path[-1], lambda s: st4, lambda s: cb + s * (cc - cb), com3)
    held = {"left_foot": lf0, "right_foot": rf1, "right_hand": rh, "left_hand": lh}
    steps.append(PlanStep(held, ContactChange("remove", "left_foot", None, "ground"), path, times))

    st5 = Stance([mk("right_foot", rf1), mk("right_hand", rh), mk("left_hand", lh)])
    cd = np.r_[rf1.translation[0] - com_back, 0.0, cb[2] + (rf1.translation[2] - rf0.translation[2])]

    def swing_l(s: float) -> Stance:
        return st5.with_contact(
            mk("left_foot", pin.SE3(np.eye(3), _bezier_step(lf0.translation, lf1.translation, 0.08, s)))
        )

    path, times = track(path[-1], swing_l, lambda s: cc + s * (cd - cc), com3)
    held = {"right_foot": rf1, "right_hand": rh, "left_hand": lh}
    steps.append(PlanStep(held, ContactChange("add", "left_foot", lf1, "rung 0"), path, times))
    return steps


def _bezier_step(p0: np.ndarray, p3: np.ndarray, clearance: float, s: float) -> np.ndarray:
    """A swing-foot path from p0 to p3 rising above both by ``clearance`` [m] (cubic Bezier)."""
    top = max(p0[2], p3[2]) + clearance
    p1 = np.array([p0[0], p0[1], top])
    p2 = np.array([p3[0], p3[1], top])
    return (1 - s) ** 3 * p0 + 3 * (1 - s) ** 2 * s * p1 + 3 * (1 - s) * s**2 * p2 + s**3 * p3


def climb_rung_plan(
    robot: Robot,
    terrain: Terrain,
    *,
    hand_rung: int = 3,
    hand_spread: float = 0.25,
    start_x: float = 0.05,
    foot_back: float = 0.05,
    com_forward: float = 0.3,
    com_back: float = 0.05,
    duration: float = 2.0,
    rate: float = 50.0,
) -> Plan:
    """On a ladder: grasp rung ``hand_rung`` with both hands, then put both feet on the first rung.

    Steps: right hand to the rung, left hand to the rung, CoM over the left foot (remove the right
    foot), right foot onto rung 0, CoM up and ``com_forward`` of the way towards the right foot
    (remove the left foot), left foot onto rung 0 while the CoM rises by the rung's height to
    ``com_back`` [m] behind the rung foot. The robot starts ``start_x`` [m] forward of the origin
    (half sitting); hands ``+-hand_spread`` [m] from the ladder's centre line, feet +-0.1 m, the sole
    centre ``foot_back`` [m] behind the rung axis. The defaults keep the shanks clear of rung 1
    (checked against the MuJoCo scene's geometry in the tests): with the sole 2 cm behind the axis
    and the CoM halfway to the rung foot, the rung foot's shank passes 6 cm into rung 1.
    """
    if terrain.ladder is None:
        raise ConfigError("climb_rung_plan needs a ladder terrain")
    times = _samples(duration, rate)
    com2, com3 = CoordinateSet(robot, [CoM("xy")]), CoordinateSet(robot, [CoM("xyz")])

    def track(q, stance_at, com_at, coords):
        return _track(robot, q, stance_at, com_at, times, coordinates=coords, max_iter=150), times

    q0 = robot.posture("half_sitting")
    q0[0] += start_x
    feet = _feet_stance(robot, q0)
    poses = _rung_poses(terrain.ladder, hand_rung, hand_spread, foot_back)
    steps, q = _grasp_rung(robot, track, com2, q0, feet, poses, f"rung {hand_rung}")
    steps += _feet_onto_rung(robot, track, com3, q, feet, poses, com_forward=com_forward, com_back=com_back)
    return _plan(robot, terrain, steps)
