"""Weight-shift primitives: the motion that frees a limb before a climbing move (paper eqs. 10-11).

A move of the climb (:mod:`~natmo.primitives.climbing`) lifts one limb, so its primitive starts
balanced without that limb. The step before it -- the planner's ``remove`` step -- shifts the
weight there within the stance that still holds the limb. A weight-shift primitive is that step,
optimized as the paper optimizes a primitive: from where the previous move ends (its end stance is
this move's start stance) to the configuration the move's primitive starts at, every contact held
throughout, via points ``t_0 .. t_m`` of the stance's coordinates ``eta``
(:func:`natmo.robot.coordinates_for`):

* prescribed: a smooth (quintic) blend of ``eta`` from one end to the other -- the CoM's horizontal
  path, the body yaw and roll, the head, the grippers;
* ``torque_vars`` (Table I ranks ``z_c`` first for the torque): the static ``tau^T tau`` of eq. 10;
* ``momentum_vars`` (Table I's ranking for ``L``: body roll and pitch, waist pitch, body yaw):
  ``L^T L`` of eq. 11 (backward differences), near the blend (``regularization``);
* inside the planner's admissible set: every via point passes the step planner's own validity
  test of that ``remove`` step (:class:`natmo.world.validity.StepValidity` on the ladder:
  collisions with rungs, rails and ground, joint limits, the base tilt, static equilibrium with
  margin >= 0) -- a constraint of the optimization (``admissible=`` of
  :func:`~natmo.primitives.posture.optimize_postures`).

The optimized coordinates' bounds are scaled by ``sin(pi s)`` along the shift (``ViaPoint.bounds_scale``):
the first and last via points are held at the two ends exactly, so the shift starts where the
previous move ends and ends where the next one starts, and the offsets grow and fade smoothly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from natmo.errors import ConfigError
from natmo.primitives.builders import climbing_terrain
from natmo.primitives.climbing import anchor_for, collision_checker, move_configurations
from natmo.primitives.posture import PostureResult, ViaPoint, optimize_postures
from natmo.primitives.primitive import Primitive, primitive_stats, stance_poses
from natmo.robot import Equilibrium, Robot, Stance, coordinates_for
from natmo.robot.holding import contact_error
from natmo.robot.roles import resolve_roles
from natmo.world.validity import StepValidity, max_tilt_deg

__all__ = [
    "DEFAULT_SHIFT_BOUNDS",
    "WeightShiftParams",
    "WeightShift",
    "shift_via_points",
    "shift_validity",
    "weight_shift_step",
    "shift_figures",
    "build_weight_shift_primitive",
]

#: Offsets from the blend the optimized coordinates may take at the shift's middle [m, rad].
DEFAULT_SHIFT_BOUNDS = {
    "com_z": (-0.05, 0.08),
    "body_roll": (-0.1, 0.1),
    "body_pitch": (-0.2, 0.2),
    "waist_pitch": (-0.2, 0.2),
    "body_yaw": (-0.1, 0.1),
}


@dataclass(frozen=True)
class WeightShiftParams:
    """Parameters of a weight-shift primitive.

    Attributes:
        duration: Duration [s].
        via_points: Number of via points (both ends included).
        torque_vars: Coordinates minimizing the static ``tau^T tau`` (eq. 10).
        momentum_vars: Coordinates minimizing ``L^T L`` (eq. 11).
        bounds: Offsets ``(name, low, high)`` from the blend at the shift's middle [m, rad].
        regularization: Weight of the offset from the blend beside ``L^T L``.
        max_change: Largest change of an optimized coordinate between via points [m, rad].
        max_iter: Iteration limit of each via point's solves.
    """

    duration: float = 2.0
    via_points: int = 6
    torque_vars: tuple[str, ...] = ("com_z",)
    momentum_vars: tuple[str, ...] = ("body_roll", "body_pitch", "waist_pitch", "body_yaw")
    bounds: tuple[tuple[str, float, float], ...] = tuple((k, *v) for k, v in DEFAULT_SHIFT_BOUNDS.items())
    regularization: float = 300.0
    max_change: float = 0.03
    max_iter: int = 6

    def __post_init__(self):
        if not isinstance(self.via_points, int) or self.via_points < 3:
            raise ConfigError(f"weight_shift: via_points must be an integer >= 3, got {self.via_points!r}")
        if not self.duration > 0:
            raise ConfigError(f"weight_shift: duration must be > 0, got {self.duration!r}")


@dataclass
class WeightShift:
    """A computed weight shift.

    Attributes:
        limb: The limb the shift frees (held throughout; the next move lifts it).
        result: The posture optimization's result.
        via_points: The schedule.
        stance: The stance held (the limb included).
        anchor_contact: A contact the next move holds; ``anchor_pose`` its placement.
        refused: ``(via point, reason)`` of every via point the planner's validity test refuses.
    """

    limb: str
    result: PostureResult
    via_points: list[ViaPoint]
    stance: Stance
    anchor_contact: str
    anchor_pose: pin.SE3
    refused: list[tuple[int, str]]


def shift_via_points(robot: Robot, stance: Stance, q_start, q_end, params: WeightShiftParams) -> list[ViaPoint]:
    """The via points of a shift: the stance's coordinates ``eta`` (:func:`~natmo.robot.coordinates_for`)
    blended from ``q_start``'s to ``q_end``'s, the optimized coordinates' bounds scaled by
    ``sin(pi s)`` (0 at both ends: held there)."""
    cs = coordinates_for(robot, stance)
    eta0, eta1 = cs.value(q_start), cs.value(q_end)
    out = []
    for t in np.linspace(0.0, params.duration, params.via_points):
        s = t / params.duration
        w = s**3 * (10 - 15 * s + 6 * s**2)
        scale = float(np.sin(np.pi * s)) if 0.0 < s < 1.0 else 0.0
        out.append(ViaPoint(float(t), stance, cs, eta0 + (eta1 - eta0) * w, "weight_shift", scale))
    return out


def shift_validity(robot: Robot, terrain, stance: Stance):
    """The step planner's validity test of a ``remove`` step in ``stance`` on ``terrain`` (balance included)."""
    surfaces = {n: terrain.surface_at(stance[n].pose.translation) for n in stance.names}
    tilt = max_tilt_deg(stance.names)
    return StepValidity(
        robot, collision_checker(robot, terrain), stance, surfaces=surfaces, min_margin=0.0, max_tilt_deg=tilt
    )


