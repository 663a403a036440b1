"""OMPL benchmark logs of natmo's step planning, readable by ``ompl.tools.readBenchmarkLog``.

The log format is OMPL's (``doc/markdown/benchmark.md``): an experiment header, then per planner
its run properties and one line per run. :func:`write_benchmark_log` writes any set of runs;
:func:`write_step_log` writes the step plannings of a Plan (every attempted step, solved or not)
as the runs of planner ``natmo_<sampler>``. ``ompl.tools.readBenchmarkLog(db, [log], False)``
turns the file into the SQLite database that Planner Arena reads, next to the logs that
``ompl.tools.Benchmark`` writes for stock planners.
"""

from __future__ import annotations

import platform
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from natmo.errors import ConfigError
from natmo.io import atomic_write_bytes
from natmo.planner.constraint import StanceSpace
from natmo.planner.samplers import PriorSampler, UniformSampler, adapt_nominal_path, interpolated_nominal_path
from natmo.planner.sequence import FEET, StepContext, base_box
from natmo.planner.step_planner import (
    NatmoValidStateSampler,
    path_with_ends,
    set_validity_checker,
    solve_step,
    stock_planner,
)
from natmo.planner.verify import step_surfaces
from natmo.robot.configuration import x_from_q
from natmo.world.measures import still_limb_travel
from natmo.world.types import ChangeKind, Sampler
from natmo.world.validity import StepValidity

if TYPE_CHECKING:
    from natmo.robot.contacts import Stance
    from natmo.robot.model import Robot
    from natmo.world.plan import Plan, PlanStep
    from natmo.world.validity import CollisionChecker

__all__ = ["write_benchmark_log", "write_step_log", "RUN_PROPERTIES", "StepProblem", "step_problems", "resolve_step"]

# Run property -> (OMPL log type, key in natmo's step records)
RUN_PROPERTIES = {
    "time": ("REAL", "time"),
    "solved": ("BOOLEAN", "success"),
    "samples": ("INTEGER", "samples"),
    "valid_checks": ("INTEGER", "validity_checks"),
    "graph_states": ("INTEGER", "nodes"),
    "projections_failed": ("INTEGER", "projections_failed"),
    "step": ("INTEGER", "step"),
}


