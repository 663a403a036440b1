"""``natmo plan``: plan a contact sequence on a terrain and write the Plan.

    natmo plan --terrain configs/terrain/ladder.yaml --seed 3 --prior primitive --out ladder.plan.json

Prints one line per planned step (contact change, samples, validity checks, nodes, time) and a
summary; ``--log DIR`` also writes an OMPL benchmark log of the per-step runs (Planner Arena).

Every argument is checked (:mod:`natmo.checks`) before planning starts, the outputs' writability
included, so a long plan is never lost to an unwritable ``--out``. When the search fails after
some steps, those steps are written as ``<out>.partial.json`` (``stats.partial`` true) and the
command fails with the planner's error.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the ``plan`` subcommand to the ``natmo`` command."""
    p = subparsers.add_parser("plan", help="plan a contact sequence (ladder climb or flat walk) and write the Plan")
    p.add_argument("--terrain", default="ladder", help="terrain YAML file or shipped name (default: ladder)")
    p.add_argument("--robot", default="hrp2", help="shipped robot name or robot YAML path (default: hrp2)")
    p.add_argument("--seed", type=int, default=0, help="seed of the terrain's uneven rungs and of the planner")
    p.add_argument(
        "--prior",
        default="primitive",
        help="sampler: primitive (the optimized primitives' prior, default), interpolated (the same prior "
        "around the interpolated stand-in path), uniform or fixed (the primitives' paths as they are)",
        metavar="SAMPLER",
    )
    p.add_argument(
        "--library", default=None, help="primitive-library folder (default: the cache, built there when missing)"
    )
    p.add_argument("--time-limit", type=float, default=10.0, help="planning time per step [s] (default 10)")
    p.add_argument("--total-time", type=float, default=None, help="time for the whole search [s]")
    p.add_argument("--max-samples", type=int, default=3000, help="samples per step planning (default 3000)")
    p.add_argument(
        "--climb", type=int, default=None, help="ladder only: override goal.climb_rungs (1 to the ladder's rungs)"
    )
    p.add_argument("--out", default=None, help="where to write the Plan (default: plan-<terrain>-<seed>.json)")
    p.add_argument("--log", default=None, help="also write an OMPL benchmark log (.log) of the step runs here")
    p.set_defaults(func=_cmd_plan)


def _cmd_plan(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from natmo.planner import PlannerOptions, plan_sequence
    from natmo.planner.benchmark import write_step_log
    from natmo.robot import Robot

    terrain, out = _checked_terrain_and_out(args)
    robot = Robot.load(args.robot)
    options = replace(PlannerOptions(), max_samples=args.max_samples)
    t0 = time.perf_counter()
    print(
        f"planning on {terrain.kind} terrain {args.terrain!r} (seed {args.seed}, fingerprint {terrain.fingerprint}) "
        f"for robot {robot.config.name!r} with sampler {args.prior!r}, {args.time_limit:g} s per step",
        flush=True,
    )

    def progress(i, step) -> None:
        st = step.stats
        print(
            f"  step {i:3d}  {step.change.kind:6s} {step.change.name:10s} {step.change.target:8s}  "
            f"samples {st.samples:5d}  checks {st.validity_checks:6d}  nodes {st.nodes:4d}  "
            f"plan {st.time:6.2f} s  path {len(step.path):3d} pts {step.duration:5.2f} s  "
            f"[{time.perf_counter() - t0:6.1f} s]",
            flush=True,
        )

    try:
        plan = plan_sequence(
            terrain,
            robot=robot,
            sampler=args.prior,
            time_limit=args.time_limit,
            total_time=args.total_time,
            seed=args.seed,
            library=args.library,
            options=options,
            progress=progress,
        )
    except Exception as exc:
        plan = getattr(exc, "plan", None)
        if plan is not None and plan.steps:
            plan.stats = replace(plan.stats, success=False, partial=True, error=str(exc))
            partial = plan.save(out.with_name(f"{out.stem}.partial{out.suffix or '.json'}"))
            print(f"partial plan: the {len(plan.steps)} steps planned before the failure, in {partial}", flush=True)
        if plan is not None and args.log:
            write_step_log(plan, Path(args.log), robot=robot)
        raise
    plan.save(out)
    s = plan.stats
    print(
        f"done: {s.steps} steps ({s.attempted_steps} attempted), {s.samples} samples, "
        f"{s.validity_checks} validity checks, {s.time:.1f} s planning, motion {plan.duration:.1f} s; "
        f"{s.steps_without_primitive} steps without a primitive; wrote {out}"
    )
    for why in s.missing_primitives:
        print(f"  without a primitive: {why}")
    if args.log:
        path = write_step_log(plan, Path(args.log), robot=robot)
        print(f"benchmark log: {path} (ompl.tools.readBenchmarkLog turns it into a Planner Arena database)")
    sys.stdout.flush()
    return 0


def _checked_terrain_and_out(args: argparse.Namespace):
    """Every option checked (the outputs' writability included) before planning; the terrain (with
    ``--climb`` applied) and the Plan's path."""
    from natmo import checks
    from natmo.errors import ConfigError
    from natmo.planner import SAMPLERS, load_terrain
    from natmo.world.terrain import terrain_from_dict

    seed = checks.nonneg_int("--seed", args.seed)
    checks.choice("--prior", args.prior, SAMPLERS)
    checks.positive_float("--time-limit", args.time_limit)
    if args.total_time is not None:
        checks.positive_float("--total-time", args.total_time)
    checks.positive_int("--max-samples", args.max_samples)
    if args.climb is not None:
        checks.positive_int("--climb", args.climb)
    if args.library is not None:
        checks.existing_dir("--library", args.library)
    if args.out is not None:
        checks.writable_file("--out", args.out)
    if args.log is not None:
        checks.writable_file("--log", args.log)
    terrain = load_terrain(args.terrain, seed=seed)
    if args.climb is not None:
        if terrain.ladder is None:
            raise ConfigError(f"--climb: only for a ladder terrain; {args.terrain!r} is a {terrain.kind} terrain")
        checks.int_in("--climb", args.climb, 1, len(terrain.ladder.rungs))  # the ladder's rungs
        src = dict(terrain.source)
        src["goal"] = {**src.get("goal", {}), "climb_rungs": args.climb}
        terrain = terrain_from_dict({**terrain.to_dict(), "source": src})
    return terrain, checks.writable_file("--out", args.out or f"plan-{terrain.kind}-{seed}.json")
