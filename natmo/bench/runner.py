"""Run a benchmark suite: seeded runs, in parallel, into a results folder.

Each task (a seed and a sampler) builds its terrain from the suite, plans with
:func:`natmo.planner.plan_sequence`, computes the motion-quality metrics, optionally executes the
Plan in MuJoCo (:func:`natmo.envs.validate`), and returns one row (a :class:`~natmo.metrics.ResultRow`).
A crash in one run is recorded as that run's failure and the suite goes on. Rows depend only on
the task (its seed), never on the number of workers.

The results folder holds:

* ``results.csv`` -- one row per run;
* ``plans/`` -- each run's Plan file;
* ``logs/*.log`` and ``ompl.db`` -- OMPL benchmark logs of every step planning and the SQLite
  database that Planner Arena reads (``ompl.tools.readBenchmarkLog``);
* ``summary.md`` -- medians and spread over seeds per sampler, and the prior-vs-uniform ratios;
* ``*.png`` -- box plots of time, samples and motion quality per sampler.
"""

from __future__ import annotations

import time
import traceback
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

import natmo.planner as planner  # planner.plan_sequence: looked up at call time (tests replace it)
from natmo import checks
from natmo.bench import markdown as md
from natmo.bench.metrics import EXECUTED_METRICS, executed_metrics, plan_metrics
from natmo.bench.suite import BenchTask, Suite
from natmo.envs.validation import validate
from natmo.errors import ConfigError, InfeasibleError, NatmoError
from natmo.io import AtomicWrite, atomic_write_bytes
from natmo.metrics import BENCH_COLUMNS, ResultRow, write_csv
from natmo.parallel import run_tasks
from natmo.planner.benchmark import write_step_log
from natmo.primitives.library import PrimitiveLibrary
from natmo.primitives.provider import library_provider
from natmo.robot import Robot
from natmo.world.pacing import TOPPRA, PaceOptions, pace_options, time_plan
from natmo.world.types import Sampler

__all__ = [
    "run_task",
    "run_rows",
    "retimed",
    "rungs_climbed",
    "executed_duration",
    "check_runnable",
    "run_suite",
    "summarize",
    "task_name",
    "plan_figures",
    "validation_figures",
    "COLUMNS",
    "VALIDATION_FIGURES",
]

#: Figures of a run's MuJoCo validation (NaN when the run is not validated).
VALIDATION_FIGURES = ("base_rise", "foot_slip", "max_tracking_error", "validation_s")
#: The columns of ``results.csv``, in file order: the fields of a :class:`~natmo.metrics.ResultRow`
#: that a benchmark run has (the suite, seed and sampler, :data:`~natmo.bench.suite.RUN_METRICS`,
#: ``steps_without_primitive``, the planned and executed measures, the validation figures, texts).
COLUMNS = BENCH_COLUMNS


def task_name(task: BenchTask) -> str:
    """The file stem of a run's Plan, log and video: the task's ``name``, or ``<suite>_<sampler>_<seed>``."""
    return task.name or f"{task.suite}_{task.sampler}_{task.seed:03d}"


def run_task(task: BenchTask) -> ResultRow:
    """Plan (and optionally validate) one seeded run; never raises for a planning failure.

    Args:
        task: From :meth:`Suite.tasks`, with ``out`` (the results folder) set and optionally
            ``library`` (a primitive-library folder for the prior), ``name`` (the file stem, see
            :func:`task_name`), ``step_log`` (write the OMPL step log) and ``video`` (a video of the
            validation in ``videos/<name>.mp4`` where rendering works).
    """
    robot = Robot.load(task.robot)
    terrain = planner.load_terrain(task.terrain, seed=task.seed)
    t0 = time.perf_counter()
    try:
        plan = planner.plan_sequence(
            terrain,
            robot=robot,
            sampler=task.sampler,
            time_limit=task.time_limit,
            total_time=task.total_time,
            seed=task.seed,
            nominal=_provider(task, robot),
            options=_options(task),
        )
        plan = retimed(plan, robot, timing=task.timing, comfort=task.comfort, join=task.join)
    except NatmoError as exc:
        return replace(_failure_row(task, ""), time_s=time.perf_counter() - t0, error=f"{type(exc).__name__}: {exc}")
    figures: dict[str, Any] = {"time_s": time.perf_counter() - t0, **plan_figures(plan, robot)}
    out, name = Path(task.out), task_name(task)
    figures["plan"] = str(plan.save(out / "plans" / f"{name}.plan.json").relative_to(out))
    if task.step_log:
        try:
            write_step_log(plan, out / "logs" / f"{name}.log", robot=robot)
        except Exception as exc:  # a log problem must not lose the run
            figures["error"] = f"log: {exc}"
    if task.validate:
        video = out / "videos" / f"{name}.mp4" if task.video else None
        figures.update(validation_figures(plan, robot, video=video, out=out))
    return ResultRow(suite=task.suite, seed=task.seed, sampler=task.sampler, **figures)


