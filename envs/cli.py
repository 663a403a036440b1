"""Subcommands of the environments: ``natmo validate`` and ``natmo example-plan``.

natmo validate PLAN_FILE [--video out.mp4|out.gif] [--camera side] [--robot NAME|PATH] [--json FILE]
               [--solver daqp] [--push T,JX,JY,JZ] [--mass-scale K] [--mass-noise E]
               [--timing plan|toppra|quasi-static] [--comfort C]
    Execute a Plan in MuJoCo physics with the whole-body torque controller; print the report; exit
    0 on success, 1 when the plan fails in physics, 2 on a natmo error (wrong robot or terrain...).
    The robot is the one the Plan names unless --robot says otherwise.
natmo retime PLAN_FILE [--out FILE] [--timing toppra|quasi-static|plan] [--comfort C]
    Time every step anew (time-optimal under torque and contact limits at a comfort fraction, the
    old quasi-static law, or the Plan's own stamps), check it against the whole-body controller's
    contact model and stretch the infeasible ones (natmo.envs.timing); print what binds each step;
    write the retimed Plan (default: over PLAN_FILE).
natmo example-plan {stand,com-shift,step,reach-grasp,climb-rung} OUT [--seed S]
    Write one of the small hand-made Plans (natmo.envs.plans) to try the validator with.
"""

from __future__ import annotations

import argparse

__all__ = ["register"]

_EXAMPLES = ("stand", "com-shift", "step", "reach-grasp", "climb-rung")


def _cmd_validate(args: argparse.Namespace) -> int:
    from natmo import checks
    from natmo.envs.validation import validate

    checks.existing_file("plan", args.plan)
    if args.seed is not None:
        checks.nonneg_int("--seed", args.seed)
        if args.terrain is None:  # it only draws --terrain's rungs: alone it would be ignored
            from natmo.errors import ConfigError

            raise ConfigError(f"--seed: only with --terrain (it draws that terrain's rungs), got --seed {args.seed}")
    checks.nonneg_float("--settle", args.settle)
    checks.positive_float("--time-scale", args.time_scale)
    checks.positive_float("--mass-scale", args.mass_scale)
    checks.fraction("--mass-noise", args.mass_noise)
    checks.nonneg_int("--mass-seed", args.mass_seed)
    if args.video is not None:
        checks.writable_file("--video", args.video)
        if not str(args.video).lower().endswith((".mp4", ".gif")):
            from natmo.errors import ConfigError

            raise ConfigError(f"--video: must end in .mp4 or .gif, got {args.video!r}")
    if args.json is not None:
        checks.writable_file("--json", args.json)

    from natmo.io import atomic_write_bytes
    from natmo.robot import Robot

    robot = None if args.robot is None else Robot.load(args.robot)  # None: the one the Plan names
    terrain = None
    if args.terrain is not None:
        from natmo.world.terrain import load_terrain

        terrain = load_terrain(args.terrain, seed=args.seed)
    push = None
    if args.push is not None:
        from natmo.envs.validation import Push

        try:
            t, jx, jy, jz = (float(x) for x in args.push.split(","))
        except ValueError:
            from natmo.errors import ConfigError

            raise ConfigError(f"--push: expected T,JX,JY,JZ (time [s], impulse [N s]), got {args.push!r}") from None
        checks.nonneg_float("--push: T", t)
        for name, j in (("JX", jx), ("JY", jy), ("JZ", jz)):
            checks.finite_float(f"--push: {name}", j)
        push = Push(t, (jx, jy, jz))
    report = validate(
        args.plan,
        robot=robot,
        terrain=terrain,
        video=args.video,
        camera=args.camera,
        settle=args.settle,
        time_scale=args.time_scale,
        solver=args.solver,
        push=push,
        mass_scale=args.mass_scale,
        mass_noise=args.mass_noise,
        mass_seed=args.mass_seed,
        timing=args.timing,
        comfort=args.comfort,
        print_report=True,
    )
    if args.json:
        from natmo.io import json_bytes

        atomic_write_bytes(args.json, json_bytes(report.to_dict(), indent=1))
    return 0 if report.success else 1


def _cmd_retime(args: argparse.Namespace) -> int:
    from natmo import checks
    from natmo.envs.timing import retime

    checks.existing_file("plan", args.plan)
    checks.writable_file("--out", args.out or args.plan)
    from natmo.robot import Robot
    from natmo.world.plan import Plan

    robot = None if args.robot is None else Robot.load(args.robot)
    plan = Plan.load(args.plan, robot=robot)
    if robot is None:  # the robot the Plan names; older Plans name none: HRP-2
        robot = plan.load_robot() if plan.robot else Robot.load("hrp2")
    if args.comfort is not None:
        from natmo.world.pace import check_comfort

        check_comfort(args.comfort, "--comfort")
    new, verdicts = retime(plan, robot, timing=args.timing, comfort=args.comfort)
    for v, step in zip(verdicts, new.steps, strict=True):
        state = "feasible" if v.feasible else f"NOT feasible at any factor (first at t = {v.worst_time:.2f} s)"
        binds = f"  binds: {step.stats.binding}" if step.stats.binding else ""
        print(f"  step {v.index:3d}  x{v.factor:<5g} {v.duration:6.2f} s  {state}{binds}")
    path = new.save(args.out or args.plan)
    print(f"wrote {path} ({plan.duration:.2f} s -> {new.duration:.2f} s)")
    return 0 if all(v.feasible for v in verdicts) else 1


