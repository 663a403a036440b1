"""Benchmark of the step planner: validity checks per second, and the primitive prior vs uniform sampling.

Usage: python benchmarks/bench_planner.py [--ladders 10] [--rungs 4] [--climb 1] [--time-limit 5]
       [--max-samples 3000] [--samplers primitive,interpolated,uniform,fixed] [--stock RRTConnect]
       [--log-dir DIR] [--checks 2000] [--library DIR]

1. Validity checks per second (joint limits, sole corners above the ground, coal collisions, the
   equilibrium LP) on configurations of a planned ladder climb, in double support and with four
   contacts. Target: >= 2,000 per second on one core.
2. On ``--ladders`` seeded uneven ladders, the sequence is planned once with the prior; then every
   step of that plan (same stance, same start and transition configurations) is planned again
   with each sampler -- ``primitive`` (the library's primitive for the step, warped onto it),
   ``interpolated`` (the same prior around the interpolated stand-in), ``uniform`` (same planner,
   same budget), ``fixed`` (the primitive's path as it is) -- and,
   with ``--stock NAME``, with that stock OMPL planner on the same constrained space three times:
   with OMPL's own valid state sampler (uniform, projected), with natmo's uniform sampler and
   with the prior as its valid state sampler (PRM-family planners use it; RRT-family planners
   ignore it, so for them the three runs are alike). Printed per
   sampler: step success rate, samples per step (mean and median over solved steps), planning
   time per step, and the joint travel of the limbs that keep their contact (needless motion).
   ``--log-dir`` writes one OMPL benchmark log per ladder (Planner Arena:
   ``ompl.tools.readBenchmarkLog(db, logs, False)``).

Steps in which start and transition coincide (a weight already balanced without the limb) need no
planning; they are counted as solved with 0 samples for every sampler and listed apart.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from natmo.planner import load_terrain, plan_sequence
from natmo.planner.benchmark import resolve_step, step_context, step_problems, stock_step, write_benchmark_log
from natmo.planner.verify import step_surfaces
from natmo.primitives.library import shipped_library
from natmo.primitives.provider import library_provider
from natmo.robot import Robot
from natmo.world.validity import CollisionChecker, StepValidity


def ladder(seed: int, rungs: int, climb: int):
    raw = load_terrain("ladder").source
    raw = {**raw, "ladder": {**raw["ladder"], "rungs": rungs}, "goal": {"climb_rungs": climb}}
    return load_terrain(raw, seed=seed)


def validity_rate(robot, plan, terrain, n: int) -> dict[str, tuple[float, float]]:
    """Checks per wall second and per CPU second on the configurations of a plan, per number of contacts."""
    cc = CollisionChecker(robot, terrain)
    out: dict[str, tuple[float, float]] = {}
    for step, surf in zip(plan.steps, step_surfaces(plan), strict=True):
        key = f"{len(step.contacts)} contacts"
        if key in out:
            continue
        check = StepValidity(robot, cc, step.stance(robot), surfaces=surf)
        qs = [step.path[i % len(step.path)] for i in range(n)]
        t0, c0 = time.perf_counter(), time.process_time()
        for q in qs:
            check.check(q)
        out[key] = (n / (time.perf_counter() - t0), n / (time.process_time() - c0))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ladders", type=int, default=10, help="number of seeded uneven ladders")
    parser.add_argument("--rungs", type=int, default=4)
    parser.add_argument("--climb", type=int, default=1, help="goal: both feet on this rung (1 = first)")
    parser.add_argument("--time-limit", type=float, default=5.0, help="time limit per step [s]")
    parser.add_argument("--max-samples", type=int, default=3000, help="sample budget per step")
    parser.add_argument("--stock", default="", help="also run this stock OMPL planner (RRTConnect, PRM, ...)")
    parser.add_argument("--samplers", default="primitive,uniform,fixed", help="comma-separated natmo samplers")
    parser.add_argument("--checks", type=int, default=2000, help="validity checks for the rate measurement")
    parser.add_argument("--log-dir", default="", help="write OMPL benchmark logs here")
    parser.add_argument("--library", default=None, help="primitive-library folder (default: the cache)")
    parser.add_argument("--robot", default="hrp2", help="shipped robot name or robot YAML path (default: hrp2)")
    args = parser.parse_args()

    robot = Robot.load(args.robot)
    provider = library_provider(shipped_library(robot, folder=args.library)[0], robot=robot)
    samplers = [s for s in args.samplers.split(",") if s]
    runs: dict[str, list[dict]] = {s: [] for s in samplers}
    stock = [f"ompl_{args.stock}{v}" for v in ("", "+uniform", "+prior")] if args.stock else []
    stock_sampler = {"": None, "+uniform": "uniform", "+prior": "primitive"}
    for k in stock:
        runs[k] = []
    trivial = 0
    t_all = time.perf_counter()
    for seed in range(args.ladders):
        terrain = ladder(seed, args.rungs, args.climb)
        plan = plan_sequence(
            terrain, robot=robot, sampler="primitive", time_limit=args.time_limit, seed=seed, nominal=provider
        )
        if seed == 0:
            rates = validity_rate(robot, plan, terrain, args.checks)
            print(
                "validity checks per second, wall / CPU (one core): "
                + ", ".join(f"{k}: {w:,.0f} / {c:,.0f}" for k, (w, c) in rates.items())
            )
        cc = CollisionChecker(robot, terrain)
        per_ladder: dict[str, list[dict]] = {k: [] for k in runs}
        for problem in step_problems(plan, robot):
            if np.allclose(problem.q_start, problem.q_goal):
                trivial += 1
                continue
            prior = provider(step_context(problem))
            for s in samplers:
                r = resolve_step(
                    problem, robot, cc, sampler=s, seed=seed, time_limit=args.time_limit, max_samples=args.max_samples,
                    nominal=prior if s in ("primitive", "fixed") else None,
                )  # fmt: skip
                per_ladder[s].append(r)
            for k in stock:
                per_ladder[k].append(
                    stock_step(
                        problem, robot, cc, planner=args.stock, time_limit=args.time_limit,
                        sampler=stock_sampler[k[len(f"ompl_{args.stock}"):]], seed=seed,
                    )
                )  # fmt: skip
        for k, v in per_ladder.items():
            runs[k] += v
        solved = {k: sum(r["success"] for r in v) for k, v in per_ladder.items()}
        print(
            f"ladder seed {seed}: {len(plan.steps)} steps, {len(per_ladder['primitive'])} non-trivial; solved {solved}"
        )
        if args.log_dir:
            write_benchmark_log(
                Path(args.log_dir) / f"ladder_seed{seed}.log",
                experiment=f"natmo_ladder_seed{seed}",
                planners={f"natmo_{k}" if k in samplers else k: v for k, v in per_ladder.items()},
                time_limit=args.time_limit,
                seed=seed,
                setup=f"natmo: steps of an uneven ladder climb, {args.rungs} rungs, climb {args.climb}, seed {seed}",
            )
    print(
        f"\n{args.ladders} ladders ({args.rungs} rungs, climb {args.climb}), time limit {args.time_limit:g} s and "
        f"{args.max_samples} samples per step; {trivial} trivial steps left out; {time.perf_counter() - t_all:.0f} s"
    )
    print(f"{'sampler':18s} {'steps':>5s} {'solved':>7s} {'samples mean':>12s} {'median':>7s} "
          f"{'time/step mean':>14s} {'median':>7s} {'graph nodes':>11s} {'still-limb travel [rad]':>24s}")  # fmt: skip
    for k, v in runs.items():
        ok = [r for r in v if r["success"]]
        samples = [r["samples"] for r in ok if r.get("samples") is not None]
        nodes = [r["nodes"] for r in ok if r.get("nodes") is not None]
        times = [r["time"] for r in v]
        travel = [r["still_limbs"] for r in ok if r.get("still_limbs") is not None]
        mean_s, med_s = (np.mean(samples), np.median(samples)) if samples else (float("nan"), float("nan"))
        print(
            f"{k:18s} {len(v):5d} {len(ok) / max(len(v), 1):7.0%} {mean_s:12.1f} {med_s:7.1f} "
            f"{np.mean(times):13.2f}s {np.median(times):6.2f}s {np.mean(nodes) if nodes else float('nan'):11.1f} "
            f"{np.mean(travel) if travel else float('nan'):24.2f}"
        )
    for other in ("uniform", "interpolated"):
        both = [
            (p, u)
            for p, u in zip(runs.get("primitive", []), runs.get(other, []), strict=False)
            if p["success"] and u["success"]
        ]
        if not both:
            continue
        sp, su = np.mean([p["samples"] for p, _ in both]), np.mean([u["samples"] for _, u in both])
        tp, tu = np.mean([p["still_limbs"] for p, _ in both]), np.mean([u["still_limbs"] for _, u in both])
        print(
            f"steps solved by both primitive and {other}: {len(both)}; samples per step {sp:.1f} vs {su:.1f}; "
            f"still-limb travel {tp:.2f} vs {tu:.2f} rad (primitive = {100 * tp / max(tu, 1e-9):.0f} % of {other}'s)"
        )


if __name__ == "__main__":
    main()
