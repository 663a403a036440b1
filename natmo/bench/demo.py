"""The main job: ``natmo demo``.

On an embedded default (the shipped ladder with uneven rungs drawn from a seed, and a flat
course), it

1. builds the primitive library, or loads it when up to date (cached in
   ``$NATMO_CACHE/primitives/<robot hash>``; ``~/.cache/natmo`` by default);
2. plans each terrain (the ladder: onto rung 2 by default) with the primitive prior and with
   uniform sampling, under the same budgets (3000 samples per step, which binds before the 30 s
   per-step limit on these machines, and 200 s per plan), and validates every Plan in MuJoCo
   physics (video where rendering is available) -- the runs are independent and share the
   machine's cores (:func:`natmo.parallel.run_tasks`), so the wall time is that of the longest;
   these runs are benchmark suites (:data:`DEMO_SUITES`, one seed each) run by the bench runner
   (:func:`natmo.bench.runner.run_rows`), so the demo's rows are the runner's (:data:`~natmo.bench.runner.COLUMNS`);
3. writes a report folder: ``summary.md`` (time, samples, success, motion quality, validation),
   ``summary.json``, plots, the Plan files and the videos,

and prints where the report is, with progress output throughout.
"""

from __future__ import annotations

import os
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from natmo import checks
from natmo.bench import markdown as md
from natmo.bench.runner import check_runnable, run_rows
from natmo.bench.suite import BenchTask, suite_from_dict
from natmo.errors import ConfigError
from natmo.io import AtomicWrite, atomic_write_bytes, json_bytes, read_yaml
from natmo.metrics import ResultRow
from natmo.primitives.library import library_for
from natmo.robot import Robot
from natmo.world.terrain import builtin_terrain, load_terrain
from natmo.world.types import SAMPLERS, Sampler

__all__ = ["run_demo"]


def _say(msg: str) -> None:
    print(msg, flush=True)


def build_library(robot, *, folder: Path | None = None, progress: bool = True):
    """The shipped primitive library in the cache, built where missing or stale, or an explicit
    ``folder`` as it is (refused, not rebuilt, when stale); returns (library, statuses)."""

    def report(name: str, status: str) -> None:
        if progress:
            _say(f"    {name}: {status}")

    return library_for(robot, folder, progress=report)


#: The demo's runs as benchmark suites (:func:`natmo.bench.suite.suite_from_dict`), one per terrain:
#: :func:`demo_tasks` adds the seed, samplers and budgets of :func:`run_demo`'s arguments and sets the
#: ladder's climb on its tasks; :func:`natmo.bench.runner.run_rows` runs them.
DEMO_SUITES = (
    {
        "format": 1,
        "name": "ladder",
        "description": "the shipped ladder, its uneven rungs drawn from the seed",
        "terrain": "ladder",
        "validate": True,
    },
    {"format": 1, "name": "flat", "description": "the shipped flat course", "terrain": "flat", "validate": True},
)


def run_demo(
    *,
    out: str | Path = "natmo-demo",
    seed: int = 3,
    samplers=("primitive", "uniform"),
    climb: int = 2,
    time_limit: float = 30.0,
    max_samples: int = 3000,
    total_time: float = 200.0,
    video: bool = True,
    library: str | Path | None = None,
    robot: str = "hrp2",
) -> Path:
    """Run the main job and return the report folder.

    Args:
        out: Report folder (created).
        seed: Seed of the uneven ladder and of the planners.
        climb: Rungs to climb on the shipped ladder (``configs/terrain/ladder.yaml``; both feet end
            on that rung); a climb the planner refuses before searching
            (:func:`natmo.planner.check_ladder`) is refused here before any work.
        samplers: Samplers to compare.
        time_limit: Planning time per step [s] (generous: the sample budget binds, so the result
            does not depend on the machine's load).
        max_samples: Samples per step planning.
        total_time: Planning time per terrain and sampler [s].
        video: Write a video of each validation where rendering works.
        library: Primitive-library folder (default: the cache).
        robot: Shipped robot name or robot YAML path.
    """

    # every argument, before any work (a configuration error is an error, not a report of failed runs)
    budgets = _check_args(out, seed, samplers, climb, time_limit, total_time, max_samples, video, library)
    model = Robot.load(robot)
    # a climb that cannot run is refused now, with the planner's own reason, not reported as failed runs
    check_runnable(demo_tasks(**budgets, out=out, library="", video=video, robot=str(robot)), where=f"climb {climb}")
    t_start = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _say(f"natmo demo: robot {model.config.name} ({model.mass:.1f} kg, {model.n_joints} joints), seed {seed}")
    _say("[1/3] primitive library")
    t0 = time.perf_counter()
    lib, statuses = build_library(model, folder=None if library is None else Path(library))
    _say(f"    {len(lib.names())} primitives ready in {time.perf_counter() - t0:.1f} s ({lib.folder})")
    tasks = demo_tasks(**budgets, out=out, library=lib.folder, video=video, robot=str(robot))
    _say_terrains(tasks)
    workers = max(1, min(len(tasks), os.cpu_count() or 1))
    _say(f"[3/3] planning and validation in MuJoCo: {len(tasks)} runs on {workers} processes")
    runs = run_rows(tasks, workers=workers, desc="natmo demo")
    for row in runs:
        _say_row(row)
    total = time.perf_counter() - t_start
    _write_report(out, runs, seed=budgets["seed"], total=total, library=lib, statuses=statuses)
    _say(f"natmo demo finished in {total:.0f} s; report: {(out / 'summary.md').resolve()}")
    return out