def retimed(plan, robot, *, timing: str = TOPPRA, comfort: float | None = None, join: str | None = None):
    """The Plan, re-timed (:func:`natmo.world.pacing.time_plan`) unless it is already timed so
    (the planner times its steps apart, time-optimally at :data:`~natmo.world.pacing.DEFAULT_COMFORT`;
    a ``join`` other than ``"none"`` times runs of them as one)."""
    options = pace_options(timing, comfort, **({} if join is None else {"join": join}))
    if options == replace(PaceOptions(), join="none"):
        return plan
    return time_plan(plan, robot, options=options)


def _options(task: BenchTask):
    """The planner's options of a run."""
    return replace(planner.PlannerOptions(), max_samples=task.max_samples)


def check_runnable(tasks: list[BenchTask], *, where: str) -> None:
    """Refuse, before any run starts, tasks whose terrain no run can plan: the planner's own
    pre-search check (:func:`natmo.planner.check_terrain`: a foothold way to the goal, the step
    budget, a handhold above a goal on a bar) on each task's terrain, once per suite, seed and robot.

    Args:
        tasks: The runs, as :func:`run_rows` gets them.
        where: What the message names first (the suite file, ``climb``...).

    Raises:
        ConfigError: ``WHERE: SUITE seed N: this ladder cannot be climbed: ...``.
    """
    robots: dict[str, Robot] = {}
    seen = set()
    for task in tasks:
        if (task.suite, task.seed, task.robot) in seen:
            continue
        seen.add((task.suite, task.seed, task.robot))
        if task.robot not in robots:
            robots[task.robot] = Robot.load(task.robot)
        robot = robots[task.robot]
        terrain = planner.load_terrain(task.terrain, seed=task.seed)
        try:
            planner.check_terrain(robot, terrain, _options(task))
        except InfeasibleError as exc:
            raise ConfigError(f"{where}: {task.suite} seed {task.seed}: {exc}") from None


def plan_figures(plan, robot) -> dict[str, Any]:
    """The planning figures and motion-quality metrics of a planned run: :class:`ResultRow` fields."""
    rungs = rungs_climbed(plan)
    return {
        "success": bool(plan.stats.success),
        "samples": plan.stats.samples,
        "validity_checks": plan.stats.validity_checks,
        "nodes": sum(s.stats.nodes for s in plan.steps),
        "steps": len(plan.steps),
        "steps_without_primitive": int(plan.stats.steps_without_primitive),
        "duration_s": plan.duration,
        "rungs_per_minute": 60.0 * rungs / plan.duration if rungs and plan.duration > 0 else float("nan"),
        **plan_metrics(plan, robot),
    }


def rungs_climbed(plan) -> int:
    """The rungs both feet climb in the Plan: the lower foot's last rung, counted from the ground (0:
    none, or not a ladder)."""
    if plan.terrain_object().kind != "ladder":
        return 0
    level = {}
    for step in plan.steps:
        ch = step.change
        if ch.kind == "add" and ch.name.endswith("_foot"):
            target = str(ch.target)
            level[ch.name] = int(target.split()[1]) + 1 if target.startswith("rung ") else 0
    return min(level.values()) if len(level) == 2 else 0


def executed_duration(report, steps: int) -> float:
    """The executed duration [s] of a Plan's ``steps`` steps (the validator's final hold left out)."""
    return float(sum(s.duration for s in report.steps if s.index < steps))


def validation_figures(plan, robot, *, video: Path | None, out: Path) -> dict[str, Any]:
    """Execute the Plan in MuJoCo (:func:`natmo.envs.validate`): its outcome and figures, as
    :class:`ResultRow` fields (``error``: the failures, where it failed)."""

    t0 = time.perf_counter()
    report = validate(plan, robot=robot, video=video, print_report=False)
    rungs, took = rungs_climbed(plan), executed_duration(report, len(plan.steps))
    figures = dict(
        rungs_per_minute_executed=60.0 * rungs / took if rungs and took > 0 and report.success else float("nan"),
        validated=bool(report.success),
        base_rise=report.base_rise,
        foot_slip=report.foot_slip,
        max_tracking_error=max(report.tracking_error, default=0.0),
        validation_s=time.perf_counter() - t0,
        video=str(report.video.relative_to(out)) if report.video else None,
        video_message=report.video_message,
        **executed_metrics(report.measures),
    )
    if not report.success:
        figures["error"] = "; ".join(report.failures)[:300]
    return figures


