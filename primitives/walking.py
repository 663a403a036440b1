"""One flat-ground walking step by instantaneous posture optimization (paper Fig. 7).

The step: the stance foot stays at its half-sitting place, the swing foot moves ``stride`` forward
along +x (from ``stride/2`` behind to ``stride/2`` ahead of the stance foot: a periodic step, so a
left step and a right step chain), lifting ``step_height`` on the way. A step up or down a flight
(``rise``) ends ``rise`` above the stance foot and starts ``start_rise`` above it (by default
``-rise``: the periodic step over the stance foot's tread); a turning step (``turn``) ends yawed
by ``turn`` from the stance foot and starts yawed by ``-turn`` (each foot turns ``2 turn``, the
body ``turn`` per step). Three phases with their own
:class:`~natmo.robot.Stance`: double support (both feet where they start), single support (the
stance foot; the swing foot's pose is a coordinate of the mode) and double support (both feet
where they end).

Prescribed coordinates (``eta1``):

* CoM path: ``x_c`` a minimum-jerk (quintic) blend over the whole step from the middle
  of the initial feet to the middle of the final feet; ``z_c`` the half-sitting height (less
  ``crouch``) above the lower foot held: through the first double support, to the stance foot's
  over the first half of single support, down to the end's over its second half where that is
  lower (a step down), to the end's during the second double support; ``y_c`` a quintic blend from between the
  feet to over the stance foot's centre during the first double support, held there during single
  support, and back between the feet during the second double support. The CoM stays over the
  stance sole through single support: a quasi-static step, statically balanced at every via point.
* Swing foot (single support): ``x``, ``y`` and its yaw quintics from start to end, ``z`` the smooth
  bump ``16 h s^2 (1-s)^2`` on a quintic from the start's height to the end's. A step up rises over
  the first half of the swing and moves forward after its first quarter (the toe comes over each
  riser above it); a step down the other way round. Sole flat.
* Body yaw half-way between the feet's, torso pitch, head, grippers and the arm joints not
  optimized at their half-sitting values.

Optimized (``eta2``), per via point by :func:`natmo.primitives.posture.optimize_postures`:
``torque_vars`` (default ``com_z``, eq. 10) and ``momentum_vars`` (default body roll and pitch,
the waist yaw, both shoulder pitches and elbows, eq. 11); a joint may be named by its role in the
robot's YAML (``waist_yaw``, see :mod:`natmo.robot.roles`). The *baseline* step
(``optimize=False``) holds them at their nominal values (``com_z`` at the half-sitting height).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from natmo.errors import ConfigError
from natmo.primitives.posture import PostureResult, ViaPoint, optimize_postures
from natmo.robot import Equilibrium, Robot, Stance, coordinates_for, make_contact, project
from natmo.robot.roles import resolve_roles, role_joint, side_of

__all__ = [
    "WalkingParams",
    "WalkingStep",
    "DEFAULT_TORQUE_VARS",
    "DEFAULT_MOMENTUM_VARS",
    "walking_via_points",
    "walking_step",
    "walking_metrics",
]

DEFAULT_TORQUE_VARS = ("com_z",)
# Joints by their role (natmo.robot.roles): walking_step maps them to the robot's joints.
DEFAULT_MOMENTUM_VARS = (
    "body_roll",
    "body_pitch",
    "waist_yaw",
    "right_shoulder_pitch",
    "right_elbow",
    "left_shoulder_pitch",
    "left_elbow",
)
#: Largest |rise| and |start_rise| of a step [m] (a stair riser is at most about 0.2 m).
MAX_RISE = 0.3
#: Largest |turn| of a step [rad].
MAX_TURN = 0.8
DEFAULT_BOUNDS = {
    "com_z": (-0.02, 0.03),  # keeps the stance knee >= ~15 deg, off the straight-leg singularity
    "body_roll": (-0.2, 0.2),
    "body_pitch": (-0.2, 0.2),
    "waist_yaw": (-0.5, 0.5),
    "right_shoulder_pitch": (-1.0, 1.0),
    "left_shoulder_pitch": (-1.0, 1.0),
    "right_elbow": (-1.0, 1.0),
    "left_elbow": (-1.0, 1.0),
}


@dataclass(frozen=True)
class WalkingParams:
    """Parameters of a walking step.

    Attributes:
        stride: Distance the swing foot moves forward [m].
        step_height: Peak lift of the swing foot [m], above its path from start to end height.
        rise: Height of the swing foot's end above the stance foot [m] (a step up a flight > 0,
            down < 0).
        start_rise: Height of its start above the stance foot [m]; None: ``-rise`` (the periodic
            step from the tread below to the tread above; 0: a step onto the next tread from
            beside the stance foot).
        turn: Yaw of the swing foot's end from the stance foot's [rad] (its start at ``-turn``;
            > 0 counter-clockwise).
        double_support: Duration of each double-support phase [s].
        single_support: Duration of the single-support phase [s].
        via_points: Number of via points (evenly spaced over the step).
        com_shift: Fraction of the way from between the feet to over the stance foot's centre
            that the CoM moves sideways.
        crouch: The nominal CoM this much below the half-sitting height above the lower foot [m]
            (a step from a tread below to one above: the rear foot a stride behind and a riser
            below is out of reach of a CoM any higher); the torque solve moves it within
            ``bounds``' ``com_z``.
        com_reach: With a value [m], the CoM stays within it of the stance foot's centre along x
            through single support (a long stride's, whose quintic would leave the sole): it moves
            there during the first double support, from there to its last such point during single
            support and on to between the end's feet during the second; None: the quintic over the
            whole step.
        foot_y: Lateral offset of each foot from the centre line [m] (the step planner's
            ``PlannerOptions.foot_y``, so that the primitive steps where the planner puts the feet);
            None: where half sitting puts them.
        torque_vars: Coordinates minimizing ``tau^T tau`` (joints by name or by role).
        momentum_vars: Coordinates minimizing ``L^T L`` (joints by name or by role).
        bounds: Offsets ``(low, high)`` from nominal for the optimized coordinates [m, rad].
        regularization: See :func:`~natmo.primitives.posture.optimize_postures`; 0 (the default)
            is the paper's pure ``L^T L``: the least-squares solver then takes the smallest change
            from the warm start that cancels L (the problem is under-determined: 7 variables, 3
            components of L). A positive weight pulls the set back toward nominal, which trades
            arm swing for waist yaw (measured: 1e-2 gives 1-2.5 deg of shoulder swing instead of 13-15).
        max_change: Largest change of an optimized coordinate from one via point to the next [m,
            rad] (:func:`~natmo.primitives.posture.optimize_postures`' trust region: no jumps
            between IK branches, no arm flicking from via point to via point); None: no limit.
        min_knee_deg: Both knees bent at least this much [deg] at every via point: the torque
            solve's admissible set (``admissible=`` of
            :func:`~natmo.primitives.posture.optimize_postures`), so that raising ``com_z`` for
            the torque does not stretch a leg into its singularity (the swing leg at lift-off and
            touchdown of a long stride); None: no such constraint.
    """

    stride: float = 0.25
    step_height: float = 0.05
    rise: float = 0.0
    start_rise: float | None = None
    turn: float = 0.0
    double_support: float = 0.25
    single_support: float = 0.8
    via_points: int = 70
    com_shift: float = 1.0
    crouch: float = 0.0
    com_reach: float | None = None
    foot_y: float | None = None
    torque_vars: tuple[str, ...] = DEFAULT_TORQUE_VARS
    momentum_vars: tuple[str, ...] = DEFAULT_MOMENTUM_VARS
    bounds: tuple[tuple[str, float, float], ...] = tuple((k, *v) for k, v in DEFAULT_BOUNDS.items())
    regularization: float = 0.0
    max_change: float | None = None
    min_knee_deg: float | None = None

    def __post_init__(self):
        for name in ("stride", "double_support", "single_support"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"walking: {name} must be > 0, got {getattr(self, name)!r}")
        if self.step_height < 0:
            raise ConfigError(f"walking: step_height must be >= 0, got {self.step_height!r}")
        for name, most in (("rise", MAX_RISE), ("start_rise", MAX_RISE), ("turn", MAX_TURN)):
            value = getattr(self, name)
            if value is not None and not abs(value) <= most:
                raise ConfigError(f"walking: {name} must be within +-{most}, got {value!r}")
        if self.com_reach is not None and not self.com_reach >= 0:
            raise ConfigError(f"walking: com_reach must be >= 0, got {self.com_reach!r}")
        if self.foot_y is not None and not self.foot_y > 0:
            raise ConfigError(f"walking: foot_y must be > 0, got {self.foot_y!r}")
        if not isinstance(self.via_points, int) or self.via_points < 3:
            raise ConfigError(f"walking: via_points must be an integer >= 3, got {self.via_points!r}")

    @property
    def duration(self) -> float:
        return 2 * self.double_support + self.single_support

    @property
    def start_height(self) -> float:
        """Height of the swing foot's start above the stance foot [m]."""
        return -self.rise if self.start_rise is None else self.start_rise