def shipped_ladder_rungs() -> int:
    """The number of rungs of the shipped ladder (``configs/terrain/ladder.yaml``), which the demo climbs."""
    return read_yaml(builtin_terrain("ladder"), what="terrain config file")["ladder"]["rungs"]


def _check_args(out, seed, samplers, climb, time_limit, total_time, max_samples, video, library) -> dict[str, Any]:
    """run_demo's arguments checked (errors name the parameter); the budgets for :func:`demo_tasks`."""

    checks.writable_dir("out", out)
    seed = checks.nonneg_int("seed", seed)
    samplers = tuple(samplers) if not isinstance(samplers, str) else (samplers,)
    if not samplers:
        raise ConfigError("samplers: at least one sampler is needed, got none")
    for name in samplers:
        checks.choice("samplers", name, SAMPLERS)
    time_limit = checks.positive_float("time_limit", time_limit)
    total_time = checks.positive_float("total_time", total_time)
    max_samples = checks.positive_int("max_samples", max_samples)
    climb = checks.int_in("climb", climb, 1, shipped_ladder_rungs())
    if not isinstance(video, bool):
        raise ConfigError(f"video: must be True or False, got {video!r}")
    if library is not None:
        checks.existing_dir("library", library)
    return dict(
        seed=seed, samplers=samplers, climb=climb, time_limit=time_limit, total_time=total_time, max_samples=max_samples
    )


def demo_tasks(
    *, seed, samplers, climb, time_limit, total_time, max_samples, out, library, video, robot="hrp2"
) -> list[BenchTask]:
    """The runner's tasks of the demo: :data:`DEMO_SUITES` with one seed, the ladder climbing ``climb`` rungs.

    Each run's files are named ``<terrain>_<sampler>`` (``plans/ladder_primitive.plan.json``,
    ``videos/ladder_primitive.mp4``); no OMPL step logs.
    """

    budgets = dict(
        seeds=[seed],
        samplers=list(samplers),
        time_limit=time_limit,
        total_time=total_time,
        max_samples=max_samples,
        robot=robot,
    )
    tasks = []
    for raw in DEMO_SUITES:
        for task in suite_from_dict(dict(raw, **budgets)).tasks():
            if raw["terrain"] == "ladder":  # each task's terrain mapping is its own
                task.terrain.setdefault("goal", {})["climb_rungs"] = climb
            name = f"{task.suite}_{task.sampler}"
            tasks.append(replace(task, out=str(out), library=str(library), name=name, step_log=False, video=video))
    return tasks


def _say_terrains(tasks: list[BenchTask]) -> None:

    terrains = {t.suite: load_terrain(t.terrain, seed=t.seed) for t in tasks}
    _say(
        "[2/3] terrains: uneven ladder, rung offsets "
        + ", ".join(f"{100 * o:+.1f}" for o in terrains["ladder"].ladder.offsets)
        + f" cm, climb {terrains['ladder'].climb_rungs} rungs; flat course of {terrains['flat'].goal_distance:g} m"
    )


