"""Where a Plan's torque goes: per step, its duration, integral and mean of tau^T tau and the joints that carry it.

    python benchmarks/plan_torques.py PLAN.json [PLAN2.json ...] [--top 4] [--joints J1,J2] [--robot NAME|PATH]

For each Plan (its planned torques and ``torque_integral`` as :mod:`natmo.world.measures` defines
them, the ones ``natmo bench`` reports): the whole Plan's duration,
integral and mean of ``tau^T tau``, still-limb travel and peak |L|, then one line per step with its
nominal path's origin, the ``--top`` joints by mean ``tau_j^2`` and the range [deg] of each of
``--joints``. Comparing two Plans of the same terrain shows which steps and joints make one costlier.
"""

from __future__ import annotations

import argparse

import numpy as np

from natmo.bench.metrics import plan_metrics
from natmo.robot import Robot
from natmo.world import Plan
from natmo.world.measures import plan_motions, torque_integral


def report(path: str, robot_name: str | None, top: int, watch: list[str]) -> None:
    robot = Robot.load(robot_name) if robot_name else None
    plan = Plan.load(path, robot=robot)  # with --robot: the Plan must have been made for it
    if robot is None:
        robot = plan.load_robot() if plan.robot else Robot.load("hrp2")
    m = plan_metrics(plan, robot)
    print(
        f"{path}: {len(plan.steps)} steps, {plan.duration:.1f} s; integral tau^T tau {m['torque_integral']:.3g}, "
        f"mean {m['torque_integral'] / plan.duration:.4g} N^2 m^2; still-limb travel {m['still_limb_travel']:.1f} rad; "
        f"peak |L| {m['ang_mom_peak']:.2f}"
    )
    steps = [s for s in plan.steps if len(s.path) >= 2]  # plan_motions' steps
    for k, (step, motion) in enumerate(zip(steps, plan_motions(plan, robot), strict=True)):
        sq = motion.tau**2  # natmo.world.measures' planned torques (static ones where the motion has no forces)
        ok = np.all(np.isfinite(sq), axis=1)
        integral = torque_integral(motion.times, motion.tau)
        per_joint = sq[ok].mean(axis=0) if ok.any() else np.zeros(robot.n_joints)
        worst = np.argsort(-per_joint)[:top]
        joints = ", ".join(f"{robot.joint_names[j]} {per_joint[j]:.0f}" for j in worst)
        for name in watch:
            angle = np.degrees(np.asarray(step.path)[:, 7 + robot.joint_index(name)])
            joints += f"; {name} {angle.min():.0f}..{angle.max():.0f} deg"
        c = step.change
        print(
            f"  {k:2d} {c.kind:6s} {c.name:10s} {c.target:7s} {step.duration:5.2f} s  integral {integral:9.3g}  "
            f"mean {integral / max(step.duration, 1e-9):8.4g}  [{step.stats.nominal or '-'}]  {joints}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("plans", nargs="+", help="Plan files")
    parser.add_argument("--top", type=int, default=4, help="joints listed per step (default 4)")
    parser.add_argument("--joints", default="", help="comma-separated joints whose range to print per step")
    parser.add_argument("--robot", default=None, help="robot name or YAML path (default: the one the Plan names)")
    args = parser.parse_args()
    for path in args.plans:
        report(path, args.robot, args.top, [j for j in args.joints.split(",") if j])


if __name__ == "__main__":
    main()
