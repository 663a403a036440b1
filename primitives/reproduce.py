"""The paper's trajectory-optimization results and Table I, reproduced with numbers.

Usage::

    python -m natmo.primitives.reproduce arm        # Figs. 3-5: 1-DOF arm with / without gravity
    python -m natmo.primitives.reproduce reaching   # Fig. 6: three objectives compared
    python -m natmo.primitives.reproduce table1     # Table I and the automatic coordinate choice

Each prints its figures and whether the paper's claim holds here.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from natmo.primitives.arm1dof import optimize_arm
from natmo.primitives.reaching import compare_reaching
from natmo.primitives.sensitivity import choose_coordinates, sensitivity_table
from natmo.robot import Robot, Stance, coordinates_for
from natmo.robot.roles import table1_columns

__all__ = ["arm_report", "reaching_report", "table1_report", "main"]


def arm_report() -> tuple[str, bool]:
    """1-DOF arm: deviation from the straight motion with and without gravity."""
    free, grav = optimize_arm(gravity=False), optimize_arm(gravity=True)
    dev = float(np.abs(grav.theta - free.theta).max())
    holds = free.overshoot < 1e-6 and grav.overshoot > np.radians(5)
    lines = [
        "1-DOF arm, 90 deg -> 45 deg (0 = hanging down) in 1 s, min integral tau^2 (eq. 7):",
        f"  without gravity: overshoot beyond the goal interval {np.degrees(free.overshoot):.2f} deg, "
        f"cost {free.cost:.3g}",
        f"  with gravity:    overshoot {np.degrees(grav.overshoot):.2f} deg (sags to {np.degrees(grav.lowest):.1f} deg "
        f"from hanging down), cost {grav.cost:.3g}; largest deviation from the gravity-free path "
        f"{np.degrees(dev):.1f} deg",
        "  paper: straight toward the goal without gravity, not with it -> "
        + ("reproduced" if holds else "NOT reproduced"),
    ]
    return "\n".join(lines), holds


def reaching_report(*, maxiter: int = 100, robot: str = "hrp2") -> tuple[str, bool]:
    """Reaching: chest twist, hand straightness and joint travel under the three objectives."""
    robot = Robot.load(robot)
    t0 = time.perf_counter()
    out = compare_reaching(robot, maxiter=maxiter, progress=lambda n: print(f"  optimizing {n} ...", flush=True))
    lines = ["Reaching (Fig. 6), both feet fixed, horizontal CoG fixed, eta2 = (z_g, phi_b, q_b, p_rh), 5 via points:"]
    lines.append(
        f"  {'objective':<12}{'chest twist':>13}{'hand dev.':>11}{'travel':>9}{'iters':>7}{'time':>8}  converged"
    )
    for name, (res, m) in out.items():
        lines.append(
            f"  {name:<12}{np.degrees(m.chest_twist):>10.1f} deg{m.hand_deviation:>11.3f}{m.joint_travel:>9.2f}"
            f"{res.iterations:>7}{res.seconds:>7.1f}s  {res.success}"
        )
    twist = {n: m.chest_twist for n, (_, m) in out.items()}
    holds = min(twist, key=twist.get) == "os_accel"
    lines.append(f"  total {time.perf_counter() - t0:.1f} s")
    lines.append(
        "  paper: the operational-space acceleration objective twists the chest least -> "
        + ("reproduced" if holds else "NOT reproduced")
    )
    return "\n".join(lines), holds


def table1_report(robot: str = "hrp2") -> tuple[str, bool]:
    """Table I at the half-sitting posture in double support, and the automatic choice."""
    robot = Robot.load(robot)
    q = robot.posture("half_sitting")
    stance = Stance.from_configuration(robot, q, ["left_foot", "right_foot"])
    coords = coordinates_for(robot, stance, arms="joints")
    table = sensitivity_table(robot, stance, coords, q)
    cols, prescribed = table1_columns(robot, arm=robot.config.joint_groups["right_arm"])
    tau_choice, l_choice = choose_coordinates(table, candidates=[n for n in coords.names if n not in prescribed])
    holds = tau_choice.names[0] == "com_z"
    lines = [
        "Table I: contribution of each coordinate to tau^T tau (per m or rad) and to L (per m/s or rad/s),",
        "half-sitting, double support:",
        table.format(cols),
        "automatic choice:",
        f"  {tau_choice}",
        f"  {l_choice}",
        "  paper: the vertical CoG position most affects the torque -> "
        + ("reproduced" if holds else "NOT reproduced"),
    ]
    return "\n".join(lines), holds


def main(argv=None) -> int:
    """Run one reproduction and print it; exit code 0 when the paper's claim holds."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("which", choices=["arm", "reaching", "table1"])
    parser.add_argument("--robot", default="hrp2", help="reaching, table1: shipped robot name or robot YAML path")
    args = parser.parse_args(argv)
    reports = {
        "arm": arm_report,
        "reaching": lambda: reaching_report(robot=args.robot),
        "table1": lambda: table1_report(args.robot),
    }
    text, holds = reports[args.which]()
    print(text)
    return 0 if holds else 1


if __name__ == "__main__":
    sys.exit(main())
