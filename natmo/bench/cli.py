"""``natmo demo`` and ``natmo bench`` subcommands (registered by :mod:`natmo.cli`)."""

from __future__ import annotations

import argparse

__all__ = ["register"]


def _cmd_demo(args: argparse.Namespace) -> int:
    from natmo.bench.demo import run_demo

    run_demo(out=args.out, seed=args.seed, time_limit=args.time_limit, video=not args.no_video, library=args.library)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from natmo.bench.runner import run_suite
    from natmo.bench.suite import load_suite

    suite = load_suite(args.suite)  # fails before any run on a bad suite
    if args.seeds is not None:
        from dataclasses import replace

        suite = replace(suite, seeds=suite.seeds[: args.seeds])
    out = args.out or f"natmo-bench-{suite.name}"
    rows = run_suite(suite, out, workers=args.workers, backend=args.backend, address=args.address, library=args.library)
    ok = sum(bool(r.get("success")) for r in rows)
    print(f"{len(rows)} runs, {ok} planned; results in {out}/ (summary.md, results.csv, ompl.db, plots)")
    return 0


def register(sub) -> None:
    """Add the ``demo`` and ``bench`` subcommands."""
    p = sub.add_parser("demo", help="the main job: plan an uneven ladder and a flat course, validate in MuJoCo, report")
    p.add_argument("--out", default="natmo-demo", help="report folder (default: natmo-demo)")
    p.add_argument("--seed", type=int, default=3, help="seed of the terrain and planners (default: 3)")
    p.add_argument("--time-limit", type=float, default=5.0, help="planning time per step [s] (default: 5)")
    p.add_argument("--no-video", action="store_true", help="skip the validation videos")
    p.add_argument("--library", default=None, help="primitive-library folder (default: the cache)")
    p.set_defaults(func=_cmd_demo)
    p = sub.add_parser("bench", help="run a benchmark suite (configs/bench/*.yaml or a file)")
    p.add_argument("suite", help="suite name (ladder, flat, tiny) or path to a suite file")
    p.add_argument("--out", default=None, help="results folder (default: natmo-bench-<suite>)")
    p.add_argument("--workers", type=int, default=1, help="parallel runs (default: 1)")
    p.add_argument("--backend", default="local", help="local or ray (default: local)")
    p.add_argument("--address", default=None, help="Ray cluster address (with --backend ray)")
    p.add_argument("--seeds", type=int, default=None, help="only the first N seeds of the suite")
    p.add_argument("--library", default=None, help="primitive-library folder for the prior (default: none)")
    p.set_defaults(func=_cmd_bench)
