"""``natmo rl train`` and ``natmo rl eval``: the stable-baselines3 baseline from the command line.

natmo rl train --env natmo/LadderReach-v0 --algo ppo --steps 300000 --seed 0 --n-envs 4
natmo rl eval out/rl/LadderReach-v0-ppo-s0/model.zip --episodes 20 --seed 1000
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from natmo.io import json_bytes
from natmo.metrics import RESULT_COLUMNS

__all__ = ["register"]


def _hyperparameters(text: str | None) -> dict | None:
    """``--hyperparameters``: a JSON object of overrides of the algorithm's defaults (None: none)."""
    from natmo.errors import ConfigError

    if text is None:
        return None
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"--hyperparameters: not JSON ({exc}): {text!r}") from None
    if not isinstance(value, dict):
        raise ConfigError(f"--hyperparameters: must be a JSON object, got {text!r}")
    return value


def _cmd_train(args: argparse.Namespace) -> int:
    from natmo import checks

    checks.positive_int("--steps", args.steps)
    checks.nonneg_int("--seed", args.seed)
    checks.positive_int("--n-envs", args.n_envs)
    checks.choice("--algo", args.algo, ("ppo", "sac"))
    checks.choice("--vec-env", args.vec_env, ("dummy", "subproc"))
    checks.positive_int("--eval-episodes", args.eval_episodes)
    for name, value in (("--eval-freq", args.eval_freq), ("--checkpoint-freq", args.checkpoint_freq)):
        if value is not None:
            checks.positive_int(name, value)
    for name, value in (("--out", args.out), ("--tensorboard", args.tensorboard)):
        if value is not None:
            checks.writable_dir(name, value)
    hyperparameters = _hyperparameters(args.hyperparameters)
    from natmo.rl.training import train

    res = train(
        args.env,
        algo=args.algo,
        steps=args.steps,
        seed=args.seed,
        out=args.out,
        n_envs=args.n_envs,
        vec_env=args.vec_env,
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes,
        checkpoint_freq=args.checkpoint_freq,
        tensorboard=args.tensorboard,
        hyperparameters=hyperparameters,
        progress=not args.no_progress,
    )
    print(f"trained {args.algo} on {args.env}: {res.timesteps} steps in {res.wall_time_s:.1f} s")
    if not math.isnan(res.last_eval_return):
        print(f"  last evaluation: mean return {res.last_eval_return:.2f}")
    print(f"  model    {res.model_path}\n  sidecar  {res.sidecar_path}")
    if res.curve_path is not None:
        print(f"  curve    {res.curve_path}")
    return 0


def _fmt(v) -> str:
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _cmd_eval(args: argparse.Namespace) -> int:
    from natmo import checks

    checks.positive_int("--episodes", args.episodes)
    checks.nonneg_int("--seed", args.seed)
    if not Path(args.model).exists():
        checks.existing_file("model", args.model)
    if args.out is not None:
        checks.writable_file("--out", args.out)
    from natmo.rl.evaluation import evaluate, load_model, write_eval

    lm = load_model(args.model, env_id=args.env)
    res = evaluate(lm, episodes=args.episodes, seed=args.seed, deterministic=not args.stochastic, progress=True)
    out = Path(args.out) if args.out else lm.path.with_name("eval.json")
    write_eval(out, res, model=lm)
    if args.json:
        print(json_bytes(res.summary, indent=2).decode())  # strict JSON: a NaN is null
        return 0
    s = res.summary
    print(f"{lm.env_id}: {args.episodes} episodes (seeds {args.seed}..{args.seed + args.episodes - 1}), {lm.budget}")
    print(
        f"  success rate {s['success']:.2f}, mean return {s['return']:.2f} (std {s['return_std']:.2f}), "
        f"mean length {s['episode_length']:.0f} steps, {s['falls']} falls"
    )
    for c in RESULT_COLUMNS:
        print(f"  {c:<20}{_fmt(s[c])}")
    print(f"  rows     {out}")
    return 0


def register(subparsers) -> None:
    """Add ``natmo rl train`` and ``natmo rl eval``."""
    p = subparsers.add_parser("rl", help="RL baseline (stable-baselines3): train and evaluate policies")
    sub = p.add_subparsers(dest="rl_command", required=True)

    t = sub.add_parser("train", help="train a policy; writes model.zip, model.json, learning_curve.png")
    t.add_argument("--env", required=True, help="environment id, e.g. natmo/FlatWalk-v0, natmo/LadderReach-v0")
    t.add_argument("--algo", default="ppo", help="ppo (default) or sac")
    t.add_argument("--steps", type=int, required=True, help="environment-step budget (> 0)")
    t.add_argument("--seed", type=int, default=0, help="seed of the policy and the environments (default 0)")
    t.add_argument("--out", default=None, help="output folder (default out/rl/<env>-<algo>-s<seed>)")
    t.add_argument("--n-envs", type=int, default=1, help="parallel environments (default 1)")
    t.add_argument("--vec-env", default="dummy", help="dummy (in process, default) or subproc")
    t.add_argument("--eval-freq", type=int, default=None, help="evaluate every N steps (default steps/10, >= 1000)")
    t.add_argument("--eval-episodes", type=int, default=3, help="episodes per evaluation (default 3)")
    t.add_argument("--checkpoint-freq", type=int, default=None, help="checkpoint every N steps (default steps/4)")
    t.add_argument("--tensorboard", default=None, metavar="DIR", help="write TensorBoard logs to DIR (off by default)")
    t.add_argument(
        "--hyperparameters",
        default=None,
        metavar="JSON",
        help="overrides of the algorithm's defaults, a JSON object, e.g. '{\"use_sde\": true}' (in the sidecar)",
    )
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.set_defaults(func=_cmd_train)

    e = sub.add_parser("eval", help="evaluate a model over seeded episodes: success, return, motion figures")
    e.add_argument("model", help="model.zip (with its model.json beside it) or the training folder")
    e.add_argument("--episodes", type=int, default=10, help="episodes (default 10); episode k uses seed + k")
    e.add_argument("--seed", type=int, default=1000, help="first episode seed (default 1000)")
    e.add_argument("--env", default=None, help="environment id (default: the model's; another is refused)")
    e.add_argument("--stochastic", action="store_true", help="sample actions instead of the policy's mean")
    e.add_argument("--out", default=None, help="rows file (default eval.json beside the model)")
    e.add_argument("--json", action="store_true", help="print the summary row as JSON")
    e.set_defaults(func=_cmd_eval)