@dataclass
class WalkingStep:
    """A computed walking step.

    Attributes:
        side: ``"left"`` or ``"right"``: the swing foot.
        result: The posture optimization's result (``q``, costs, statistics).
        via_points: The schedule it was computed for.
        stance_foot, swing_foot: Contact names.
        anchor_pose: Placement of the stance foot (held throughout).
        optimized: Whether the objectives were optimized (False: the baseline).
    """

    side: str
    result: PostureResult
    via_points: list[ViaPoint]
    stance_foot: str
    swing_foot: str
    anchor_pose: pin.SE3
    optimized: bool

    def phases(self) -> list[dict]:
        """The contact schedule: ``[{"phase", "t_start", "t_end", "contacts"}]``."""
        out: list[dict] = []
        for vp in self.via_points:
            if not out or out[-1]["phase"] != vp.phase:
                out.append({"phase": vp.phase, "t_start": vp.time, "t_end": vp.time, "contacts": list(vp.stance.names)})
            out[-1]["t_end"] = vp.time
        return out


def _quintic(s):
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


#: The part of the swing over which a step up (down: the last part) changes the foot's height.
RISE_PHASE = 0.5
#: The part of a step up's swing before the foot moves forward (of a step down's after it has).
RISE_LEAD = 0.25
#: Ends within this height of each other [m] are level (rounding does not turn a flat step into a step up).
LEVEL = 1e-9


