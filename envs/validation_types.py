"""The options and reports of the Plan validator (:func:`natmo.envs.validation.validate`).

:class:`ValidateOptions` says how a Plan is executed, :class:`Push` is its robustness probe (an
impulse on the base), :class:`StepReport` and :class:`ValidationReport` say how it went. All four
are also importable from :mod:`natmo.envs.validation`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from natmo import checks
from natmo.envs.scene import CAMERAS
from natmo.envs.wbc import WBCSettings
from natmo.errors import ConfigError
from natmo.world.measures import MEASURES
from natmo.world.pace import check_comfort

__all__ = ["Push", "StepReport", "ValidationReport", "ValidateOptions"]


@dataclass(frozen=True)
class Push:
    """An impulse on the floating base: ``impulse`` [N s] (world axes) spread over ``duration`` [s]
    from simulated time ``time`` [s]."""

    time: float
    impulse: tuple[float, float, float]
    duration: float = 0.1


@dataclass
class StepReport:
    """What happened during one Plan step.

    Attributes:
        index: Step number (0-based).
        change: ``"add right_hand (rung 2)"``...
        duration: Executed duration [s].
        max_joint_error: Largest |q_ref - q| over joints and time [rad].
        rms_joint_error: RMS joint error over joints and time [rad].
        max_base_error: Largest base position error [m].
        max_com_error: Largest CoM tracking error |c_ref - c| [m].
        max_tilt_deg: Largest tilt of the base's z axis from vertical [deg].
        foot_slip: Largest horizontal drift of a loaded sole from where it was loaded [m]
            (``slip_foot`` names the sole).
        peak_torque_ratio: Largest |tau| / tau_max [-], and ``peak_torque_joint`` its joint.
        peak_torque: That torque [N m].
        friction_ratio: Largest |f_t| / (mu f_n) over the robot's contacts with the terrain that
            carry more than 5 % of the robot's weight [-].
        friction_margin: ``1 - friction_ratio`` [-] (< 0: sliding).
        cop_margin: Smallest distance of a fully loaded sole's centre of pressure (from MuJoCo's
            contact forces) to its sole's edge [m] (0: the sole is on an edge, rolling; ``inf``
            without such soles). Soles being loaded or unloaded (ramps) are not counted.
        grasp_margin: Smallest ``1 - |w_i| / bound_i`` of a weld's wrench (20 ms mean) [-]
            (< 0: over its bounds; ``inf`` without grasps).
        max_grasp_force: Largest grasp force component [N].
        qp_failures: Control steps whose QP had no solution; ``qp_relaxed``: solved only without the
            torque limits.
        feedforward_failures: Kept for compatibility (always equal to ``qp_failures``).
        contact_made: Whether the step's contact change was realized (None for a removal).
        message: Why the step failed, or "".
    """

    index: int
    change: str
    duration: float
    max_joint_error: float = 0.0
    rms_joint_error: float = 0.0
    max_base_error: float = 0.0
    max_com_error: float = 0.0
    max_tilt_deg: float = 0.0
    foot_slip: float = 0.0
    slip_foot: str = ""
    peak_torque_ratio: float = 0.0
    peak_torque_joint: str = ""
    peak_torque: float = 0.0
    friction_ratio: float = 0.0
    friction_margin: float = 1.0
    cop_margin: float = math.inf
    grasp_margin: float = math.inf
    max_grasp_force: float = 0.0
    qp_failures: int = 0
    qp_relaxed: int = 0
    feedforward_failures: int = 0
    contact_made: bool | None = None
    message: str = ""


@dataclass
class ValidationReport:
    """The outcome of :func:`validate`.

    Attributes:
        success: Every step completed, no fall, every planned contact made, grasps within bounds,
            the climb achieved.
        failures: Why not (empty on success).
        steps: Per-step reports.
        fell: The fall reason, or "".
        simulated_time: Simulated seconds [s].
        wall_time: Wall-clock seconds of the physics loop [s] (``real_time_factor`` = simulated / wall).
        base_rise: Base height gain from the first to the last state [m].
        planned_base_rise: The Plan's own base height gain, first to last configuration [m].
        climb_required: Planned feet height gain (ladder; 0 on flat ground) [m].
        peak_torques: Joint -> (peak |tau| [N m], limit [N m]).
        final_positions: Contact name -> world position of its frame at the end [m].
        controller: The controller and its settings, as text.
        video: Path of the written video, or None; ``video_message`` says why not.
        measures: The executed motion's measures (:data:`natmo.world.measures.MEASURES`: the
            simulated states at 50 Hz and MuJoCo's applied torques, over the executed steps; the final
            hold is not counted); ``planned_measures``: the same measures of the Plan as planned.
        reward: The run scored with its environment's reward (``LadderClimb-v0``/``FlatWalk-v0``
            defaults; :class:`natmo.envs.rewards.RewardScore`: one environment step per
            ``frame_skip`` physics steps, from the start until the first success or fall, as an
            episode): reward term -> its sum; ``reward_return`` their total, ``reward_steps`` the
            environment steps scored, ``reward_ended`` ``"success"``, ``"fall"`` or ``""``.
    """

    success: bool
    failures: list[str]
    steps: list[StepReport]
    fell: str = ""
    simulated_time: float = 0.0
    wall_time: float = 0.0
    base_rise: float = 0.0
    planned_base_rise: float = 0.0
    climb_required: float = 0.0
    peak_torques: dict[str, tuple[float, float]] = field(default_factory=dict)
    final_positions: dict[str, list[float]] = field(default_factory=dict)
    controller: str = ""
    video: Path | None = None
    video_message: str = ""
    measures: dict[str, float] = field(default_factory=dict)
    planned_measures: dict[str, float] = field(default_factory=dict)
    reward: dict[str, float] = field(default_factory=dict)
    reward_return: float = 0.0
    reward_steps: int = 0
    reward_ended: str = ""

    @property
    def tracking_error(self) -> list[float]:
        """Largest joint tracking error per step [rad]."""
        return [s.max_joint_error for s in self.steps]

    @property
    def foot_slip(self) -> float:
        """Largest foot slip over the plan [m]."""
        return max((s.foot_slip for s in self.steps), default=0.0)

    @property
    def friction_ratio(self) -> float:
        """Largest tangential/normal force ratio over the friction coefficient [-]."""
        return max((s.friction_ratio for s in self.steps), default=0.0)

    @property
    def com_error(self) -> float:
        """Largest CoM tracking error over the plan [m]."""
        return max((s.max_com_error for s in self.steps), default=0.0)

    @property
    def grasp_margin(self) -> float:
        """Smallest grasp margin over the plan [-] (inf without grasps)."""
        return min((s.grasp_margin for s in self.steps), default=math.inf)

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.simulated_time / self.wall_time if self.wall_time > 0 else math.inf

    def to_dict(self) -> dict[str, Any]:
        """A JSON-friendly summary (infinite margins as None)."""

        def clean(x):
            if isinstance(x, float) and not math.isfinite(x):
                return None
            if isinstance(x, dict):
                return {k: clean(v) for k, v in x.items()}
            if isinstance(x, list | tuple):
                return [clean(v) for v in x]
            return x

        d = clean(asdict(self))
        d["video"] = None if self.video is None else str(self.video)
        d["real_time_factor"] = clean(self.real_time_factor)
        return d

    def __str__(self) -> str:
        head = "SUCCESS" if self.success else "FAILED"
        lines = [
            f"validation: {head} ({len(self.steps)} steps, {self.simulated_time:.2f} s simulated, "
            f"{self.real_time_factor:.1f}x real time; {self.controller})"
        ]
        lines += [f"  failure: {f}" for f in self.failures]
        lines.append(
            "  step  change                     dur[s]  CoM err[m]  tilt[deg]  joint err[rad]  slip[m]"
            "  peak tau/limit         fric.margin  CoP margin[m]  grasp margin  contact"
        )

        def fmt(x, spec):
            return f"{x:{spec}}" if math.isfinite(x) else " " * (int(spec.split(".")[0]) - 1) + "-"

        for s in self.steps:
            made = {None: "-", True: "made", False: "NOT MADE"}[s.contact_made]
            qp = f"  QP failed x{s.qp_failures}" if s.qp_failures else ""
            lines.append(
                f"  {s.index:4d}  {s.change[:25]:25s}  {s.duration:6.2f}"
                f"  {s.max_com_error:10.4f}  {s.max_tilt_deg:9.2f}"
                f"  {s.max_joint_error:14.4f}  {s.foot_slip:7.4f}"
                f"  {s.peak_torque_ratio:5.2f} {s.peak_torque_joint:15s}"
                f"  {s.friction_margin:11.2f}  {fmt(s.cop_margin, '13.3f')}  {fmt(s.grasp_margin, '12.2f')}  {made}{qp}"
            )
        lines.append(
            f"  base rise {self.base_rise:+.3f} m (planned {self.planned_base_rise:+.3f} m; "
            f"climb required {self.climb_required:.3f} m)"
        )
        worst = sorted(self.peak_torques.items(), key=lambda kv: -kv[1][0] / kv[1][1])[:3]
        lines.append("  peak torques: " + ", ".join(f"{j} {p:.1f}/{lim:.0f} N m" for j, (p, lim) in worst))
        if self.measures:
            lines.append("  measure               planned    executed")
            pl, ex = self.planned_measures, self.measures
            lines += [f"  {m:18s}  {pl.get(m, math.nan):10.4g}  {ex[m]:10.4g}" for m in MEASURES if m in ex]
        if self.reward_steps:
            lines.append(
                f"  env reward: return {self.reward_return:.1f} over {self.reward_steps} env steps"
                f" ({self.reward_ended or 'no success or fall'})"
            )
        lines.append(f"  video: {self.video}" if self.video else f"  video: none ({self.video_message or 'not asked'})")
        return "\n".join(lines)


@dataclass(frozen=True)
class ValidateOptions:
    """How :func:`validate` executes a Plan; each field is also a keyword argument of :func:`validate`.

    Attributes:
        video: Write an ``.mp4`` or ``.gif`` of the run here (skipped with a message where no GL
            backend renders).
        camera, width, height, fps: Video camera (``side``, ``oblique``, ``back``, ``track``), size
            [pixels] and frame rate [1/s].
        contact_forces: Draw MuJoCo's contact forces in the video (the robot's weight is a 2 m arrow).
        settle: Time the final configuration is held after the last step [s].
        grasp_tolerance: Largest grasp-frame distance to a rung axis for a grasp to attach [m].
        grasp_speed: Largest grasp-frame speed relative to the rung for a grasp to attach [m/s].
        grasp_torquescale: How firmly a grasp weld holds the hand's orientation (1 as its position,
            0 not at all).
        foot_tolerance: Largest sole-frame distance to its planned placement for a foot contact [m].
        climb_tolerance: Allowed shortfall of the base rise against the climbed height [m].
        touchdown: A placed foot must touch the terrain, a reaching hand attach, within this time
            after its step ends [s].
        ramp: Duration of the load ramps at contact changes [s] (unloading ends with the step).
        settings: Gains and weights of the whole-body controller.
        solver: QP solver of the controller (``"daqp"``, or a qpsolvers name).
        time_scale: Execute every step this many times slower than its time stamps (> 0; 1 = as
            planned). For diagnosis only: the Plan's own timing is what is validated by default
            (see :func:`natmo.envs.timing.retime` to make a Plan's timing feasible).
        smoothing: The reference's Gaussian time filter [s] (see :class:`~natmo.envs.control.Trajectory`;
            it keeps the Plan's timing and every step's end configurations; 0: the plain spline),
            applied to the steps the quasi-static law timed; a time-optimal step's profile is
            tracked as it is (its accelerations are the ones its limits were checked at).
        timing: ``"plan"`` (default): execute the Plan's own stamps; ``"toppra"`` or
            ``"quasi-static"``: time the Plan anew first (:func:`natmo.world.pacing.time_plan`).
        comfort: With a new timing: the fraction of the time-optimal speed (None: the default).
        push: An impulse on the base (robustness probe), or None.
        mass_scale: Factor on every simulated link mass and inertia (the controller's model keeps
            the nominal ones).
        mass_noise: Relative per-link mass error, uniform in ``+-mass_noise`` (seeded by ``mass_seed``).
        mass_seed: Seed of ``mass_noise``.
    """

    video: str | Path | None = None
    camera: str = "side"
    width: int = 640
    height: int = 480
    fps: int = 25
    contact_forces: bool = True
    settle: float = 0.5
    grasp_tolerance: float = 0.03
    grasp_speed: float = 0.1
    grasp_torquescale: float = 1.0
    foot_tolerance: float = 0.03
    climb_tolerance: float = 0.05
    touchdown: float = 0.5
    ramp: float = 0.2
    settings: WBCSettings | None = None
    solver: str = "daqp"
    time_scale: float = 1.0
    smoothing: float = 0.1
    timing: str = "plan"
    comfort: float | None = None
    push: Push | None = None
    mass_scale: float = 1.0
    mass_noise: float = 0.0
    mass_seed: int = 0

    def check(self) -> None:
        """Refuse bad values (:class:`~natmo.errors.ConfigError`)."""
        for name in ("fps", "width", "height"):
            checks.positive_int(f"validate: {name}", getattr(self, name))
        checks.choice("validate: camera", self.camera, CAMERAS)  # not a video silently dropped

        for name in ("time_scale", "ramp", "touchdown"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ConfigError(f"validate: {name} must be a number > 0, got {value!r}")
        checks.nonneg_float("validate: settle", self.settle)
        checks.choice("validate: timing", self.timing, ("plan", "toppra", "quasi-static"))
        if self.comfort is not None:
            check_comfort(self.comfort, "validate: comfort")
        checks.positive_float("validate: mass_scale", self.mass_scale)
        checks.fraction("validate: mass_noise", self.mass_noise)
        checks.nonneg_int("validate: mass_seed", self.mass_seed)
