"""Speed of the environments and the validator: simulated seconds per wall-clock second.

Run: ``python benchmarks/bench_envs.py [--seconds 10] [--width 640 --height 480] [--no-render]``

For each environment (``natmo/LadderClimb-v0``, ``natmo/FlatWalk-v0``) it steps zero actions (the
robot stands; the physics, contacts, observation and reward are all computed as in training) for
``--seconds`` of simulated time, without rendering and then rendering an ``rgb_array`` frame every
environment step (50 frames per simulated second), and prints the real-time factor. Then it
validates the hand-made foot-step Plan (the whole-body QP controller of :mod:`natmo.envs.wbc` at
the 500 Hz physics rate) without video. Everything runs in this one process, on one core (MuJoCo
steps single-threaded). Target: >= 10x real time without rendering.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import natmo.envs  # noqa: E402, F401  (registers the environments)
from natmo.envs import plans
from natmo.envs.config import SimulatorConfig
from natmo.envs.render import rendering_available  # noqa: E402
from natmo.envs.validation import validate
from natmo.robot import Robot
from natmo.world.terrain import load_terrain


def bench_env(
    env_id: str, seconds: float, *, render: bool, width: int, height: int, robot: str = "hrp2"
) -> tuple[float, float]:
    """Simulated seconds per wall second and per CPU second of ``env_id`` standing with zero action."""
    sim = SimulatorConfig(width=width, height=height)
    kwargs = {"render_mode": "rgb_array", "simulator": sim} if render else {}
    env = gym.make(env_id, robot=robot, **kwargs)
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, np.float32)
    if render:
        env.render()  # create the GL context outside the timing
    n = int(round(seconds / env.unwrapped.dt))
    t, c = time.perf_counter(), time.process_time()
    for _ in range(n):
        _, _, term, trunc, _ = env.step(zero)
        if render:
            env.render()
        if term or trunc:
            env.reset()
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    env.close()
    return n * env.unwrapped.dt / wall, n * env.unwrapped.dt / cpu


def bench_validate(robot_name: str = "hrp2") -> tuple[float, float, float]:
    """(simulated s, simulated s per wall s, per CPU s) of validating the foot-step Plan."""
    robot = Robot.load(robot_name)
    plan = plans.foot_step_plan(robot, load_terrain("flat"))
    t, c = time.perf_counter(), time.process_time()
    rep = validate(plan, robot=robot, print_report=False)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    return rep.simulated_time, rep.simulated_time / wall, rep.simulated_time / cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per measurement")
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--no-render", action="store_true", help="skip the rendering measurements")
    parser.add_argument("--robot", default="hrp2", help="shipped robot name or robot YAML path (default: hrp2)")
    args = parser.parse_args()
    ok, backend = (False, "skipped") if args.no_render else rendering_available()
    print(f"natmo environments, {args.seconds:g} s simulated each (physics 500 Hz, policy 50 Hz)")
    print("real-time factors: simulated s per wall s (per CPU s of this process)")
    size = f"{args.width}x{args.height}"
    print(f"{'environment':24s} {'no render':>18s}   {'rgb_array ' + size + ' every step':>34s}")
    for env_id in ("natmo/LadderClimb-v0", "natmo/FlatWalk-v0"):
        wall, cpu = bench_env(
            env_id, args.seconds, render=False, width=args.width, height=args.height, robot=args.robot
        )
        if ok:
            rw, rc = bench_env(
                env_id, min(args.seconds, 2.0), render=True, width=args.width, height=args.height, robot=args.robot
            )
            r = f"{rw:6.2f}x ({rc:5.2f}x CPU, {backend})"
        else:
            r = f"n/a ({backend[:40]})"
        print(f"{env_id:24s} {wall:6.1f}x ({cpu:5.1f}x CPU)   {r:>34s}")
    sim, wall, cpu = bench_validate(args.robot)
    print(f"validate(foot-step plan, {sim:.1f} s simulated, whole-body QP every 2 ms): {wall:.1f}x ({cpu:.1f}x CPU)")


if __name__ == "__main__":
    main()