def write_benchmark_log(
    path: Path,
    *,
    experiment: str,
    planners: dict[str, list[dict]],
    time_limit: float,
    seed: int,
    setup: str = "",
    total_time: float = 0.0,
) -> Path:
    """Write runs in OMPL's benchmark log format.

    Args:
        path: The ``.log`` file (its folder is created).
        experiment: Experiment name.
        planners: Planner name -> runs, each a mapping with the keys of :data:`RUN_PROPERTIES`' values.
        time_limit: Time limit per run [s].
        seed: The random seed.
        setup: Free text describing the problem.
        total_time: Time spent collecting the data [s].
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    import ompl

    lines = [
        f"OMPL version {getattr(ompl, '__version__', '2.0.1')}",
        f"Experiment {experiment}",
        f"Running on {platform.node() or 'localhost'}",
        f"Starting at {time.strftime('%Y-%m-%d %H:%M:%S')}",
        "<<<|",
        setup or experiment,
        "|>>>",
        "<<<|",
        platform.processor() or platform.machine(),
        "|>>>",
        f"{seed} is the random seed",
        f"{time_limit:g} seconds per run",
        "0 MB per run",
        f"{total_time:g} seconds spent to collect the data",
        "0 enum types",
        f"{len(planners)} planners",
    ]
    for name, runs in planners.items():
        lines += [name, "0 common properties", f"{len(RUN_PROPERTIES)} properties for each run"]
        lines += [f"{prop} {kind}" for prop, (kind, _) in RUN_PROPERTIES.items()]
        lines.append(f"{len(runs)} runs")
        for run in runs:
            vals = []
            for kind, key in RUN_PROPERTIES.values():
                v = run.get(key)
                if v is None:
                    vals.append("")
                elif kind == "BOOLEAN":
                    vals.append("1" if v else "0")
                elif kind == "INTEGER":
                    vals.append(str(int(v)))
                else:
                    vals.append(repr(float(v)))
            lines.append("; ".join(vals) + "; ")
        lines.append(".")
    return atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())


def write_step_log(plan: Plan, path: Path, *, robot: Robot | None = None) -> Path:
    """Write every attempted step planning of ``plan`` as one OMPL benchmark log.

    ``path`` is a ``.log`` file or a folder (then ``<folder>/natmo_<sampler>_seed<seed>.log``).
    """
    path = Path(path)
    if path.suffix != ".log":
        path = path / f"natmo_{plan.sampler}_seed{plan.seed}.log"
    records = plan.stats.step_records
    src = plan.terrain.get("source", {})
    setup = f"natmo step planning, terrain {src.get('type', '?')} seed {plan.terrain.get('seed')}"
    if robot is not None:
        setup += f", robot {robot.config.name} ({robot.model_hash})"
    return write_benchmark_log(
        path,
        experiment=f"natmo_{src.get('type', 'terrain')}",
        planners={f"natmo_{plan.sampler}": records},
        time_limit=float(plan.stats.time_limit),
        seed=int(plan.seed or 0),
        setup=setup,
        total_time=float(plan.stats.time),
    )


@dataclass
class StepProblem:
    """One step of a Plan as a planning problem (to re-plan it with another sampler or planner).

    Attributes:
        index: Step number in the plan.
        step: The plan's step.
        stance: Its stance.
        surfaces: Contact -> surface(s) its geometry may touch (see :func:`natmo.planner.verify.step_surfaces`).
        q_start, q_goal: The step's ends.
        base_box: Bounds of the base position [m].
        swing_frame: Frame of a foot moving to a new contact (lifted by the nominal path), or None.
        swing: That foot's clearance rule (:class:`~natmo.world.validity.Swing`), or None.
        next_target: A ``remove`` step's coming target (the next step's, when it adds the same
            contact), or None.
    """

    index: int
    step: PlanStep
    stance: Stance
    surfaces: dict
    q_start: np.ndarray
    q_goal: np.ndarray
    base_box: tuple[np.ndarray, np.ndarray]
    swing_frame: str | None
    swing: Any = None
    next_target: str | None = None


def step_problems(plan: Plan, robot: Robot) -> list[StepProblem]:
    """The steps of a plan as planning problems."""

    out, terrain = [], plan.terrain_object()
    for i, (step, surf) in enumerate(zip(plan.steps, step_surfaces(plan), strict=True)):
        pts = [m.translation for m in step.contacts.values()]
        if step.change.pose is not None:
            pts.append(step.change.pose.translation)
        swing = None
        if step.change.kind == ChangeKind.ADD and step.change.name in FEET:
            swing = robot.contact_spec(step.change.name).frame
        stance = step.stance(robot, terrain, surf)  # the planner's friction
        coming = None  # a weight shift's coming move: the next step's, adding the same contact
        if step.change.kind == ChangeKind.REMOVE and i + 1 < len(plan.steps):
            nxt = plan.steps[i + 1].change
            coming = nxt.target if nxt.kind == ChangeKind.ADD and nxt.name == step.change.name else None
        out.append(StepProblem(i, step, stance, surf, step.path[0], step.path[-1], base_box(pts), swing, coming))
    return out


def step_context(problem: StepProblem):
    """The :class:`~natmo.planner.StepContext` a nominal-path provider is given for this step."""

    step, surf = problem.step, problem.surfaces
    name = step.change.name
    moving = surf.get(name)
    if step.change.kind == ChangeKind.REMOVE:
        source = step.change.target
    else:
        source = moving[0] if isinstance(moving, tuple) else None
    held = {n: surf[n] for n in step.contacts if isinstance(surf.get(n), str)}
    return StepContext(
        problem.index, step.change.kind, name, step.change.target, problem.stance, problem.q_start, problem.q_goal,
        source, held, problem.next_target,
    )  # fmt: skip


def resolve_step(
    problem: StepProblem,
    robot: Robot,
    collision: CollisionChecker,
    *,
    sampler: str,
    seed: int,
    time_limit: float,
    max_samples: int | None,
    nominal=None,
) -> dict:
    """Plan a step problem again with a natmo sampler; a run record (keys of :data:`RUN_PROPERTIES`).

    ``nominal`` is the step's nominal path for the prior samplers (e.g. a primitive library
    provider's answer for :func:`step_context`); None: the interpolated stand-in. Also records
    ``still_limbs``: joint travel [rad] of the arms and legs that keep their contact.
    """

    validity = StepValidity(robot, collision, problem.stance, surfaces=problem.surfaces, swing=problem.swing)
    if nominal is None:
        nominal = interpolated_nominal_path(
            robot, problem.stance, problem.q_start, problem.q_goal, swing_frame=problem.swing_frame
        )
    outcome, path, _ = solve_step(
        robot, problem.stance, validity, q_start=problem.q_start, q_goal=problem.q_goal, sampler=sampler,
        nominal=nominal, rng=np.random.default_rng([seed, problem.index]), time_limit=time_limit,
        base_box=problem.base_box, max_samples=max_samples,
    )  # fmt: skip
    run = outcome.stats.to_dict()
    run["success"] = outcome.success
    run["step"] = problem.index
    run["still_limbs"] = still_limb_travel(robot, path, problem.step.change.name) if path is not None else None
    return run


def _solve_within(ss, time_limit: float, sampler, max_samples: int | None, chunk: float = 0.05):
    """``ss.solve`` until ``time_limit`` [s] or an exact solution, or, with ``sampler``, until it
    has drawn ``max_samples`` (checked every ``chunk`` [s]: the planner keeps its roadmap from one
    ``solve`` to the next). A Python termination condition is not used: OMPL evaluates it on the
    planner's own thread while ``solve`` holds the GIL, and they deadlock."""
    import ompl.base as ob

    if sampler is None:
        return ss.solve(float(time_limit))
    end = time.perf_counter() + float(time_limit)
    while True:
        status = ss.solve(max(min(chunk, end - time.perf_counter()), 1e-3))
        exact = bool(status) and status.getStatus() == ob.PlannerStatus.PlannerStatusType.EXACT_SOLUTION
        if exact or sampler.drawn >= max_samples or time.perf_counter() >= end:
            return status