def _provider(task: BenchTask, robot):
    """The primitive library's nominal-path provider for the prior and fixed samplers, if any."""
    if task.sampler == Sampler.UNIFORM or not task.library:
        return None

    return library_provider(PrimitiveLibrary(task.library, robot).load())


def _failure_row(task: BenchTask, error: str) -> ResultRow:
    """A run's row with no figures (NaN, None) and ``error``."""
    return ResultRow(suite=task.suite, seed=task.seed, sampler=task.sampler, error=error[:500])


def _guarded(task: BenchTask) -> ResultRow:
    """run_task, with any crash turned into that run's failure row."""
    try:
        return run_task(task)
    except Exception as exc:  # noqa: BLE001 -- recorded, the suite goes on
        tb = traceback.format_exc(limit=3).strip().splitlines()[-1]
        return _failure_row(task, f"crash: {type(exc).__name__}: {exc} ({tb})")


def run_suite(
    suite: Suite,
    out: str | Path,
    *,
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
    library: str | Path | None = None,
    progress: bool = True,
    timing: str = TOPPRA,
    comfort: float | None = None,
    join: str | None = None,
) -> list[ResultRow]:
    """Run every task of a suite and write the results folder; returns the rows.

    Args:
        suite: From :func:`natmo.bench.suite.load_suite`.
        out: Results folder (created).
        workers: Parallel processes (local backend) or concurrent tasks (Ray).
        backend: ``"local"`` or ``"ray"`` (see :mod:`natmo.parallel`).
        address: Ray cluster address (``backend="ray"``).
        library: Primitive-library folder for the prior (None: the planner's interpolated nominal path).
        progress: Show a progress bar.
        timing: How the Plans are timed (:data:`natmo.world.pacing.TIMINGS`).
        comfort: The fraction of the time-optimal speed (None: the default).
        join: Which consecutive steps are timed as one (:data:`natmo.world.pacing.JOINS`; None: the default).
    """

    _check_suite_args(suite, out, workers=workers, backend=backend, library=library)
    pace_options(timing, comfort, **({} if join is None else {"join": join}))  # a bad choice is refused before any run
    out = Path(out)
    with checks.output_dir(out):  # removed again if nothing gets written (an interrupt, a refusal)
        lib = None if library is None else str(library)
        tasks = [
            replace(t, out=str(out), library=lib, timing=timing, comfort=comfort, join=join) for t in suite.tasks()
        ]
        rows = run_rows(
            tasks, workers=workers, backend=backend, address=address, progress=progress, desc=f"suite {suite.name}"
        )
        write_results(suite, rows, out)
    return rows


def run_rows(
    tasks: list[BenchTask],
    *,
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
    progress: bool = True,
    desc: str = "",
) -> list[ResultRow]:
    """:func:`run_task` for every task on :func:`natmo.parallel.run_tasks`; one row per task, in order.

    A crash (in the run, or of its worker) is that run's failure row; the other runs go on.
    """

    results = run_tasks(
        _guarded, tasks, workers=workers, backend=backend, address=address, progress=progress, desc=desc
    )
    return [
        res.value if res.ok else _failure_row(task, f"crash: {res.error}")
        for task, res in zip(tasks, results, strict=True)
    ]


def _check_suite_args(suite: Suite, out, *, workers: int, backend: str, library) -> None:
    """run_suite's arguments, checked before any task starts (a configuration error is an error,
    not a result row).

    Raises:
        ConfigError: Not a Suite, no seeds, bad workers or backend, an unwritable results folder, a
            library folder that does not exist, a terrain no run can plan (:func:`check_runnable`).
        LibraryError: A library folder whose primitives are refused (stale, corrupt, another robot).
    """

    if not isinstance(suite, Suite):
        raise ConfigError(f"suite: expected a Suite (natmo.bench.suite.load_suite), got {type(suite).__name__}")
    if not suite.seeds or not suite.samplers:
        raise ConfigError(f"suite {suite.name!r}: no runs (seeds {list(suite.seeds)}, samplers {list(suite.samplers)})")
    checks.positive_int("workers", workers)
    checks.choice("backend", backend, ("local", "ray"))
    checks.writable_dir("out", out)
    if library is not None and any(s != Sampler.UNIFORM for s in suite.samplers):
        checks.existing_dir("library", library)

        PrimitiveLibrary(library, Robot.load(suite.robot)).load()  # refuses stale or corrupt files now
    check_runnable(suite.tasks(), where=str(suite.path) if suite.path else f"suite {suite.name!r}")


