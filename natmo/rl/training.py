"""Train a stable-baselines3 policy on a natmo environment: ``natmo rl train``.

One run writes, in its output folder (default ``out/rl/<env>-<algo>-s<seed>/``):

* ``model.zip``: the final policy (stable-baselines3's format), written atomically;
* ``model.json``: its sidecar, a versioned natmo file (format ``natmo-rl-model``) with the env id,
  observation and action shapes, the robot model hash, the algorithm and its hyperparameters, the
  step budget and the steps done, the seed, the number of environments, the training wall time and
  the SHA-256 of ``model.zip`` (so that a zip swapped under a sidecar is refused);
* ``learning_curve.png``: training episode returns (per episode and a running mean) and the
  periodic evaluation's mean return with its spread, against environment steps;
* ``checkpoints/`` (CheckpointCallback), ``best/best_model.zip`` (EvalCallback's best policy, with its
  own sidecar ``best_model.json``: the same run and budget, plus ``best_at_timesteps``) and
  ``eval/evaluations.npz`` (EvalCallback),
  ``monitor/`` (per-environment episode logs).

No TensorBoard unless asked (``tensorboard=DIR``). Torch runs on the CPU with one thread (these
machines have two cores shared by several users; the environment steps, not the network, dominate).
"""

from __future__ import annotations

import csv
import hashlib
import inspect
import io
import math
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from natmo.errors import ConfigError
from natmo.io import AtomicWrite, atomic_write_bytes, write_versioned_json
from natmo.rl.envs import register_rl_envs
from natmo.rl.sb3 import ALGORITHMS, require_sb3

__all__ = [
    "train",
    "TrainResult",
    "sha256_file",
    "plot_learning_curve",
    "MODEL_FORMAT",
    "MODEL_VERSION",
    "default_hyperparameters",
    "check_env_id",
]

MODEL_FORMAT = "natmo-rl-model"
MODEL_VERSION = 1
VEC_ENVS = ("dummy", "subproc")


@dataclass(frozen=True)
class TrainResult:
    """What :func:`train` wrote and measured.

    Attributes:
        out: The output folder.
        model_path: ``model.zip``.
        sidecar_path: ``model.json``.
        curve_path: ``learning_curve.png`` (None if there was no episode to plot).
        timesteps: Environment steps done (>= the budget: whole rollouts).
        wall_time_s: Training wall time [s] (``learn`` only, not the setup).
        last_eval_return: Mean return of the last periodic evaluation (NaN if none ran).
    """

    out: Path
    model_path: Path
    sidecar_path: Path
    curve_path: Path | None
    timesteps: int
    wall_time_s: float
    last_eval_return: float


def check_env_id(env_id: Any) -> str:
    """Return ``env_id`` if Gymnasium knows it, else raise ConfigError listing natmo's ids."""
    register_rl_envs()  # natmo/LadderReach-v0 and natmo/RungClimbRSI-v0 (registered on importing natmo.rl too)
    if not isinstance(env_id, str) or env_id not in gymnasium.registry:
        known = sorted(k for k in gymnasium.registry if k.startswith("natmo/"))
        raise ConfigError(f"env: unknown environment id {env_id!r}; natmo's are {known}")
    return env_id