def stock_step(
    problem: StepProblem,
    robot: Robot,
    collision: CollisionChecker,
    *,
    planner: str,
    time_limit: float,
    sampler: str | None = None,
    seed: int = 0,
    max_samples: int | None = None,
) -> dict:
    """Solve a step problem with a stock OMPL planner on the same constrained space; a run record.

    ``max_samples`` (with a natmo sampler) stops the planner once that sampler has drawn so many
    samples (to within what it draws in 0.05 s), whichever of it and ``time_limit`` [s] comes
    first: a budget that does not depend on the machine's load.

    With ``sampler="primitive"`` or ``"uniform"`` the planner's valid state sampler (used by PRM,
    not by the RRT family) is that natmo sampler
    (:class:`~natmo.planner.step_planner.NatmoValidStateSampler`), so only the sampler differs;
    with None it is OMPL's own (uniform ambient samples projected onto the stance). ``samples``
    counts the natmo sampler's draws (None for OMPL's sampler, which natmo cannot count).
    """
    import ompl.base as ob
    import ompl.geometric as og

    validity = StepValidity(robot, collision, problem.stance, surfaces=problem.surfaces, swing=problem.swing)
    space = StanceSpace(robot, problem.stance, base_box=problem.base_box)
    set_validity_checker(space, validity)
    keep: list = []
    natmo_sampler = None
    if sampler == Sampler.PRIMITIVE:
        nominal = interpolated_nominal_path(
            robot, problem.stance, problem.q_start, problem.q_goal, swing_frame=problem.swing_frame
        )
        waypoints = path_with_ends(adapt_nominal_path(nominal, space), problem.q_start, problem.q_goal)
        natmo_sampler = PriorSampler(waypoints, space.low, space.high)
    elif sampler == Sampler.UNIFORM:
        natmo_sampler = UniformSampler(space.low, space.high)
    elif sampler is not None:
        raise ConfigError(f"sampler: expected 'primitive', 'uniform' or None, got {sampler!r}")
    if natmo_sampler is not None:
        rng = np.random.default_rng([seed, problem.index])

        def alloc(si):
            vs = NatmoValidStateSampler(si, space, natmo_sampler, validity, rng)
            keep.append(vs)
            return vs

        space.si.setValidStateSamplerAllocator(alloc)
    ss = og.SimpleSetup(space.si)
    ss.setStartAndGoalStates(space.state(x_from_q(problem.q_start)), space.state(x_from_q(problem.q_goal)))
    ss.setPlanner(stock_planner(planner, space.si))
    t0 = time.perf_counter()
    status = _solve_within(ss, time_limit, natmo_sampler if max_samples is not None else None, max_samples)
    elapsed = time.perf_counter() - t0
    solved = bool(status) and status.getStatus() == ob.PlannerStatus.PlannerStatusType.EXACT_SOLUTION
    data = ob.PlannerData(space.si)
    ss.getPlannerData(data)
    run = {
        "time": elapsed,
        "success": solved,
        "samples": natmo_sampler.drawn if natmo_sampler is not None else None,
        "validity_checks": validity.checks,
        "nodes": data.numVertices(),
        "step": problem.index,
    }
    ss.clear()
    space.si.clearValidStateSamplerAllocator()
    keep.clear()
    space.clear()
    return run
