"""``natmo primitives`` subcommands: build the library, show a primitive.

    natmo primitives build [--out DIR] [--only NAME] [--force] [--robot NAME|FILE]
    natmo primitives show NAME [--out DIR] [--png FILE] [--robot NAME|FILE]

``build`` computes every shipped spec (``configs/primitives/*.yaml``) into the library folder
(default ``$NATMO_CACHE/primitives/<robot hash>``, ``NATMO_CACHE`` defaulting to
``~/.cache/natmo``), skipping files that are up to date (same robot model, same spec content),
with a tqdm progress bar. ``show`` prints a primitive's summary and writes a PNG plot of its joint
angles per group, its CoM path and ``|L|`` (default ``<NAME>.png`` in the current folder).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

__all__ = ["register", "plot_primitive"]


def _library(args):
    from natmo.primitives.library import PrimitiveLibrary, default_library_dir
    from natmo.robot import Robot

    robot = Robot.load(args.robot)
    folder = Path(args.out) if args.out else default_library_dir(robot)
    return robot, PrimitiveLibrary(folder, robot)


def _cmd_build(args: argparse.Namespace) -> int:
    import time

    from tqdm import tqdm

    from natmo import checks
    from natmo.errors import ConfigError
    from natmo.primitives.spec import builtin_specs, load_spec

    if args.out:
        checks.writable_dir("--out", args.out)
    robot, lib = _library(args)
    specs = [load_spec(p, robot=robot) for p in builtin_specs()]
    if args.only:
        specs = [s for s in specs if s.name in args.only]
        missing = sorted(set(args.only) - {s.name for s in specs})
        if missing:
            raise ConfigError(f"--only: no shipped spec named {missing}")
    print(f"primitive library {lib.folder} (robot {robot.config.name}, model {robot.model_hash})")
    t0 = time.perf_counter()
    failed = 0
    with tqdm(total=len(specs), unit="primitive") as bar:

        def progress(name: str, status: str) -> None:
            nonlocal failed
            failed += status.startswith("failed")
            bar.write(f"  {name}: {status}")
            bar.update(1)

        lib.build(specs, force=args.force, progress=progress)
    print(f"{len(specs)} primitives in {time.perf_counter() - t0:.1f} s, {failed} failed")
    return 1 if failed else 0


def plot_primitive(robot, prim, path: str | Path) -> Path:
    """Write a PNG of a primitive: joint angles per group, CoM path, |L|.

    Args:
        robot: The robot it was made for.
        prim: The :class:`~natmo.primitives.library.Primitive`.
        path: The PNG file.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from natmo.primitives.posture import finite_difference_velocities

    q, t = prim.path, prim.times
    groups = [g for g in ("right_leg", "left_leg", "torso", "right_arm", "left_arm") if g in robot.config.joint_groups]
    fig, axes = plt.subplots(2, 4, figsize=(16, 7), constrained_layout=True)
    for ax, g in zip(axes.flat, groups, strict=False):
        for j in robot.joint_indices(g):
            ax.plot(t, np.degrees(q[:, 7 + j]), label=robot.joint_names[j])
        ax.set_title(g)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("angle [deg]")
        ax.legend(fontsize=6)
    com = np.array([robot.com(qk) for qk in q])
    ax = axes.flat[5]
    for i, a in enumerate("xyz"):
        ax.plot(t, com[:, i], label=f"com_{a}")
    ax.set_title("CoM [m]")
    ax.legend(fontsize=7)
    v = finite_difference_velocities(robot, q, t)
    lm = np.array([robot.angular_momentum(qk, vk) for qk, vk in zip(q, v, strict=True)])
    ax = axes.flat[6]
    ax.plot(t, np.linalg.norm(lm, axis=1), "k", label="|L|")
    for i, a in enumerate("xyz"):
        ax.plot(t, lm[:, i], lw=0.8, label=f"L_{a}")
    ax.set_title("angular momentum about the CoG [kg m^2/s]")
    ax.legend(fontsize=7)
    ax = axes.flat[7]
    ax.plot(com[:, 0], com[:, 2], label="CoM (x, z)")
    if prim.moving_contact:
        frame = robot.contact_spec(prim.moving_contact).frame
        pos = np.array([robot.frame_placement(qk, frame).translation for qk in q])
        ax.plot(pos[:, 0], pos[:, 2], label=f"{prim.moving_contact} (x, z)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("side view [m]")
    ax.legend(fontsize=7)
    fig.suptitle(f"{prim.name} ({prim.kind}): {len(t)} via points, {prim.duration:.2f} s")
    path = Path(path)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _cmd_show(args: argparse.Namespace) -> int:
    from natmo import checks

    if args.out:
        checks.existing_dir("--out", args.out)
    checks.writable_file("--png", args.png or f"{args.name}.png")
    robot, lib = _library(args)
    prim = lib.get(args.name)
    print(f"primitive {prim.name} ({prim.kind}) from {lib.file(prim.name)}")
    print(f"  {len(prim.times)} via points over {prim.duration:.3f} s; robot model {prim.robot_hash}")
    print(
        f"  anchor {prim.anchor_contact} at {np.round(prim.anchor_pose.translation, 4).tolist()}, "
        f"moving {prim.moving_contact}"
    )
    for ph in prim.schedule:
        print(f"  {ph['phase']:>18s} {ph['t_start']:.3f}-{ph['t_end']:.3f} s: {', '.join(ph['contacts'])}")
    for key in ("torque_vars", "momentum_vars"):
        if key in prim.coordinates:
            print(f"  {key}: {', '.join(prim.coordinates[key])}")
    print("  parameters: " + ", ".join(f"{k}={v}" for k, v in prim.parameters.items()))
    print("  cost: " + ", ".join(f"{k}={v:.4g}" for k, v in prim.cost.items()))
    st = prim.stats
    print(f"  solver: {st.method}; {st.evaluations} evaluations, {st.wall_time_s:.2f} s")
    png = Path(args.png) if args.png else Path(f"{prim.name}.png")
    plot_primitive(robot, prim, png)
    print(f"  plot: {png}")
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from natmo.primitives.reproduce import main as reproduce

    return reproduce([args.which])


def register(subparsers) -> None:
    """Add ``natmo primitives ...`` to the ``natmo`` command."""
    p = subparsers.add_parser("primitives", help="build the motion-primitive library, show a primitive")
    sub = p.add_subparsers(dest="primitives_command", required=True)
    b = sub.add_parser("build", help="compute the shipped primitive specs into the library (cached)")
    b.add_argument("--out", help="library folder (default $NATMO_CACHE/primitives/<robot hash>, ~/.cache/natmo)")
    b.add_argument("--only", action="append", metavar="NAME", help="build only this primitive (repeatable)")
    b.add_argument("--force", action="store_true", help="rebuild up-to-date primitives too")
    b.add_argument("--robot", default="hrp2", help="robot name or YAML path (default hrp2)")
    b.set_defaults(func=_cmd_build)
    s = sub.add_parser("show", help="print a primitive's summary and plot it to a PNG")
    s.add_argument("name", help="primitive name (walk_step_left, ladder_left_hand_up...)")
    s.add_argument("--out", help="library folder (default as for build)")
    s.add_argument("--png", help="PNG file to write (default NAME.png)")
    s.add_argument("--robot", default="hrp2", help="robot name or YAML path (default hrp2)")
    s.set_defaults(func=_cmd_show)
    r = sub.add_parser("reproduce", help="a paper result with numbers: arm (Figs. 3-5), reaching (Fig. 6), table1")
    r.add_argument("which", choices=["arm", "reaching", "table1"])
    r.set_defaults(func=_cmd_reproduce)
