"""Microbenchmark of the dynamics core: microseconds per call (not a test).

Usage: python benchmarks/bench_dynamics.py [--robot hrp2] [--n 2000] [--seed 0]

Prints, for the shipped HRP-2-class model in double support and in a four-contact ladder-like
stance: forward kinematics with all joint Jacobians, inverse dynamics with the contact QP (the
least-norm fast path and the QP itself), the equilibrium test, and one projection onto a stance
from a random perturbation. Targets on a 2-core machine: contact ID <= 300 us, equilibrium
<= 300 us, projection <= 2 ms.
"""

from __future__ import annotations

import argparse
import time
from functools import partial

import numpy as np
import pinocchio as pin

from natmo.robot import ContactDynamics, Equilibrium, Robot, Stance, project
from natmo.robot.roles import resolve_roles


def per_call_us(fn, n: int) -> float:
    """Median over 5 repeats of the mean time per call [us]."""
    fn()
    reps = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        reps.append((time.perf_counter() - t0) / n * 1e6)
    return float(np.median(reps))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="hrp2")
    parser.add_argument("--n", type=int, default=2000, help="calls per repeat")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    robot = Robot.load(args.robot)
    rng = np.random.default_rng(args.seed)
    q = robot.posture("half_sitting")
    z = np.zeros(robot.nv)
    model = robot.model
    data = model.createData()
    rows = []

    def fk_all():
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)

    rows.append(("forward kinematics + all joint Jacobians", per_call_us(fk_all, args.n)))
    arms_up = q.copy()
    arms_up[7 + robot.joint_indices(resolve_roles(robot, ["right_shoulder_pitch", "left_shoulder_pitch"]))] = -2.5
    stances = {
        "2 feet": (q, Stance.from_configuration(robot, q, ["left_foot", "right_foot"])),
        "2 feet + 2 hands": (
            arms_up,
            Stance.from_configuration(robot, arms_up, ["left_foot", "right_foot", "left_hand", "right_hand"]),
        ),
    }
    hard = z.copy()
    hard[0] = -1.3  # forces the QP (the least-norm forces leave the friction pyramids)
    for label, (qs, stance) in stances.items():
        for solver in ("osqp", "daqp"):
            dyn = ContactDynamics(robot, stance, solver=solver)
            rows.append(
                (
                    f"inverse dynamics, {label}, least-norm path [{solver}]",
                    per_call_us(partial(dyn.inverse_dynamics, qs, z, z), args.n),
                )
            )
            if label == "2 feet":
                rows.append(
                    (
                        f"inverse dynamics, {label}, QP path [{solver}]",
                        per_call_us(partial(dyn.inverse_dynamics, qs, z, hard), args.n),
                    )
                )
            eq = Equilibrium(robot, stance, solver=solver)
            rows.append((f"equilibrium test, {label} [{solver}]", per_call_us(partial(eq.check, qs), args.n)))
        starts = [pin.integrate(model, qs, rng.normal(scale=0.1, size=robot.nv)) for _ in range(200)]
        it = iter(starts * (args.n // 200 + 10))
        rows.append(
            (
                f"projection from a 0.1 rad perturbation, {label}",
                per_call_us(lambda it=it, st=stance: project(robot, next(it), st), max(args.n // 20, 10)),
            )
        )
    width = max(len(r[0]) for r in rows)
    print(f"natmo dynamics benchmark: robot {robot.config.name}, {args.n} calls x 5 repeats (median)")
    for name, us in rows:
        print(f"  {name:<{width}}  {us:9.1f} us")


if __name__ == "__main__":
    main()
