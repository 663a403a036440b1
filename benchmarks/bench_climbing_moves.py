"""The shipped climbing moves with and without the joints' speed beside L^T L (not a test).

Usage: python benchmarks/bench_climbing_moves.py [--robot hrp2] [--only NAME ...]

For each ``configs/primitives/ladder_*.yaml`` move (weight shifts excluded), built on its own
terrain as the library builds it, prints: the arc's clearance factor, the duration the planner's
time parameterization gives its joint path (``time_parameterize``), the arms' joint travel against
that of a straight line between the move's ends, the still limbs' travel, the mean static
tau^T tau over the via points and the peak |L| -- with the spec's ``joint_velocity_weight`` and
with 0 (L^T L alone). A primitive built alone can differ in its last bits from the same
primitive inside a library build (README, *Design notes*).
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from natmo.planner.step_planner import time_parameterize
from natmo.primitives.climbing import climbing_step
from natmo.primitives.library import climbing_terrain
from natmo.primitives.spec import builtin_specs, load_spec
from natmo.robot import Robot
from natmo.world.measures import group_travel, still_limb_travel


def _row(robot, step) -> str:
    q = step.result.q
    arms = group_travel(robot, q)["joint_travel_arms"]
    line = group_travel(robot, q[[0, -1]])["joint_travel_arms"]
    return (
        f"clearance x{step.clearance.get('factor', 1.0):<4g} T {time_parameterize(robot, q)[-1]:5.2f} s  "
        f"arms {arms:5.2f} rad (line {line:4.2f})  still {still_limb_travel(robot, q, step.limb):5.2f} rad  "
        f"mean tau^T tau {step.result.tau_sq.mean():7.0f}  peak |L| {np.abs(step.result.momentum).max():.3f}"
        + ("" if step.result.success else "  (FAILED)")
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="hrp2")
    ap.add_argument("--only", nargs="*", help="spec names (default: every climbing move)")
    args = ap.parse_args()
    robot = Robot.load(args.robot)
    for path in builtin_specs():
        spec = load_spec(path, robot=robot)
        if spec.kind != "climbing" or (args.only and spec.name not in args.only):
            continue
        terrain, _ = climbing_terrain(spec)
        params = spec.climbing_params()
        print(spec.name)
        for w in (params.joint_velocity_weight, 0.0):
            step = climbing_step(
                robot, terrain.ladder, limb=spec.parameters["limb"], params=replace(params, joint_velocity_weight=w),
                terrain=terrain,
            )  # fmt: skip
            print(f"  joint_velocity_weight {w:<5g} {_row(robot, step)}")


if __name__ == "__main__":
    main()