def write_results(suite: Suite, rows: list[ResultRow], out: Path) -> None:
    """CSV, OMPL database, plots and the Markdown summary of a finished suite."""
    write_csv(out / "results.csv", rows, columns=COLUMNS)
    logs = sorted((out / "logs").glob("*.log"))
    if logs:
        try:
            from ompl import tools as ot

            with AtomicWrite(out / "ompl.db") as db:  # a fresh database, not one added to an old one
                ot.readBenchmarkLog(str(db), [str(p) for p in logs], False)
        except Exception as exc:  # noqa: BLE001 -- the summary says so
            atomic_write_bytes(out / "ompl.db.error.txt", f"readBenchmarkLog failed: {exc}\n".encode())
    _plots(suite, rows, out)
    atomic_write_bytes(out / "summary.md", summarize(suite, rows).encode())


def _column(rows: list[ResultRow], sampler: str, key: str) -> np.ndarray:
    vals = [r.value(key) for r in rows if r.sampler == sampler]
    return np.array([float(v) for v in vals if v is not None and v == v], dtype=float)  # drop NaN/None


def _stat(values: np.ndarray) -> str:
    if len(values) == 0:
        return "—"
    q1, med, q3 = np.percentile(values, [25, 50, 75])
    return f"{med:.3g} [{q1:.3g}, {q3:.3g}]"


def summarize(suite: Suite, rows: list[ResultRow]) -> str:
    """Markdown: per sampler the success rate and median [IQR] of every metric; prior/uniform ratios."""
    samplers = list(dict.fromkeys(r.sampler for r in rows))
    keys = [
        m for m in suite.metrics if m not in ("success", "validated") and (suite.validate or m not in EXECUTED_METRICS)
    ]
    out = [f"# Benchmark `{suite.name}`", "", suite.raw.get("description", ""), ""]
    out.append(
        f"{len(suite.seeds)} seeds x {len(samplers)} samplers; time limit {suite.time_limit:g} s per step, "
        f"{suite.total_time:g} s per run. Cells: median [25th, 75th percentile] over the successful runs."
    )
    out.append("")
    header = ["sampler", "success", "validated"] + keys
    out += [md.row(header), md.rule(len(header))]
    for s in samplers:
        mine = [r for r in rows if r.sampler == s]
        ok = [r for r in mine if r.success]
        val = [r for r in mine if r.validated is not None]
        cells = [s, f"{len(ok)}/{len(mine)}", f"{sum(bool(r.validated) for r in val)}/{len(val)}" if val else "—"]
        cells += [_stat(_column(ok, s, k)) for k in keys]
        out.append(md.row(cells))
    out.append(md.row(["RL baseline (see `natmo rl`)", "—", "—", *["—"] * len(keys)]))
    if {Sampler.PRIMITIVE, Sampler.UNIFORM} <= set(samplers):
        out += ["", "## Prior vs uniform", ""]
        for k in ("samples", "time_s", "joint_travel_arms", "joint_travel_legs", "torque_integral", "ang_mom_peak"):
            if k not in keys:
                continue
            p, u = (
                _column([r for r in rows if r.success], Sampler.PRIMITIVE, k),
                _column([r for r in rows if r.success], Sampler.UNIFORM, k),
            )
            if len(p) and len(u) and np.median(p) > 0:
                mu, mp = np.median(u), np.median(p)
                out.append(f"- {k}: uniform / prior = {mu / mp:.2f} (medians {mu:.3g} / {mp:.3g})")
        sp = sum(1 for r in rows if r.sampler == Sampler.PRIMITIVE and r.success)
        su = sum(1 for r in rows if r.sampler == Sampler.UNIFORM and r.success)
        out.append(f"- success: prior {sp}, uniform {su} of {len(suite.seeds)}")
    failures = [r for r in rows if r.error]
    if failures:
        out += ["", "## Failures", ""]
        out += [f"- seed {r.seed} {r.sampler}: {r.error}" for r in failures]
    return "\n".join(out) + "\n"


def _plots(suite: Suite, rows: list[ResultRow], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    samplers = list(dict.fromkeys(r.sampler for r in rows))
    groups = {
        "planning.png": ("time_s", "samples", "validity_checks"),
        "motion.png": ("joint_travel_arms", "joint_travel_legs", "torque_integral", "ang_mom_peak"),
    }
    for fname, keys in groups.items():
        fig, axes = plt.subplots(1, len(keys), figsize=(3.2 * len(keys), 3.2))
        for ax, k in zip(np.atleast_1d(axes), keys, strict=True):
            data = [_column([r for r in rows if r.success], s, k) for s in samplers]
            ax.boxplot([d if len(d) else [np.nan] for d in data], tick_labels=samplers)
            ax.set_title(k, fontsize=9)
            if k in ("samples", "validity_checks", "time_s") and all(len(d) and d.min() > 0 for d in data):
                ax.set_yscale("log")
        fig.suptitle(f"{suite.name}: {len(suite.seeds)} seeds", fontsize=10)
        fig.tight_layout()
        with AtomicWrite(out / fname) as tmp:
            fig.savefig(tmp, dpi=110)
        plt.close(fig)