def swing_phases(s, z0: float, z1: float) -> tuple[float, float]:
    """``(horizontal, vertical)`` blends in [0, 1] of the swing foot at swing phase ``s`` in [0, 1]:
    a level step's one quintic; a step up rises over the first :data:`RISE_PHASE` of the swing
    and moves forward after the first :data:`RISE_LEAD` (the toe clears the riser ahead of it), a
    step down the other way round."""
    s = float(np.clip(s, 0.0, 1.0))
    if z1 > z0 + LEVEL:
        return float(_quintic((s - RISE_LEAD) / (1 - RISE_LEAD))), float(_quintic(s / RISE_PHASE))
    if z1 < z0 - LEVEL:
        return float(_quintic(s / (1 - RISE_LEAD))), float(_quintic((s - (1 - RISE_PHASE)) / RISE_PHASE))
    return float(_quintic(s)), 0.0


def swing_height(s, z0: float, z1: float, lift: float) -> float:
    """The swing foot's height at swing phase ``s`` in [0, 1]: from ``z0`` to ``z1`` (the vertical
    blend of :func:`swing_phases`) plus the bump ``16 lift s^2 (1-s)^2``."""
    s = float(np.clip(s, 0.0, 1.0))
    return z0 + (z1 - z0) * swing_phases(s, z0, z1)[1] + 16.0 * lift * s**2 * (1 - s) ** 2


