"""The contacts' state during a Plan validation (:class:`ContactBook`): which limbs are held and how
loaded, which are placed and waiting for touchdown or for their grasp to attach, the grasp welds'
wrenches against their bounds (:class:`GraspWatch`), and the soles' geometry for the reports."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from natmo.envs.wbc import ContactLoad, SwingTarget
from natmo.robot.config import FootSpec, GraspSpec
from natmo.robot.contacts import make_contact
from natmo.world.terrain import with_friction

if TYPE_CHECKING:
    from natmo.envs.simulator import Simulator
    from natmo.envs.validation_types import StepReport, ValidateOptions
    from natmo.robot.model import Robot
    from natmo.world.terrain import Terrain

__all__ = ["ContactBook", "GraspWatch", "Limb", "sole_box", "box_margin"]


class Limb:
    """The controller-side state of one contact: held (with a load factor), pending, or free."""

    __slots__ = ("contact", "load", "rate", "anchor", "pose")

    def __init__(self, contact, load: float, anchor, pose=None):
        self.contact = contact
        self.load = load
        self.rate = 0.0  # d(load)/dt [1/s]
        self.anchor = anchor  # sole xy where it was loaded (slip reference)
        self.pose = pose  # frame placement where it was loaded (the controller holds it there)


@dataclass
class GraspWatch:
    """The grasp welds' wrenches against their bounds (20 ms means), for the step reports."""

    bounds: dict[str, np.ndarray]  # hand -> |wrench| bounds (force, moment)
    hist: dict[str, deque] = field(default_factory=dict)
    reported: set[tuple[int, str]] = field(default_factory=set)  # (step, hand) already over its bounds
    world: dict[str, np.ndarray] = field(default_factory=dict)  # hand -> weld force, world axes [N] (video)
    load: float = 0.0  # the latest largest |w_i| / bound_i of the welds (20 ms means) [-]

    def __post_init__(self):
        self.hist = {h: deque(maxlen=10) for h in self.bounds}

    def measure(self, sim: Simulator, q, rep: StepReport, failures: list[str]) -> None:
        self.world.clear()
        self.load = 0.0
        for h, w in sim.grasp_wrenches(q).items():
            self.world[h] = sim.site_pose(h).rotation @ w[:3]
            self.hist[h].append(w)
            mean = np.mean(self.hist[h], axis=0)
            use = np.abs(mean) / self.bounds[h]
            self.load = max(self.load, float(use.max()))
            rep.grasp_margin = min(rep.grasp_margin, 1.0 - float(use.max()))
            rep.max_grasp_force = max(rep.max_grasp_force, float(np.max(np.abs(w[:3]))))
            if use.max() > 1.0 and (rep.index, h) not in self.reported:
                self.reported.add((rep.index, h))
                axis = int(np.argmax(use))
                what = ("force", "moment")[axis // 3] + " " + "xyz"[axis % 3]
                unit = "N" if axis < 3 else "N m"
                failures.append(
                    f"step {rep.index}: {h}'s grasp carries {what} {abs(mean[axis]):.1f} {unit} > its bound "
                    f"{self.bounds[h][axis]:g} {unit} (20 ms mean, t = {sim.time:.2f} s)"
                )


class ContactBook:
    """The contacts of one validation, as the controller sees them.

    A contact is *held* (a :class:`Limb` in :attr:`held`, loaded by a factor that ramps), *pending*
    (placed, waiting for touchdown or for its grasp to attach: :attr:`pending`, ``name -> (step,
    deadline [s], contact, target pose)``) or free. Contacts not made are reported in the step
    reports (``reports``) and the run's ``failures``, both the run's own lists.
    """

    def __init__(
        self,
        sim: Simulator,
        robot: Robot,
        terr: Terrain,
        opts: ValidateOptions,
        reports: list[StepReport],
        failures: list[str],
    ):
        self.sim, self.robot, self.terr, self.opts = sim, robot, terr, opts
        self.reports, self.failures = reports, failures
        self.feet = {n for n in robot.contact_names if isinstance(robot.contact_spec(n), FootSpec)}
        self.grasps = GraspWatch(
            {
                n: np.concatenate([s.force_limit, s.moment_limit])
                for n in robot.contact_names
                if isinstance(s := robot.contact_spec(n), GraspSpec)
            }
        )
        self.sole_box = {f: sole_box(robot, f) for f in self.feet}
        self.held: dict[str, Limb] = {}
        self.pending: dict[str, tuple[int, float, Any, Any]] = {}

    def hold_initial(self, stance) -> None:
        """Hold the first stance's contacts, fully loaded (a hand whose grasp does not attach is left
        free: the first step reports it missing)."""
        sim = self.sim
        for c in stance.contacts:
            if c.name in self.grasps.bounds and not sim.set_grasp(c.name, True):
                continue  # reported as missing by the first step
            self.held[c.name] = Limb(c, 1.0, sim.site_position(c.name)[:2], sim.site_pose(c.name))

    def frame_id(self, name: str) -> int:
        return self.robot.frame_id(self.robot.contact_spec(name).frame)

    def loads(self) -> list[ContactLoad]:
        """The held contacts and their loads, for the controller."""
        return [ContactLoad(limb.contact, limb.load, limb.pose) for limb in self.held.values()]

    def load_limb(self, name: str, contact, rep_index: int) -> None:
        """Hold a contact from now on, its load ramping up from 0."""
        sim = self.sim
        limb = Limb(contact, 0.0, sim.site_position(name)[:2], sim.site_pose(name))
        limb.rate = 1.0 / self.opts.ramp
        self.held[name] = limb
        if self.reports[rep_index].contact_made is None:
            self.reports[rep_index].contact_made = True

    def release(self, name: str) -> None:
        self.held.pop(name, None)
        if name in self.grasps.bounds:
            self.sim.set_grasp(name, False)

    def not_made(self, k_step: int, name: str, why: str) -> None:
        rep = self.reports[k_step]
        rep.contact_made = False
        rep.message = f"planned contact not made: {name} {why}"
        self.failures.append(f"step {k_step}: {rep.message}")

    def check_pending(self) -> None:
        """Load the pending contacts that touched down or attached; fail those past their deadline."""
        touching = self.sim.foot_contacts()
        for name, (k_step, deadline, contact, _) in list(self.pending.items()):
            made = bool(touching.get(name)) if name in self.feet else self.sim.set_grasp(name, True)
            if made:
                del self.pending[name]
                self.load_limb(name, contact, k_step)
            elif self.sim.time > deadline:
                del self.pending[name]
                limit = self.opts.touchdown
                why = (
                    f"placed but not touching within {limit} s"
                    if name in self.feet
                    else f"did not attach within {limit} s ({self.sim.grasp_refusal.get(name, 'refused')})"
                )
                self.not_made(k_step, name, why)

    def placed(self, name: str, pose: pin.SE3):
        """The contact ``name`` at ``pose``, with the terrain's friction there."""
        return with_friction(make_contact(self.robot, name, pose), self.terr)

    def enter_stance(self, idx: int, stance, rep: StepReport) -> None:
        """Hold the stance's contacts (grasps attach now), release those it lacks, report missing ones."""
        missing = []
        for c in stance.contacts:
            if c.name in self.held:
                self.held[c.name].contact = c
            elif c.name not in self.pending:
                if c.name in self.grasps.bounds and self.sim.set_grasp(c.name, True):
                    self.load_limb(c.name, c, idx)
                else:
                    missing.append(c.name)
        for name in [n for n in self.held if n not in stance]:  # held but not in the plan's stance: released
            self.release(name)
        if missing:
            rep.message = f"stance contact(s) not in place at the start: {', '.join(missing)}"
            self.failures.append(f"step {idx}: {rep.message}")

    def realize(self, idx: int, ch, target: pin.SE3, rep: StepReport) -> None:
        """At the end of an ``add`` step: load the contact if it is in place, or wait for it (pending)."""
        sim, name = self.sim, ch.name
        contact = self.placed(name, target)
        if name in self.held:
            self.held[name].contact = contact
            rep.contact_made = True
            return
        gap = float(np.linalg.norm(sim.site_position(name) - target.translation))
        where = ch.target or "its pose"
        if name in self.feet:
            if gap > self.opts.foot_tolerance:
                touching = ", touching" if sim.foot_contacts().get(name) else ", not touching"
                self.not_made(idx, name, f"at {where} (its frame is {gap:.3f} m away{touching})")
                return
            made = bool(sim.foot_contacts().get(name))
        else:
            if gap > self.opts.grasp_tolerance:
                self.not_made(idx, name, f"at {where} (its frame is {gap:.3f} m from the planned grasp)")
                return
            made = sim.set_grasp(name, True)
        if made:
            self.load_limb(name, contact, idx)
        else:
            self.pending[name] = (idx, sim.time + self.opts.touchdown, contact, target)

    def update_loads(self, unload: str | None, t_unload: float, ramp: float, t: float, dt: float) -> None:
        """Ramp the held contacts' loads over ``dt``; start unloading ``unload`` (over ``ramp``) once
        ``t >= t_unload``."""
        if unload is not None and unload in self.held and t >= t_unload and self.held[unload].rate >= 0:
            self.held[unload].rate = -1.0 / ramp
        for limb in self.held.values():
            if limb.rate:
                limb.load = min(1.0, max(0.0, limb.load + limb.rate * dt))
                if limb.load in (0.0, 1.0) and limb.rate > 0:
                    limb.rate = 0.0

    def pending_targets(self) -> list[SwingTarget]:
        """Swing targets holding the pending limbs at their placements (a placed foot pressed gently down)."""
        out = []
        for name, (_, deadline, _, target) in self.pending.items():
            pose = target.copy()
            if name in self.feet:
                pose.translation = pose.translation - [
                    0.0,
                    0.0,
                    min(0.02, 0.05 * (self.sim.time - deadline + self.opts.touchdown)),
                ]
            out.append(SwingTarget(self.frame_id(name), pose, np.zeros(6), np.zeros(6)))
        return out

    def measure_soles(self, rep: StepReport, light: float) -> None:
        """The loaded soles' centre-of-pressure margins and the held feet's slip, into ``rep``
        (soles carrying ``light`` [N] or less not counted for the CoP)."""
        for f, (cop, fn) in self.sim.centers_of_pressure().items():
            limb = self.held.get(f)
            if limb is not None and limb.load >= 1.0 and limb.rate == 0.0 and fn > light:
                rep.cop_margin = min(rep.cop_margin, box_margin(self.sole_box[f], cop))
        for f, limb in self.held.items():
            if f in self.feet:
                slip = float(np.linalg.norm(self.sim.site_position(f)[:2] - limb.anchor))
                if slip > rep.foot_slip:
                    rep.foot_slip, rep.slip_foot = slip, f


def sole_box(robot, foot: str) -> np.ndarray:
    """(xmin, xmax, ymin, ymax) of a sole's corners in its frame [m]."""
    c = make_contact(robot, foot, pin.SE3.Identity()).corners
    return np.array([c[:, 0].min(), c[:, 0].max(), c[:, 1].min(), c[:, 1].max()])


def box_margin(box: np.ndarray, p: np.ndarray) -> float:
    """Distance of ``p`` (xy) inside a box (xmin, xmax, ymin, ymax) to its edge [m] (< 0: outside)."""
    return float(min(p[0] - box[0], box[1] - p[0], p[1] - box[2], box[3] - p[1]))