def _cmd_example(args: argparse.Namespace) -> int:
    from natmo import checks
    from natmo.envs import plans

    checks.nonneg_int("--seed", args.seed)
    checks.writable_file("out", args.out)
    from natmo.robot import Robot
    from natmo.world.terrain import load_terrain

    robot = Robot.load(args.robot)
    if args.kind == "reach-grasp":
        plan = plans.reach_grasp_plan(robot, load_terrain("ladder", seed=args.seed))
    elif args.kind == "climb-rung":
        plan = plans.climb_rung_plan(robot, load_terrain("ladder", seed=args.seed))
    else:
        flat = load_terrain("flat")
        make = {"stand": plans.stand_plan, "com-shift": plans.com_shift_plan, "step": plans.foot_step_plan}
        plan = make[args.kind](robot, flat)
    path = plan.save(args.out)
    print(f"wrote {path} ({len(plan.steps)} steps, {plan.duration:.2f} s, terrain {plan.terrain_fingerprint})")
    return 0


def register(subparsers) -> None:
    """Add ``validate`` and ``example-plan`` to the ``natmo`` command."""
    p = subparsers.add_parser("validate", help="execute a Plan in MuJoCo physics and report whether it holds up")
    p.add_argument("plan", help="plan file (JSON written by the planner)")
    p.add_argument("--video", default=None, help="write an .mp4 or .gif of the run (where rendering is available)")
    p.add_argument("--camera", default="side", choices=["side", "oblique", "back", "track"], help="video camera")
    p.add_argument("--robot", default=None, help="robot name or YAML path (default: the robot the plan names)")
    p.add_argument("--terrain", default=None, help="refuse the plan unless made on this terrain (name or YAML)")
    p.add_argument("--seed", type=int, default=None, help="seed of --terrain's uneven rungs")
    p.add_argument("--settle", type=float, default=0.5, help="hold the last posture this long after the plan [s]")
    p.add_argument(
        "--time-scale",
        type=float,
        default=1.0,
        help="diagnosis: run every step this many times slower (default 1: the Plan's timing)",
    )
    p.add_argument("--json", default=None, help="also write the report as JSON to this file")
    p.add_argument("--solver", default="daqp", help="controller QP solver: daqp (default) or a qpsolvers name")
    p.add_argument("--push", default=None, help="impulse on the base: T,JX,JY,JZ (time [s], impulse [N s], 0.1 s)")
    p.add_argument("--mass-scale", type=float, default=1.0, help="factor on the simulated link masses (default 1)")
    p.add_argument("--mass-noise", type=float, default=0.0, help="random per-link mass error, +- this fraction")
    p.add_argument("--mass-seed", type=int, default=0, help="seed of --mass-noise")
    p.add_argument(
        "--timing",
        default="plan",
        choices=("plan", "toppra", "quasi-static"),
        help="plan: the Plan's own stamps (default); toppra or quasi-static: time it anew first",
    )
    p.add_argument("--comfort", type=float, default=None, help="with --timing toppra: fraction of the optimal speed")
    p.set_defaults(func=_cmd_validate)
    r = subparsers.add_parser(
        "retime", help="time a Plan's steps anew (time-optimal) and stretch those the controller cannot follow"
    )
    r.add_argument("plan", help="plan file")
    r.add_argument("--out", default=None, help="where to write the retimed Plan (default: over the input)")
    r.add_argument("--robot", default=None, help="robot name or YAML path (default: the robot the plan names)")
    r.add_argument(
        "--timing",
        default="toppra",
        choices=("toppra", "quasi-static", "plan"),
        help="toppra: time-optimal under torque and contact limits (default); quasi-static: the old law; "
        "plan: keep the Plan's stamps and only stretch",
    )
    r.add_argument(
        "--comfort", type=float, default=None, help="fraction of the time-optimal speed in (0, 1] (default 0.8)"
    )
    r.set_defaults(func=_cmd_retime)
    e = subparsers.add_parser("example-plan", help="write a small hand-made Plan (no planner) to try `natmo validate`")
    e.add_argument("kind", choices=_EXAMPLES)
    e.add_argument("out", help="output plan file")
    e.add_argument("--seed", type=int, default=0, help="ladder seed for reach-grasp and climb-rung (default 0)")
    e.add_argument("--robot", default="hrp2", help="robot name or YAML path (default: hrp2)")
    e.set_defaults(func=_cmd_example)