def weight_shift_step(
    robot: Robot, terrain, *, stance: Stance, limb: str, q_start, q_end, anchor: str, params=None
) -> WeightShift:
    """Optimize the weight shift from ``q_start`` to ``q_end`` within ``stance`` (see the module doc).

    Args:
        robot: The robot.
        terrain: The terrain the stance is on (the validity test's).
        stance: The contacts held, ``limb`` among them.
        limb: The limb the shift frees.
        q_start, q_end: The two ends (on ``stance``).
        anchor: A contact of ``stance`` the path is anchored to (the next move's anchor).
        params: :class:`WeightShiftParams`.

    Raises:
        ConfigError: ``limb`` or ``anchor`` not in the stance, an unknown coordinate name.
    """
    params = params or WeightShiftParams()
    for what, name in (("limb", limb), ("anchor", anchor)):
        if name not in stance:
            raise ConfigError(f"weight_shift: {what} {name!r} is not in the stance {list(stance.names)}")
    vps = shift_via_points(robot, stance, q_start, q_end, params)
    validity = shift_validity(robot, terrain, stance)
    res = optimize_postures(
        robot,
        vps,
        q_init=q_start,
        torque_vars=resolve_roles(robot, params.torque_vars),
        momentum_vars=resolve_roles(robot, params.momentum_vars),
        bounds={resolve_roles(robot, [n])[0]: (lo, hi) for n, lo, hi in params.bounds},
        equilibrium=True,
        regularization=params.regularization,
        max_change=params.max_change,
        max_iter=params.max_iter,
        admissible=lambda q: validity.check(q).ok,
    )
    refused = [(k, r.reason) for k, q in enumerate(res.q) if not (r := validity.check(q)).ok]
    return WeightShift(limb, res, vps, stance, anchor, stance[anchor].pose.copy(), refused)


def shift_figures(robot: Robot, shift: WeightShift, q_end) -> dict[str, float]:
    """Costs and checks of a shift: ``torque_integral`` (static, eq. 10's), ``L_peak``/``L_mean``,
    ``min_margin`` (every via point, the stance held), ``end_margin_without_limb`` (the end,
    balanced without the limb: >= 0), ``max_contact_error`` [m, rad], ``end_error`` (largest
    difference of the last configuration from ``q_end``) and ``via_points_refused_by_planner``."""
    res = shift.result
    lnorm = np.linalg.norm(res.momentum, axis=1) if len(res.q) else np.zeros(1)
    err = max(contact_error(robot, q, shift.stance) for q in res.q)
    free = Equilibrium(robot, shift.stance.without(shift.limb)).check(res.q[-1]).margin
    return {
        "torque_integral": res.torque_integral,
        "L_peak": float(lnorm.max()),
        "L_mean": float(lnorm.mean()),
        "min_margin": float(np.nanmin(res.margin)),
        "end_margin_without_limb": float(free),
        "max_contact_error": err,
        "end_error": float(np.max(np.abs(res.q[-1] - np.asarray(q_end)))),
        "via_points_refused_by_planner": len(shift.refused),
    }