def _check_int(value: Any, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ConfigError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def default_hyperparameters(algo: str, *, steps: int, n_envs: int) -> dict[str, Any]:
    """The hyperparameters :func:`train` uses unless overridden (recorded in the sidecar)."""
    if algo == "ppo":
        n_steps = 512
        return {
            "n_steps": n_steps,
            "batch_size": 128,
            "n_epochs": 5,
            "learning_rate": 3e-4,
            "gamma": 0.99,
            "gae_lambda": 0.95,
            "clip_range": 0.2,
            "ent_coef": 0.0,
            # std 0.37 of the normalized command: wide enough to explore, narrow enough to stand
            "policy_kwargs": {"net_arch": [128, 128], "log_std_init": -1.0},
        }
    return {
        "learning_rate": 3e-4,
        "buffer_size": int(min(max(steps, 1000), 300_000)),
        "learning_starts": int(min(1000, max(steps // 10, 100))),
        "batch_size": 256,
        "gamma": 0.99,
        "tau": 0.005,
        "train_freq": 1,
        "gradient_steps": 1,
        "policy_kwargs": {"net_arch": [256, 256]},
    }


class _SuccessInfo(gymnasium.Wrapper):
    """Copy natmo's ``info["success"]`` to ``info["is_success"]`` (stable-baselines3's success key)."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["is_success"] = bool(info.get("success", False))
        return obs, reward, terminated, truncated, info


def _progress_callback(total: int, enabled: bool):
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm import tqdm

    class _Progress(BaseCallback):
        def _on_training_start(self) -> None:
            self.bar = tqdm(total=total, desc="train", unit="step", disable=not enabled, dynamic_ncols=True)

        def _on_step(self) -> bool:
            self.bar.n = min(self.num_timesteps, total)
            if self.n_calls % 50 == 0:
                buf = self.model.ep_info_buffer
                if buf:
                    self.bar.set_postfix(ep_return=f"{np.mean([e['r'] for e in buf]):.1f}", refresh=False)
                self.bar.refresh()
            return True

        def _on_training_end(self) -> None:
            self.bar.n = min(self.num_timesteps, total)
            self.bar.close()

    return _Progress()


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _save_model_atomic(model, path: Path) -> None:
    """stable-baselines3's save through :class:`~natmo.io.AtomicWrite` (whole or not at all, 0o666 less the umask)."""
    with AtomicWrite(path) as tmp:
        model.save(tmp)


def _write_sidecar(model_path: Path, body: dict[str, Any], *, robot_hash: str) -> Path:
    body = {**body, "model_file": model_path.name, "model_sha256": sha256_file(model_path)}
    return write_versioned_json(
        model_path.with_suffix(".json"), fmt=MODEL_FORMAT, version=MODEL_VERSION, robot_hash=robot_hash, body=body
    )


def _monitor_episodes(folder: Path) -> tuple[np.ndarray, np.ndarray]:
    """(cumulative steps at each episode's end, episode return), all environments merged by wall time."""
    rows = []
    for f in sorted(folder.glob("*.monitor.csv")):
        with open(f, newline="") as fh:
            lines = [ln for ln in fh if not ln.startswith("#")]
        for rec in csv.DictReader(lines):
            try:
                rows.append((float(rec["t"]), float(rec["r"]), int(rec["l"])))
            except (KeyError, ValueError):
                continue
    rows.sort()
    if not rows:
        return np.zeros(0), np.zeros(0)
    t, r, length = zip(*rows, strict=True)
    return np.cumsum(length), np.array(r)


def plot_learning_curve(out: Path, *, title: str) -> Path | None:
    """Write ``learning_curve.png`` from a training folder's monitor logs and evaluations.

    Returns:
        The PNG's path, or None when no episode finished (nothing to plot).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps, returns = _monitor_episodes(out / "monitor")
    ev_file = out / "eval" / "evaluations.npz"
    ev = np.load(ev_file) if ev_file.is_file() else None
    if len(steps) == 0 and ev is None:
        return None
    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    if len(steps):
        ax.plot(steps, returns, ".", ms=2, alpha=0.3, color="tab:blue", label="training episodes")
        k = max(1, min(50, len(returns) // 10))
        run = np.convolve(returns, np.ones(k) / k, mode="valid")
        ax.plot(steps[k - 1 :], run, color="tab:blue", label=f"running mean ({k} episodes)")
    if ev is not None and len(ev["timesteps"]):
        mean, std = ev["results"].mean(axis=1), ev["results"].std(axis=1)
        ax.errorbar(ev["timesteps"], mean, yerr=std, color="tab:red", marker="o", ms=3, capsize=2, label="evaluation")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return atomic_write_bytes(out / "learning_curve.png", buf.getvalue())


def train(
    env_id: str,
    *,
    algo: str = "ppo",
    steps: int,
    seed: int = 0,
    out: str | Path | None = None,
    n_envs: int = 1,
    vec_env: str = "dummy",
    eval_freq: int | None = None,
    eval_episodes: int = 3,
    checkpoint_freq: int | None = None,
    tensorboard: str | Path | None = None,
    hyperparameters: dict[str, Any] | None = None,
    progress: bool = True,
) -> TrainResult:
    """Train ``algo`` on ``env_id`` for ``steps`` environment steps and save the model with its sidecar.

    Args:
        env_id: A registered Gymnasium id (``natmo/FlatWalk-v0``, ``natmo/LadderClimb-v0``,
            ``natmo/LadderReach-v0``...).
        algo: ``"ppo"`` or ``"sac"``.
        steps: Environment-step budget (> 0); PPO finishes its last rollout.
        seed: Seeds the policy, and environment ``i`` with ``seed + i`` (evaluation: ``seed + 10000``).
        out: Output folder (default ``out/rl/<env>-<algo>-s<seed>``).
        n_envs: Parallel environments (vectorized).
        vec_env: ``"dummy"`` (in this process, sequential) or ``"subproc"`` (one process each, forkserver).
        eval_freq: Evaluate every this many environment steps (default ``steps // 10``, at least 1000).
        eval_episodes: Episodes per evaluation.
        checkpoint_freq: Checkpoint every this many environment steps (default ``steps // 4``).
        tensorboard: Folder for TensorBoard logs (None: none).
        hyperparameters: Overrides of :func:`default_hyperparameters`.
        progress: Show a progress bar.

    Raises:
        ConfigError: An unknown algorithm or environment id, a non-positive step count, bad
            ``n_envs``/``vec_env``/frequencies, or stable-baselines3 missing -- before anything is built.
    """
    steps, seed, n_envs, eval_episodes, eval_freq, checkpoint_freq = _check_train_args(
        env_id, algo, steps, seed, n_envs, eval_episodes, vec_env, eval_freq, checkpoint_freq
    )
    sb3 = require_sb3()
    import torch
    from stable_baselines3 import PPO, SAC

    cls = {"ppo": PPO, "sac": SAC}[algo]
    hp = _hyperparameters(cls, algo, steps=steps, n_envs=n_envs, overrides=hyperparameters)
    out = Path(out) if out is not None else Path("out") / "rl" / f"{env_id.split('/')[-1]}-{algo}-s{seed}"
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)
    cb = dict(algo=algo, progress=progress, eval_freq=eval_freq, eval_episodes=eval_episodes)
    model, run = _learn(
        cls, hp, out, env_id=env_id, n_envs=n_envs, seed=seed, vec_env=vec_env, steps=steps,
        tensorboard=tensorboard, callbacks=cb | {"checkpoint_freq": checkpoint_freq},
    )  # fmt: skip
    wall, last_eval = run["wall_time_s"], run["last_eval"]
    body = {
        "env_id": env_id,
        "observation_shape": list(run["observation_shape"]),
        "action_shape": list(run["action_shape"]),
        "algo": algo,
        "steps": steps,
        "timesteps": int(model.num_timesteps),
        "seed": seed,
        "n_envs": n_envs,
        "vec_env": vec_env,
        "wall_time_s": wall,
        "hyperparameters": hp,
        "last_eval_return": None if math.isnan(last_eval) else last_eval,
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "versions": {
            n: m.__version__ for n, m in (("stable_baselines3", sb3), ("torch", torch), ("gymnasium", gymnasium))
        },
    }
    model_path, sidecar = _save_model_and_sidecars(model, out, body, robot_hash=run["robot_hash"])
    curve = plot_learning_curve(
        out, title=f"{algo.upper()} on {env_id}, seed {seed}: {int(model.num_timesteps)} steps, {wall:.0f} s"
    )
    return TrainResult(out, model_path, sidecar, curve, int(model.num_timesteps), wall, last_eval)


def _check_train_args(env_id, algo, steps, seed, n_envs, eval_episodes, vec_env, eval_freq, checkpoint_freq):
    """train's arguments checked, before anything is built; (steps, seed, n_envs, eval_episodes,
    eval_freq, checkpoint_freq) with the frequencies' defaults filled in."""
    if algo not in ALGORITHMS:
        raise ConfigError(f"algo: unknown algorithm {algo!r}; choose one of {list(ALGORITHMS)}")
    check_env_id(env_id)
    steps = _check_int(steps, "steps", 1)
    seed = _check_int(seed, "seed", 0)
    n_envs = _check_int(n_envs, "n_envs", 1)
    eval_episodes = _check_int(eval_episodes, "eval_episodes", 1)
    if vec_env not in VEC_ENVS:
        raise ConfigError(f"vec_env: unknown vectorization {vec_env!r}; choose one of {list(VEC_ENVS)}")
    eval_freq = _check_int(eval_freq, "eval_freq", 1) if eval_freq is not None else max(steps // 10, 1000)
    checkpoint_freq = (
        _check_int(checkpoint_freq, "checkpoint_freq", 1) if checkpoint_freq is not None else max(steps // 4, 1)
    )
    return steps, seed, n_envs, eval_episodes, eval_freq, checkpoint_freq


def _hyperparameters(cls, algo: str, *, steps: int, n_envs: int, overrides) -> dict[str, Any]:
    """:func:`default_hyperparameters` with ``overrides`` (each a parameter of the algorithm ``cls``)."""
    hp = default_hyperparameters(algo, steps=steps, n_envs=n_envs)
    if overrides:
        unknown = sorted(set(overrides) - set(hp) - {"policy_kwargs"})
        accepted = set(inspect.signature(cls.__init__).parameters)
        bad = [k for k in unknown if k not in accepted]
        if bad:
            raise ConfigError(f"hyperparameters: unknown for {algo}: {bad}")
        hp.update(overrides)
    return hp


def _make_envs(env_id: str, *, n_envs: int, seed: int, vec_env: str, out: Path):
    """The training environments (seeds ``seed + i``, Monitor logs in ``out/monitor``) and the
    evaluation environment (seed ``seed + 10000``)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    vec_cls = SubprocVecEnv if vec_env == "subproc" else DummyVecEnv
    vec_kwargs = {"start_method": "forkserver"} if vec_env == "subproc" else None
    venv = make_vec_env(
        env_id,
        n_envs=n_envs,
        seed=seed,
        monitor_dir=str(out / "monitor"),
        wrapper_class=_SuccessInfo,
        vec_env_cls=vec_cls,
        vec_env_kwargs=vec_kwargs,
    )
    eval_env = make_vec_env(env_id, n_envs=1, seed=seed + 10_000, wrapper_class=_SuccessInfo)
    return venv, eval_env


def _learn(cls, hp: dict[str, Any], out: Path, *, env_id, n_envs, seed, vec_env, steps, tensorboard, callbacks):
    """Build the environments and the model, learn for ``steps`` steps, close the environments;
    (model, facts of the run: observation and action shapes, wall time, last evaluation, robot hash)."""
    venv, eval_env = _make_envs(env_id, n_envs=n_envs, seed=seed, vec_env=vec_env, out=out)
    try:
        model = cls(
            "MlpPolicy",
            venv,
            seed=seed,
            verbose=0,
            device="cpu",
            tensorboard_log=str(tensorboard) if tensorboard is not None else None,
            **hp,
        )
        cbs = _callbacks(eval_env, out, n_envs=n_envs, steps=steps, **callbacks)
        t0 = time.perf_counter()
        model.learn(total_timesteps=steps, callback=cbs)
        run = {
            "wall_time_s": time.perf_counter() - t0,
            "observation_shape": tuple(int(x) for x in venv.observation_space.shape),
            "action_shape": tuple(int(x) for x in venv.action_space.shape),
            "robot_hash": venv.env_method("get_wrapper_attr", "robot", indices=0)[0].model_hash,
            "last_eval": float(cbs[1].last_mean_reward) if cbs[1].evaluations_timesteps else math.nan,
        }
    finally:
        venv.close()
        eval_env.close()
    return model, run


def _callbacks(eval_env, out: Path, *, algo, n_envs, steps, progress, eval_freq, eval_episodes, checkpoint_freq):
    """[checkpoints in ``out/checkpoints``, evaluations (``out/eval``, best policy in ``out/best``), progress]."""
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback

    return [
        CheckpointCallback(
            save_freq=max(checkpoint_freq // n_envs, 1), save_path=str(out / "checkpoints"), name_prefix=algo
        ),
        EvalCallback(
            eval_env,
            n_eval_episodes=eval_episodes,
            eval_freq=max(eval_freq // n_envs, 1),
            log_path=str(out / "eval"),
            best_model_save_path=str(out / "best"),
            deterministic=True,
            verbose=0,
        ),
        _progress_callback(steps, progress),
    ]


def _save_model_and_sidecars(model, out: Path, body: dict[str, Any], *, robot_hash: str) -> tuple[Path, Path]:
    """``out/model.zip`` and its sidecar; the sidecar of EvalCallback's best policy where there is one."""
    model_path = out / "model.zip"
    _save_model_atomic(model, model_path)
    sidecar = _write_sidecar(model_path, body, robot_hash=robot_hash)
    best = out / "best" / "best_model.zip"
    if best.is_file():  # EvalCallback's best policy: the same run's budget, chosen at an evaluation
        ev = np.load(out / "eval" / "evaluations.npz")
        k = int(np.argmax(ev["results"].mean(axis=1)))
        extra = {"best_at_timesteps": int(ev["timesteps"][k]), "best_eval_return": float(ev["results"][k].mean())}
        _write_sidecar(best, {**body, **extra}, robot_hash=robot_hash)
    return model_path, sidecar