def _yawed(pose: pin.SE3, yaw: float) -> pin.SE3:
    return pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, yaw) @ pose.rotation, pose.translation.copy())


def walking_via_points(robot: Robot, *, side: str, params: WalkingParams) -> tuple[list[ViaPoint], np.ndarray, pin.SE3]:
    """The via points of a step (prescribed and nominal coordinates per via point).

    Args:
        robot: The robot (needs the ``half_sitting`` posture and ``*_foot`` contacts).
        side: Swing foot, ``"left"`` or ``"right"``.
        params: Step parameters.

    Returns:
        The via points, the initial configuration (half sitting with the swing foot
        ``stride/2`` behind) and the stance foot's placement.

    Raises:
        ConfigError: Bad side.
        ProjectionError: The initial stance is out of reach.
    """
    if side not in ("left", "right"):
        raise ConfigError(f"walking: side must be 'left' or 'right', got {side!r}")
    p = params
    q_half = robot.posture("half_sitting")
    support_c, swing, start, end = _feet(robot, side, p, q_half)
    ds1 = Stance([support_c, make_contact(robot, swing, start)])
    ss = Stance([support_c])
    ds2 = Stance([support_c, make_contact(robot, swing, end)])
    sets = {id(st): coordinates_for(robot, st, arms="joints") for st in (ds1, ss, ds2)}
    com = _CoMPath(p, support_c.pose.translation, start.translation, end.translation, float(robot.com(q_half)[2]))
    # initial configuration: half sitting projected onto ds1 with the CoM between the feet
    c0 = sets[id(ds1)]
    eta0 = c0.value(q_half)
    eta0[c0.indices(["com_x", "com_y", "com_z"])] = com(0.0)
    eta0[c0.indices(["body_roll", "body_pitch", "body_yaw"])] = [0.0, 0.0, -p.turn / 2]
    q0 = project(robot, q_half, ds1, coordinates=c0, targets=eta0).q
    t1, t2 = p.double_support, p.double_support + p.single_support
    short = "lf" if side == "left" else "rf"
    rpy0 = pin.rpy.matrixToRpy(start.rotation)
    out = []
    for t in np.linspace(0.0, p.duration, p.via_points):
        if t < t1 - 1e-9:
            st, phase = ds1, "double_support_1"
        elif t <= t2 + 1e-9:
            st, phase = ss, "single_support"
        else:
            st, phase = ds2, "double_support_2"
        cs = sets[id(st)]
        eta = cs.value(q0)  # joints at their half-sitting values (q0 keeps them)
        eta[cs.indices(["com_x", "com_y", "com_z"])] = com(t)
        eta[cs.indices(["body_roll", "body_pitch", "body_yaw"])] = [0.0, 0.0, p.turn * (_quintic(t / p.duration) - 0.5)]
        if st is ss:
            u = (t - t1) / (t2 - t1)
            w = swing_phases(u, start.translation[2], end.translation[2])[0]
            pos = start.translation + (end.translation - start.translation) * w
            pos[2] = swing_height(u, start.translation[2], end.translation[2], p.step_height)
            eta[cs.indices([f"{short}_x", f"{short}_y", f"{short}_z"])] = pos
            eta[cs.indices([f"{short}_roll", f"{short}_pitch", f"{short}_yaw"])] = rpy0 + [0.0, 0.0, 2 * p.turn * w]
        out.append(ViaPoint(float(t), st, cs, eta, phase))
    return out, q0, support_c.pose.copy()