def _say_row(row: ResultRow) -> None:
    name = f"    {row.suite} / {row.sampler}"
    if not row.success:
        _say(f"{name}: plan FAILED ({row.error})")
        return
    _say(
        f"{name}: {row.steps} steps, {row.samples} samples, planned in {row.time_s:.1f} s; MuJoCo: "
        + ("success" if row.validated else "FAILED")
        + f" (base rise {row.base_rise:+.2f} m, max tracking error {row.max_tracking_error:.3f} rad)"
        + ("" if row.validated else f" -- {(row.error or '')[:160]}")
    )


_COLUMNS = (
    ("suite", "terrain", "{}"),
    ("sampler", "sampler", "{}"),
    ("success", "planned", "{}"),
    ("time_s", "time [s]", "{:.1f}"),
    ("samples", "samples", "{}"),
    ("steps", "steps", "{}"),
    ("joint_travel_arms", "arm travel [rad]", "{:.1f}"),
    ("joint_travel_legs", "leg travel [rad]", "{:.1f}"),
    ("joint_travel_torso", "torso travel [rad]", "{:.2f}"),
    ("torque_integral", "∫τᵀτ dt", "{:.3g}"),
    ("torque_integral_executed", "∫τᵀτ dt in MuJoCo", "{:.3g}"),
    ("ang_mom_peak", "peak |L|", "{:.2f}"),
    ("ang_mom_peak_executed", "peak |L| in MuJoCo", "{:.2f}"),
    ("still_limb_travel", "still-limb travel [rad]", "{:.1f}"),
    ("validated", "MuJoCo", "{}"),
)


def _cell(row: ResultRow, key: str, fmt: str) -> str:
    v = row.value(key)
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "—"
    return fmt.format(v)


def _write_report(out: Path, runs: list[ResultRow], *, seed: int, total: float, library, statuses) -> None:
    lines = [
        "# natmo demo",
        "",
        f"Seed {seed}; total {total:.0f} s. Primitive library: `{library.folder}` ({', '.join(library.names())}).",
        "",
        *md.table([c[1] for c in _COLUMNS], [[_cell(row, k, f) for k, _, f in _COLUMNS] for row in runs]),
        md.row(["RL baseline", "see `natmo rl`", *["—"] * (len(_COLUMNS) - 2)]),
    ]
    lines += ["", "## Per run", ""]
    for row in runs:
        lines.append(
            f"- **{row.suite} / {row.sampler}**: "
            + (
                f"plan `{row.plan or ''}`; validation {'succeeded' if row.validated else 'failed'}"
                + (f" ({row.error})" if row.error else "")
                + (f"; video `{row.video}`" if row.video else f"; no video ({row.video_message or ''})")
                if row.success
                else f"planning failed: {row.error}"
            )
        )
    lines += ["", "## Primitive library", ""] + [f"- {n}: {s}" for n, s in statuses.items()]
    atomic_write_bytes(out / "summary.md", ("\n".join(lines) + "\n").encode())
    doc = {"format": "natmo-demo", "version": 1, "seed": seed, "total_s": total, "runs": [r.to_dict() for r in runs]}
    atomic_write_bytes(out / "summary.json", json_bytes(doc, indent=1))
    _plot(out, runs)


def _plot(out: Path, runs: list[ResultRow]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in runs if r.success]
    if not ok:
        return
    keys = [
        ("samples", "samples"),
        ("joint_travel_arms", "arm travel [rad]"),
        ("joint_travel_legs", "leg travel [rad]"),
        ("ang_mom_peak", "peak |L| [kg m²/s]"),
    ]
    fig, axes = plt.subplots(1, len(keys), figsize=(3.2 * len(keys), 3.0))
    labels = [f"{r.suite}\n{r.sampler}" for r in ok]
    colors = ["tab:blue" if r.sampler == Sampler.PRIMITIVE else "tab:orange" for r in ok]
    for ax, (k, title) in zip(axes, keys, strict=True):
        ax.bar(range(len(ok)), [0 if r.value(k) is None else r.value(k) for r in ok], color=colors)
        ax.set_xticks(range(len(ok)), labels, fontsize=7)
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    with AtomicWrite(out / "comparison.png") as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
