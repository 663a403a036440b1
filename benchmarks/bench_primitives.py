"""Benchmark and reproduction of the instantaneous-optimization primitives (not a test).

Usage: python benchmarks/bench_primitives.py [--robot hrp2] [--skip-library]

Prints, on this machine:

1. the walking step (paper Fig. 7) with the library's parameters (70 via points), left and right:
   wall time per step, and knee extension (stance-knee angle, smaller is straighter), arm swing
   (peak-to-peak shoulder pitch), waist yaw and body pitch swing, |L| peak and mean and the
   integral of tau^T tau, against the same step without the objectives (com_z at the
   half-sitting height, the momentum set at nominal);
2. the four ladder-climbing primitives (Fig. 8): wall time each, the smallest equilibrium margin
   over the via points, the largest contact error, joint-limit violation and speed ratio;
3. the whole library (the shipped specs, reaching excluded unless a reaching builder is
   registered) built from scratch into a temporary folder: total wall time.

Targets on a 2-core machine: one walking step <= 10 s, the library <= 10 minutes.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np

from natmo.primitives.climbing import CLIMB_ORDER, check_feasibility, climbing_step
from natmo.primitives.library import PrimitiveLibrary
from natmo.primitives.spec import builtin_specs, load_spec
from natmo.primitives.walking import walking_metrics, walking_step
from natmo.robot import Robot
from natmo.world.terrain import load_terrain

ROWS = [
    ("knee_mean_deg", "stance knee mean [deg]"),
    ("knee_min_deg", "stance knee min [deg]"),
    ("arm_swing_right_deg", "right shoulder pitch p-p [deg]"),
    ("arm_swing_left_deg", "left shoulder pitch p-p [deg]"),
    ("waist_yaw_ptp_deg", "waist yaw p-p [deg]"),
    ("body_pitch_ptp_deg", "body pitch p-p [deg]"),
    ("com_z_mean", "CoM height mean [m]"),
    ("L_peak", "|L| peak [kg m^2/s]"),
    ("L_mean", "|L| mean [kg m^2/s]"),
    ("torque_integral", "int tau^T tau dt [N^2 m^2 s]"),
    ("min_static_margin", "min static-equilibrium margin"),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="hrp2")
    parser.add_argument("--skip-library", action="store_true", help="skip the whole-library build")
    args = parser.parse_args()
    robot = Robot.load(args.robot)
    specs = {p.stem: load_spec(p, robot=robot) for p in builtin_specs()}

    print("== walking step (Fig. 7): instantaneous optimization vs. the same step without the objectives")
    for side in ("left", "right"):
        params = specs[f"walk_step_{side}"].walking_params()
        t0 = time.perf_counter()
        opt = walking_step(robot, side=side, params=params)
        t_opt = time.perf_counter() - t0
        base = walking_step(robot, side=side, params=params, optimize=False)
        m_opt, m_base = walking_metrics(robot, opt), walking_metrics(robot, base)
        print(
            f"walk_step_{side}: {params.via_points} via points, {t_opt:.2f} s per optimized step "
            f"({opt.result.nfev} projections), success {opt.result.success}"
        )
        print(f"  {'':32s} {'optimized':>12s} {'baseline':>12s}")
        for key, label in ROWS:
            print(f"  {label:32s} {m_opt[key]:12.4g} {m_base[key]:12.4g}")

    print("\n== ladder-climbing primitives (Fig. 8): L^T L under static equilibrium")
    ladder = load_terrain("ladder", offsets=np.zeros(len(load_terrain("ladder").ladder.rungs))).ladder
    for limb in CLIMB_ORDER:
        spec = specs[f"ladder_{limb}_up"]
        t0 = time.perf_counter()
        step = climbing_step(robot, ladder, limb=limb, params=spec.climbing_params())
        dt = time.perf_counter() - t0
        f = check_feasibility(robot, step)
        lnorm = np.linalg.norm(step.result.momentum, axis=1)
        print(
            f"{spec.name:22s} {dt:6.2f} s  success {step.result.success}  min margin {f['min_margin']:.3f} "
            f"(4-contact ends {f['end_margin']:.3f})  contact error {f['max_contact_error']:.1e}  "
            f"limit violation {f['max_limit_violation']:.1e}  speed/limit {f['max_velocity_ratio']:.2f}  "
            f"|L| peak {lnorm.max():.3f}"
        )

    if not args.skip_library:
        print("\n== whole library from scratch (shipped specs)")
        with tempfile.TemporaryDirectory() as tmp:
            lib = PrimitiveLibrary(tmp, robot)
            t0 = time.perf_counter()
            status = lib.build(list(specs.values()))
            total = time.perf_counter() - t0
        for name, st in status.items():
            print(f"  {name}: {st}")
        print(f"library build: {len(status)} primitives in {total:.1f} s")


if __name__ == "__main__":
    main()