def build_weight_shift_primitive(robot: Robot, spec):
    """Library builder for ``kind: weight_shift`` specs: the shift before the climbing move
    ``parameters.before``, from where ``parameters.after`` ends (see the module doc).

    Raises:
        ConfigError: A named move that is not a climbing spec, or whose end stance is not the
            start stance of the move it should precede.
        InfeasibleError: A stance out of reach or unbalanced.
    """
    params = spec.weight_shift_params()
    before, after = spec.move_spec("before"), spec.move_spec("after")
    terrain, name = climbing_terrain(before)
    limb, move = before.parameters["limb"], before.climbing_params()
    st0, q_end, *_ = move_configurations(robot, terrain.ladder, limb=limb, params=move, terrain=terrain)
    q_start = _after_end(robot, spec, after, terrain, st0)
    anchor = anchor_for(limb, st0.without(limb))
    shift = weight_shift_step(
        robot, terrain, stance=st0, limb=limb, q_start=q_start, q_end=q_end, anchor=anchor, params=params
    )
    res = shift.result
    cost = shift_figures(robot, shift, q_end) if len(res.q) else {}
    problems = _problems(shift, cost)
    res.failures.extend((-1, why) for why in problems)
    parameters = {
        "limb": limb,
        "before": before.name,
        "after": after.name,
        "terrain": str(name),
        "start": dict(move.start),  # levels as the climbing primitive states them (ground: -1)
        "to": move.to,
        "duration": params.duration,
        "via_points": params.via_points,
    }
    ok = res.success and len(res.q) == params.via_points
    return _primitive(robot, spec, shift, params, parameters, cost, ok)


def _problems(shift: WeightShift, cost: dict) -> list[str]:
    """Why a computed shift is refused: via points the planner refuses, an end unbalanced without
    the limb, a contact off its placement."""
    out = []
    if cost.get("via_points_refused_by_planner", 0):
        out.append(f"via points refused by the planner's validity test: {shift.refused[:2]}")
    if cost.get("end_margin_without_limb", 0.0) < 0.0:
        out.append(f"the end is not balanced without {shift.limb} (margin {cost['end_margin_without_limb']:.3g})")
    if cost.get("max_contact_error", 0.0) > 1e-6:
        out.append(f"a contact is off its placement by {cost['max_contact_error']:.3g}")
    return out


def _primitive(robot: Robot, spec, shift: WeightShift, params: WeightShiftParams, parameters, cost, ok):
    """The library record of a computed shift."""
    res, names = shift.result, list(shift.stance.names)
    return Primitive(
        name=spec.name,
        kind="weight_shift",
        path=res.q if len(res.q) else np.zeros((1, robot.nq)),
        times=res.times if len(res.q) else np.zeros(1),
        anchor_contact=shift.anchor_contact,
        anchor_pose=shift.anchor_pose,
        moving_contact=shift.limb,
        robot_hash=robot.model_hash,
        schedule=[{"phase": f"shift_off_{shift.limb}", "t_start": 0.0, "t_end": params.duration, "contacts": names}],
        stances=stance_poses([shift.stance]),
        coordinates={
            "all": list(shift.via_points[0].coords.names),
            "torque_vars": list(resolve_roles(robot, params.torque_vars)),
            "momentum_vars": list(resolve_roles(robot, params.momentum_vars)),
        },
        objective={
            "torque": "static tau^T tau per via point (eq. 10) over torque_vars",
            "momentum": "L^T L per via point (eq. 11, backward differences) over momentum_vars",
            "constraint": "every via point valid for the planner's remove step (collisions, limits, tilt, balance)",
            "bounds": {n: [lo, hi] for n, lo, hi in params.bounds},
            "regularization": params.regularization,
        },
        parameters=parameters,
        cost=cost,
        stats=primitive_stats(
            res, "instantaneous posture optimization: bounded Brent (tau), TRF least squares / SLSQP (L)"
        ),
        success=ok,
    )


def _after_end(robot: Robot, spec, after, terrain, stance: Stance):
    """Where the move ``after`` ends (its end configuration), its end stance checked to be ``stance``."""
    *_, st1, q1, _ = move_configurations(
        robot, terrain.ladder, limb=after.parameters["limb"], params=after.climbing_params(), terrain=terrain
    )
    same = sorted(st1.names) == sorted(stance.names) and all(
        st1[n].pose.isApprox(stance[n].pose, 1e-9) for n in stance.names
    )
    if not same:
        raise ConfigError(
            f"{spec.source}: parameters.after: {after.name} ends in {sorted(st1.names)} at other placements "
            f"than {spec.parameters['before']} starts in ({sorted(stance.names)}): not the move before it"
        )
    return q1
