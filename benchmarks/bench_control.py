"""Cost of the whole-body controller (natmo.envs.wbc): one control step, QP build + solve.

    python benchmarks/bench_control.py [--steps 2000] [--solvers daqp,qpsolvers:daqp,osqp]
    python benchmarks/bench_control.py --robustness      # pushes and link-mass errors (a few minutes)

The state is the hand-made climb's four-contact stance (both feet on the ground, both hands on rung
3: 36 accelerations + 36 force variables, 30 equalities, 92 + 60 inequality rows) with the measured
velocity perturbed a little every step, so that the active set changes as in a real run. Prints
the median and 90th percentile of one ``WholeBodyController.compute`` call per solver (one core:
run with ``taskset -c 0`` for a pinned figure), and then the real-time factor of ``validate`` on
the hand-made foot-step Plan (physics, controller and bookkeeping at 500 Hz).

``--robustness`` instead bisects the largest impulse (0.1 s on the base, forward and sideways) that
a standing robot (pushed at 1 s) and the prior's flat walk (seed 3, pushed in the middle of its
first single support) survive, and validates that walk with the simulated link masses x1.2, x0.8
and +-20 % per link (two seeds) against the controller's nominal model.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import qpsolvers

from natmo.envs import plans
from natmo.envs.validation import Push, validate
from natmo.envs.wbc import ContactLoad, WholeBodyController
from natmo.planner import plan_sequence
from natmo.robot import Robot
from natmo.world.terrain import load_terrain


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000, help="control steps per solver")
    ap.add_argument("--solvers", default="daqp,qpsolvers:daqp,osqp", help="comma-separated solver names")
    ap.add_argument("--robustness", action="store_true", help="pushes and link-mass errors instead")
    ap.add_argument("--robot", default="hrp2", help="shipped robot name or robot YAML path (default: hrp2)")
    args = ap.parse_args()
    if args.robustness:
        robustness(args.robot)
        return

    robot = Robot.load(args.robot)
    ladder = load_terrain("ladder", seed=0)
    step = plans.climb_rung_plan(robot, ladder).steps[2]
    stance = step.stance(robot)
    assert len(stance) == 4, stance
    q = step.path[0]
    z = np.zeros(robot.nv)
    rng = np.random.default_rng(0)
    contacts = [ContactLoad(c, 1.0, c.pose) for c in stance.contacts]
    print(f"four contacts {list(stance.names)}; qpsolvers has {sorted(qpsolvers.available_solvers)}")
    for solver in args.solvers.split(","):
        try:
            wbc = WholeBodyController(robot, solver=solver)
        except Exception as exc:  # an uninstalled solver: say so, go on
            print(f"  {solver:16s} unavailable: {exc}")
            continue
        times, fails = [], 0
        for _ in range(args.steps):
            v = rng.normal(scale=0.05, size=robot.nv)
            t0 = time.perf_counter()
            res = wbc.compute(q, v, q, z, z, contacts)
            times.append(time.perf_counter() - t0)
            fails += not res.ok
        t = np.array(times) * 1e3
        print(
            f"  {solver:16s} one control step: median {np.median(t):.3f} ms, p90 {np.percentile(t, 90):.3f} ms"
            f" ({args.steps} steps, {fails} without a solution)"
        )
    plan = plans.foot_step_plan(robot, load_terrain("flat"))
    rep = validate(plan, robot=robot, print_report=False)
    print(
        f"validate(foot-step Plan): {rep.simulated_time:.2f} s simulated in {rep.wall_time:.2f} s wall = "
        f"{rep.real_time_factor:.2f}x real time ({'success' if rep.success else 'FAILED'})"
    )


def robustness(robot_name: str = "hrp2") -> None:
    """Largest survived pushes (bisection, 7 runs each) and link-mass errors."""
    robot = Robot.load(robot_name)
    flat = load_terrain("flat")
    walk = plan_sequence(flat, robot=robot, sampler="primitive", seed=3)
    cases = {
        "standing": (plans.stand_plan(robot, flat, duration=3.0), 1.0),
        "flat walk, mid single support": (walk, walk.steps[0].duration + 0.5 * walk.steps[1].duration),
    }
    for name, (plan, t_push) in cases.items():
        for label, direction in (("forward", (1.0, 0.0, 0.0)), ("sideways", (0.0, 1.0, 0.0))):
            lo, hi = 0.0, 80.0
            for _ in range(7):
                mid = 0.5 * (lo + hi)
                push = Push(t_push, tuple(mid * np.array(direction)), 0.1)
                ok = validate(plan, robot=robot, push=push, print_report=False).success
                lo, hi = (mid, hi) if ok else (lo, mid)
            print(f"{name}: push {label} at t = {t_push:.2f} s: survives {lo:.1f} N s, falls at {hi:.1f} N s")
    for kw in (
        {"mass_scale": 1.2},
        {"mass_scale": 0.8},
        {"mass_noise": 0.2, "mass_seed": 0},
        {"mass_noise": 0.2, "mass_seed": 1},
    ):
        rep = validate(walk, robot=robot, print_report=False, **kw)
        what = "completes" if rep.success else f"FAILS ({rep.failures[0]})"
        print(
            f"flat walk with simulated link masses {kw}: {what}; "
            f"CoM error {rep.com_error:.3f} m, slip {rep.foot_slip:.4f} m"
        )


if __name__ == "__main__":
    main()
