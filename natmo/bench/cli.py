"""``natmo demo`` and ``natmo bench`` subcommands (registered by :mod:`natmo.cli`)."""

from __future__ import annotations

import argparse

from natmo.errors import ConfigError

__all__ = ["register"]


def _cmd_demo(args: argparse.Namespace) -> int:
    # run_demo checks every argument (naming the API's parameter); name the CLI's options here
    from natmo import checks
    from natmo.bench.demo import run_demo

    checks.writable_dir("--out", args.out)
    checks.nonneg_int("--seed", args.seed)
    checks.positive_float("--time-limit", args.time_limit)
    checks.positive_int("--max-samples", args.max_samples)
    checks.positive_int("--climb", args.climb)
    if args.library is not None:
        checks.existing_dir("--library", args.library)

    run_demo(
        out=args.out,
        seed=args.seed,
        time_limit=args.time_limit,
        max_samples=args.max_samples,
        climb=args.climb,
        video=not args.no_video,
        library=args.library,
        robot=args.robot,
    )
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from natmo import checks
    from natmo.bench.runner import run_suite
    from natmo.bench.suite import load_suite

    if args.seeds is not None:
        checks.positive_int("--seeds", args.seeds)
    checks.positive_int("--workers", args.workers)
    checks.choice("--backend", args.backend, ("local", "ray"))
    if args.library is not None:
        checks.existing_dir("--library", args.library)
    if args.out is not None:
        checks.writable_dir("--out", args.out)
    suite = load_suite(args.suite)  # fails before any run on a bad suite
    if args.seeds is not None:
        from dataclasses import replace

        suite = replace(suite, seeds=suite.seeds[: args.seeds])
    out = checks.writable_dir("--out", args.out or f"natmo-bench-{suite.name}")
    from natmo.world.pacing import pace_options

    pace_options(
        args.timing, args.comfort, **({} if args.join is None else {"join": args.join})
    )  # refused before any run
    rows = run_suite(
        suite, out, workers=args.workers, backend=args.backend, address=args.address, library=args.library,
        timing=args.timing, comfort=args.comfort, join=args.join,
    )  # fmt: skip
    ok = sum(r.success for r in rows)
    print(f"{len(rows)} runs, {ok} planned; results in {out}/ (summary.md, results.csv, ompl.db, plots)")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from natmo import checks
    from natmo.bench.report import build_report

    checks.writable_dir("--out", args.out)
    if args.bench is not None:
        checks.existing_dir("--bench", args.bench)

    out = build_report(args.out, bench=args.bench, quick=args.quick, only=args.only, robot=args.robot)
    print(f"report: {(out / 'report.md').resolve()} and {(out / 'report.html').resolve()}")
    return 0


def _ladder_text() -> str:
    """The demo's ladder, as its file describes it (``shipped 8-rung ladder``), for the help text."""
    from natmo.bench.demo import shipped_ladder_rungs

    try:
        return f"shipped {shipped_ladder_rungs()}-rung ladder"
    except (ConfigError, KeyError, TypeError):  # a broken install must not break every command's parser
        return "shipped ladder"


def register(sub) -> None:
    """Add the ``demo``, ``bench`` and ``report`` subcommands."""
    p = sub.add_parser("demo", help="the main job: plan an uneven ladder and a flat course, validate in MuJoCo, report")
    p.add_argument("--out", default="natmo-demo", help="report folder (default: natmo-demo)")
    p.add_argument("--seed", type=int, default=3, help="seed of the terrain and planners (default: 3)")
    p.add_argument("--time-limit", type=float, default=30.0, help="planning time per step [s] (default: 30)")
    p.add_argument("--max-samples", type=int, default=3000, help="samples per step planning (default: 3000)")
    p.add_argument("--climb", type=int, default=2, help=f"rungs to climb on the {_ladder_text()} (default: 2)")
    p.add_argument("--no-video", action="store_true", help="skip the validation videos")
    p.add_argument("--library", default=None, help="primitive-library folder (default: the cache)")
    p.add_argument("--robot", default="hrp2", help="shipped robot name or robot YAML path (default: hrp2)")
    p.set_defaults(func=_cmd_demo)
    p = sub.add_parser("bench", help="run a benchmark suite (configs/bench/*.yaml or a file)")
    p.add_argument("suite", help="suite name (ladder, flat, tiny) or path to a suite file")
    p.add_argument("--out", default=None, help="results folder (default: natmo-bench-<suite>)")
    p.add_argument("--workers", type=int, default=1, help="parallel runs (default: 1)")
    p.add_argument("--backend", default="local", help="local or ray (default: local)")
    p.add_argument("--address", default=None, help="Ray cluster address (with --backend ray)")
    p.add_argument("--seeds", type=int, default=None, help="only the first N seeds of the suite")
    p.add_argument(
        "--library",
        default=None,
        help="primitive-library folder for the prior (default: the cache, built there when missing)",
    )
    p.add_argument(
        "--timing",
        default="toppra",
        choices=("toppra", "quasi-static"),
        help="how the Plans are timed: toppra (time-optimal under torque and contact limits, default) or "
        "quasi-static (the old law, for comparison)",
    )
    p.add_argument(
        "--comfort", type=float, default=None, help="fraction of the time-optimal speed in (0, 1] (default 0.8)"
    )
    p.add_argument(
        "--join",
        default=None,
        choices=("none", "swing", "walk"),
        help="consecutive steps timed as one: none (every step from rest to rest), swing (a foot's weight "
        "shift and its swing), walk (also a landing and the next weight shift); default: PaceOptions' join",
    )
    p.set_defaults(func=_cmd_bench)
    p = sub.add_parser("report", help="the paper's claims reproduced with numbers: Markdown and one HTML page")
    p.add_argument("--out", default="natmo-report", help="output folder (default: natmo-report)")
    p.add_argument("--bench", default=None, help="a natmo bench or natmo demo folder for the planner comparison")
    p.add_argument("--quick", action="store_true", help="cheaper reaching optimization (smoke runs)")
    p.add_argument("--robot", default="hrp2", help="shipped robot name or robot YAML path (default: hrp2)")
    sections = "arm reaching table1 walking climbing planner naturalness"
    p.add_argument("--only", nargs="+", default=None, help=f"sections: {sections}")
    p.set_defaults(func=_cmd_report)