def _feet(robot: Robot, side: str, p: WalkingParams, q_half: np.ndarray):
    """``(stance foot's contact, swing foot's name, its start, its end)``: the swing foot's ends in
    the stance foot's frame, its half-sitting offset moved ``stride/2`` back (forward), raised
    ``start_height`` (``rise``), turned ``-turn/2`` (``+turn/2``) about the stance foot and yawed
    ``-turn`` (``+turn``)."""
    other = "right" if side == "left" else "left"
    swing, support = f"{side}_foot", f"{other}_foot"
    support_c = make_contact(robot, support, q=q_half)
    swing_half = make_contact(robot, swing, q=q_half).pose
    if p.foot_y is not None:  # both feet at the planner's lateral offset
        sign = 1.0 if side == "left" else -1.0
        pose = support_c.pose.copy()
        pose.translation[1] = -sign * p.foot_y
        support_c = make_contact(robot, support, pose)
        swing_half = swing_half.copy()
        swing_half.translation[1] = sign * p.foot_y
    s_pos = support_c.pose.translation
    lateral = swing_half.translation - s_pos

    def placed(ahead: float, height: float, yaw: float) -> pin.SE3:
        offset = pin.rpy.rpyToMatrix(0.0, 0.0, yaw / 2) @ (lateral + np.array([ahead, 0.0, 0.0]))
        return _yawed(pin.SE3(swing_half.rotation, s_pos + offset + np.array([0.0, 0.0, height])), yaw)

    return support_c, swing, placed(-p.stride / 2, p.start_height, -p.turn), placed(p.stride / 2, p.rise, p.turn)


class _CoMPath:
    """The prescribed CoM ``(x, y, z)`` at time ``t`` of a step (the module's docstring)."""

    def __init__(self, p: WalkingParams, support: np.ndarray, start: np.ndarray, end: np.ndarray, z_half: float):
        self.p, self.support = p, support
        self.mid0, self.mid1 = 0.5 * (support + start), 0.5 * (support + end)
        self.t1, self.t2 = p.double_support, p.double_support + p.single_support
        # the half-sitting height, less the crouch, above the lower foot held (the leg of the higher
        # one bends: a foot a tread below and half a stride behind is out of reach of a CoM any higher)
        self.z0, self.z1 = (z_half - p.crouch + min(0.0, h) for h in (p.start_height, p.rise))
        self.z_single = z_half - p.crouch
        self.z_down = min(self.z_single, self.z1)

    def __call__(self, t: float) -> list[float]:
        return [self.x(t, self.p.com_reach), self.y(t), self.z(t)]

    def x(self, t: float, reach: float | None) -> float:
        p, t1, t2 = self.p, self.t1, self.t2
        x0, x1 = self.mid0[0], self.mid1[0]
        if reach is None:
            return x0 + (x1 - x0) * _quintic(t / p.duration)
        near = self.support[0] + np.array([-reach, reach])
        a, b = (float(np.clip(self.x(tk, None), *near)) for tk in (t1, t2))
        if t < t1:
            return x0 + (a - x0) * _quintic(t / t1)
        if t <= t2:
            return a + (b - a) * _quintic((t - t1) / (t2 - t1))
        return b + (x1 - b) * _quintic((t - t2) / (p.duration - t2))

    def y(self, t: float) -> float:
        p, t1, t2 = self.p, self.t1, self.t2
        over = self.mid0[1] + (self.support[1] - self.mid0[1]) * p.com_shift
        if t < t1 - 1e-9:
            return self.mid0[1] + (over - self.mid0[1]) * _quintic(t / t1)
        if t <= t2 + 1e-9:
            return over
        return over + (self.mid1[1] - over) * _quintic((t - t2) / (p.duration - t2))

    def z(self, t: float) -> float:
        """Held through the first double support, to the single support's height over the first
        half of the swing (a step up's foot rises first), down to the end's over its second half
        where that is lower (a step down's foot goes down last), to the end's during the second
        double support."""
        t1, t2 = self.t1, self.t2
        if t <= t1:
            return self.z0
        if t <= t2:
            u = 2 * (t - t1) / (t2 - t1)
            return self.z0 + (self.z_single - self.z0) * _quintic(u) + (self.z_down - self.z_single) * _quintic(u - 1)
        return self.z_down + (self.z1 - self.z_down) * _quintic((t - t2) / (self.p.duration - t2))


