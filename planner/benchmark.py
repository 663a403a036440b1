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
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from natmo.planner.plan import Plan

    from natmo.robot.model import Robot

__all__ = ["write_benchmark_log", "write_step_log", "RUN_PROPERTIES"]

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
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(path)
    return path


def write_step_log(plan: Plan, path: Path, *, robot: Robot | None = None) -> Path:
    """Write every attempted step planning of ``plan`` as one OMPL benchmark log.

    ``path`` is a ``.log`` file or a folder (then ``<folder>/natmo_<sampler>_seed<seed>.log``).
    """
    path = Path(path)
    if path.suffix != ".log":
        path = path / f"natmo_{plan.sampler}_seed{plan.seed}.log"
    records = plan.stats.get("step_records", [])
    src = plan.terrain.get("source", {})
    setup = f"natmo step planning, terrain {src.get('type', '?')} seed {plan.terrain.get('seed')}"
    if robot is not None:
        setup += f", robot {robot.config.name} ({robot.model_hash})"
    return write_benchmark_log(
        path,
        experiment=f"natmo_{src.get('type', 'terrain')}",
        planners={f"natmo_{plan.sampler}": records},
        time_limit=float(plan.stats.get("time_limit", 0.0)),
        seed=int(plan.seed or 0),
        setup=setup,
        total_time=float(plan.stats.get("time", 0.0)),
    )
