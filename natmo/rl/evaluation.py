"""Evaluate a trained policy over seeded episodes: ``natmo rl eval MODEL``.

Loading checks the model against its sidecar (``model.json`` beside ``model.zip``, written by
:func:`natmo.rl.training.train`) before stable-baselines3 reads the zip: the sidecar's format and
version, the zip's SHA-256, the environment id (against ``env_id`` when given), the robot model's
hash, and the observation and action shapes of the environment built now. Each mismatch is refused
with a message naming the file and both values.

Episode ``k`` is reset with ``seed + k`` (the ladder's rungs are drawn from it), so the same model,
seed and episode count give the same rows. Each episode gives a :class:`natmo.metrics.ResultRow`,
written in the columns :data:`natmo.metrics.RL_EPISODE_COLUMNS`: those of
:data:`~natmo.metrics.RESULT_COLUMNS`, every measure of :mod:`natmo.world.measures` under its name
and as ``<measure>_executed`` (a policy's motion is its executed one), and ``seed``, ``env``,
``return``, ``episode_length``, ``fall_reason``, ``rollout_s``; the summary row (a dict,
:func:`natmo.metrics.result_row`) averages them (``success`` is then the success rate).
For the RL rows, ``time_s`` is the *training* wall time and ``samples`` the training environment
steps: the offline budget that bought the policy, stated again in ``budget``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from natmo.errors import ConfigError, LibraryError
from natmo.io import read_versioned_json, write_versioned_json
from natmo.metrics import RESULT_COLUMNS, RL_EPISODE_COLUMNS, ResultRow, result_row
from natmo.rl.metrics import EpisodeRecorder
from natmo.rl.sb3 import ALGORITHMS, require_sb3
from natmo.rl.training import MODEL_FORMAT, MODEL_VERSION, check_env_id, sha256_file
from natmo.world.measures import MEASURES, executed

__all__ = [
    "LoadedModel",
    "EvalResult",
    "load_model",
    "evaluate",
    "write_eval",
    "read_eval",
    "EVAL_FORMAT",
    "EVAL_VERSION",
]

EVAL_FORMAT = "natmo-rl-eval"
EVAL_VERSION = 1

#: The measure columns of an episode row, averaged by the summary: the result columns' and every
#: measure of :mod:`natmo.world.measures`, planned names and ``_executed`` alike (the same values).
_MEASURE_COLUMNS = tuple(dict.fromkeys(RESULT_COLUMNS[4:-1] + MEASURES + tuple(executed(m) for m in MEASURES)))


@dataclass
class LoadedModel:
    """A policy and what its sidecar says about it.

    Attributes:
        model: The stable-baselines3 model.
        sidecar: The sidecar's contents.
        path: The model zip.
        env_id: The environment it was trained on.
    """

    model: Any
    sidecar: dict
    path: Path
    env_id: str

    @property
    def method(self) -> str:
        """Result-row method name, e.g. ``"rl-ppo"``."""
        return f"rl-{self.sidecar['algo']}"

    @property
    def budget(self) -> str:
        """The training budget as text: algorithm, steps, wall time, environments."""
        s = self.sidecar
        return f"{s['algo']} {s['timesteps']} steps, {s['wall_time_s']:.0f} s, {s['n_envs']} envs, seed {s['seed']}"


@dataclass(frozen=True)
class EvalResult:
    """Rows of an evaluation: one per episode, and their summary (an aggregate: ``success`` a rate)."""

    episodes: list[ResultRow]
    summary: dict


def _resolve(path: str | Path) -> tuple[Path, Path]:
    p = Path(path)
    if p.is_dir():
        p = p / "model.zip"
    if p.suffix == ".json":
        p = p.with_suffix(".zip")
    if p.suffix != ".zip":
        p = p.with_name(p.name + ".zip") if not p.exists() else p
    if not p.is_file():
        raise LibraryError(f"{path}: model file not found")
    side = p.with_suffix(".json")
    if not side.is_file():
        raise LibraryError(f"{p}: no sidecar {side.name} beside it; not a model written by natmo rl train")
    return p, side


def _check_spaces(env: gymnasium.Env, sidecar: dict, *, path: Path, env_id: str) -> None:
    for what, space, key in (
        ("observation", env.observation_space, "observation_shape"),
        ("action", env.action_space, "action_shape"),
    ):
        want = tuple(sidecar.get(key) or ())
        got = tuple(int(x) for x in space.shape)
        if want != got:
            raise LibraryError(
                f"{path}: trained on {what} shape {want}, but {env_id} now has {what} shape {got}; retrain it"
            )


def load_model(path: str | Path, *, env_id: str | None = None) -> LoadedModel:
    """Load a model after checking it against its sidecar and the environment it is for.

    Args:
        path: ``model.zip``, its sidecar ``model.json``, or the training folder.
        env_id: The environment the model will run in (default: the sidecar's); another than the
            one it was trained on is refused.

    Raises:
        LibraryError: No model or sidecar, a corrupt or foreign sidecar, a zip that is not the one
            the sidecar describes, a robot model or observation/action shape that changed.
        ConfigError: ``env_id`` differs from the sidecar's, or is unknown; stable-baselines3 missing.
    """
    zip_path, side = _resolve(path)
    doc = read_versioned_json(side, fmt=MODEL_FORMAT, version=MODEL_VERSION)
    for key in ("env_id", "algo", "observation_shape", "action_shape", "model_sha256"):
        if key not in doc:
            raise LibraryError(f"{side}: sidecar lacks {key!r}; corrupt")
    if env_id is not None and env_id != doc["env_id"]:
        raise ConfigError(f"{zip_path}: a model for {doc['env_id']}, not for {env_id}")
    env_id = check_env_id(doc["env_id"])
    if doc["algo"] not in ALGORITHMS:
        raise LibraryError(f"{side}: unknown algorithm {doc['algo']!r}")
    if sha256_file(zip_path) != doc["model_sha256"]:
        raise LibraryError(f"{zip_path}: not the model its sidecar {side.name} describes (SHA-256 differs)")
    env = gymnasium.make(env_id)
    try:
        robot_hash = env.unwrapped.robot.model_hash
        if doc.get("robot_hash") != robot_hash:
            raise LibraryError(
                f"{zip_path}: trained for robot model {doc.get('robot_hash')!r}, the environment's is {robot_hash}; "
                "it is stale: retrain it"
            )
        _check_spaces(env, doc, path=zip_path, env_id=env_id)
    finally:
        env.close()
    require_sb3()
    from stable_baselines3 import PPO, SAC

    cls = {"ppo": PPO, "sac": SAC}[doc["algo"]]
    try:
        model = cls.load(str(zip_path), device="cpu")
    except Exception as exc:  # a zip sb3 cannot read
        raise LibraryError(f"{zip_path}: stable-baselines3 could not load it ({type(exc).__name__}: {exc})") from None
    if tuple(model.observation_space.shape) != tuple(doc["observation_shape"]):
        raise LibraryError(
            f"{zip_path}: the zip's observation shape {model.observation_space.shape} differs from its sidecar's"
        )
    return LoadedModel(model, doc, zip_path, env_id)


def _mean(values: list[float]) -> float:
    vals = [v for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    return float(np.mean(vals)) if vals else math.nan


def evaluate(
    model: str | Path | LoadedModel,
    *,
    episodes: int = 10,
    seed: int = 0,
    env_id: str | None = None,
    deterministic: bool = True,
    progress: bool = False,
) -> EvalResult:
    """Run ``episodes`` seeded episodes of a policy and score them.

    Args:
        model: A model path (see :func:`load_model`) or a :class:`LoadedModel`.
        episodes: Number of episodes (> 0); episode ``k`` resets with ``seed + k``.
        seed: First episode seed (>= 0).
        env_id: The environment (default: the one it was trained on; another is refused).
        deterministic: Use the policy's mean action (else sample it, seeded).
        progress: Show a progress bar.

    Returns:
        Per-episode rows and their summary, each with every :data:`RESULT_COLUMNS` key.

    Raises:
        ConfigError: ``episodes < 1`` or ``seed < 0``, and what :func:`load_model` raises.
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ConfigError(f"episodes must be an integer >= 1, got {episodes!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed must be an integer >= 0, got {seed!r}")
    lm = model if isinstance(model, LoadedModel) else load_model(model, env_id=env_id)
    if env_id is not None and env_id != lm.env_id:
        raise ConfigError(f"{lm.path}: a model for {lm.env_id}, not for {env_id}")
    from tqdm import tqdm

    side = lm.sidecar
    env = gymnasium.make(lm.env_id)
    rec = EpisodeRecorder(env.unwrapped)
    try:
        rows = [
            _episode_row(lm, env, rec, seed=seed + k, deterministic=deterministic)
            for k in tqdm(range(episodes), desc="eval", disable=not progress)
        ]
    finally:
        env.close()
    summary = result_row(
        method=lm.method,
        success=_mean([float(r.success) for r in rows]),
        time_s=float(side["wall_time_s"]),
        samples=int(side["timesteps"]),
        budget=lm.budget,
        **{c: _mean([r.value(c) for r in rows]) for c in _MEASURE_COLUMNS},
        env=lm.env_id,
        episodes=episodes,
        first_seed=seed,
        deterministic=deterministic,
        **{"return": _mean([r.episode_return for r in rows])},
        return_std=float(np.std([r.episode_return for r in rows])),
        episode_length=_mean([float(r.episode_length) for r in rows]),
        falls=sum(1 for r in rows if r.fall_reason),
    )
    return EvalResult(rows, summary)


def _episode_row(lm: LoadedModel, env, rec: EpisodeRecorder, *, seed: int, deterministic: bool) -> ResultRow:
    """Roll out one episode (reset with ``seed``, the policy seeded with it too) and score it."""
    side = lm.sidecar
    lm.model.set_random_seed(seed)
    obs, _ = env.reset(seed=seed)
    rec.reset()
    total, n, info, t0 = 0.0, 0, {}, time.perf_counter()
    done = False
    while not done:
        action, _ = lm.model.predict(obs, deterministic=deterministic)
        obs, reward, terminated, truncated, info = env.step(action)
        rec.step()
        total += float(reward)
        n += 1
        done = terminated or truncated
    return ResultRow(
        method=lm.method,
        success=bool(info.get("success", False)),
        time_s=float(side["wall_time_s"]),
        samples=int(side["timesteps"]),
        budget=lm.budget,
        **rec.metrics(),
        seed=seed,
        env=lm.env_id,
        episode_return=total,
        episode_length=n,
        fall_reason=str(info.get("fall_reason", "")),
        rollout_s=time.perf_counter() - t0,
    )


def write_eval(path: str | Path, result: EvalResult, *, model: LoadedModel) -> Path:
    """Write an evaluation as a versioned JSON file (format ``natmo-rl-eval``), atomically."""
    return write_versioned_json(
        path,
        fmt=EVAL_FORMAT,
        version=EVAL_VERSION,
        robot_hash=model.sidecar.get("robot_hash"),
        body={
            "model": str(model.path),
            "model_sha256": model.sidecar["model_sha256"],
            "columns": list(RESULT_COLUMNS),
            "summary": result.summary,
            "episodes": [r.to_dict(RL_EPISODE_COLUMNS) for r in result.episodes],
        },
    )


def read_eval(path: str | Path) -> EvalResult:
    """Read the rows ``natmo rl eval`` wrote (``eval.json``), e.g. for the benchmark's summary table.

    Raises:
        LibraryError: Missing, corrupt, another format or version, a summary without the result
            columns, an episode row with a missing or unknown column or a value of the wrong kind.
    """
    doc = read_versioned_json(path, fmt=EVAL_FORMAT, version=EVAL_VERSION)
    rows, summary = doc.get("episodes"), doc.get("summary")
    if not isinstance(rows, list) or not isinstance(summary, dict):
        raise LibraryError(f"{path}: no 'episodes' list or 'summary' row; corrupt")
    missing = [c for c in RESULT_COLUMNS if c not in summary]
    if missing:
        raise LibraryError(f"{path}: summary lacks column(s) {missing}")
    episodes = [
        ResultRow.from_dict(r, columns=RL_EPISODE_COLUMNS, where=f"{path}: episodes[{i}]") for i, r in enumerate(rows)
    ]
    return EvalResult(episodes, summary)