def walking_step(robot: Robot, *, side: str, params: WalkingParams | None = None, optimize: bool = True) -> WalkingStep:
    """Compute one walking step.

    Args:
        robot: The robot.
        side: Swing foot, ``"left"`` or ``"right"``.
        params: Step parameters (default :class:`WalkingParams`).
        optimize: Minimize the objectives (True) or hold the variable sets at nominal (the baseline).

    Raises:
        ConfigError: Bad parameters or an unknown coordinate name in the variable sets.
    """
    params = params or WalkingParams()
    vps, q0, anchor = walking_via_points(robot, side=side, params=params)
    bounds = {resolve_roles(robot, [n])[0]: (lo, hi) for n, lo, hi in params.bounds}
    admissible = None
    if params.min_knee_deg is not None:
        knees = [7 + robot.joint_index(role_joint(robot, f"{s}_knee")) for s in ("left", "right")]
        least = np.radians(params.min_knee_deg)

        def admissible(q) -> bool:
            return bool(np.all(np.asarray(q)[knees] >= least))

    res = optimize_postures(
        robot,
        vps,
        q_init=q0,
        torque_vars=resolve_roles(robot, params.torque_vars) if optimize else (),
        momentum_vars=resolve_roles(robot, params.momentum_vars) if optimize else (),
        bounds=bounds,
        regularization=params.regularization,
        max_change=params.max_change,
        admissible=admissible,
    )
    other = "right" if side == "left" else "left"
    return WalkingStep(side, res, vps, f"{other}_foot", f"{side}_foot", anchor, optimize)


def walking_metrics(robot: Robot, step: WalkingStep) -> dict[str, float]:
    """Figures of a step: knee extension, arm swing, angular momentum, torque.

    Returns:
        ``knee_mean_deg``/``knee_min_deg`` (stance-leg knee angle; smaller is straighter),
        ``swing_knee_mean_deg``, ``arm_swing_right_deg``/``arm_swing_left_deg`` (peak-to-peak shoulder
        pitch), ``com_z_mean`` [m], ``L_peak``/``L_mean`` (|L| [kg m^2/s]), ``torque_integral``
        (integral of tau^T tau dt [N^2 m^2 s]), ``body_pitch_ptp_deg``, ``waist_yaw_ptp_deg``,
        ``min_static_margin`` (smallest static-equilibrium margin over the via points, each under its
        phase's stance: >= 0 means every via point could be held at rest, friction and torque limits
        included).
    """
    q = step.result.q

    def joint(role):
        return np.degrees(q[:, 7 + robot.joint_index(role_joint(robot, role))])

    knee = joint(f"{side_of(step.stance_foot)}_knee")
    tests: dict[int, Equilibrium] = {}
    margins = []
    for vp, qk in zip(step.via_points, q, strict=False):
        test = tests.setdefault(id(vp.stance), Equilibrium(robot, vp.stance))
        margins.append(test.check(qk).margin)
    lnorm = np.linalg.norm(step.result.momentum, axis=1)
    com_z = np.array([robot.com(qk)[2] for qk in q])
    pitch = np.degrees([pin.rpy.matrixToRpy(pin.Quaternion(qk[3:7]).toRotationMatrix())[1] for qk in q])
    return {
        "knee_mean_deg": float(knee.mean()),
        "knee_min_deg": float(knee.min()),
        "swing_knee_mean_deg": float(joint(f"{side_of(step.swing_foot)}_knee").mean()),
        "arm_swing_right_deg": float(np.ptp(joint("right_shoulder_pitch"))),
        "arm_swing_left_deg": float(np.ptp(joint("left_shoulder_pitch"))),
        "waist_yaw_ptp_deg": float(np.ptp(joint("waist_yaw"))),
        "body_pitch_ptp_deg": float(np.ptp(pitch)),
        "com_z_mean": float(com_z.mean()),
        "L_peak": float(lnorm.max()),
        "L_mean": float(lnorm.mean()),
        "torque_integral": step.result.torque_integral,
        "min_static_margin": float(min(margins)),
    }


def with_params(params: WalkingParams, **changes) -> WalkingParams:
    """A copy of ``params`` with fields changed."""
    return replace(params, **changes)
