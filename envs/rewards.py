"""Reward terms of the humanoid environments: the task reward (ratchet progress) and the imitation reward.

**Task reward** (``reward="task"``, the default), after the *ratchet progress* reward of APEX (Wang
et al. 2026, humanoid high-platform climbing): the environment keeps the best task progress
reached so far in the episode (ladder: base height; flat ground: minus the distance to the goal)
and pays only for raising it, ``progress_weight * (best_t - best_{t-1}) / dt``; a step that does
not raise it by at least ``min_progress_rate * dt`` costs ``stall_penalty``. Swaying back and forth
earns nothing (the best-so-far only ratchets up), standing still costs ``stall_penalty`` per step,
and a fall costs ``fall_penalty`` once (so that ending an episode by falling does not beat
standing). Reaching the goal pays ``success_reward`` and ends the episode. Vogel et al. 2024
(quadruped ladder climbing by RL) likewise reward climbing progress and a terminal success, with
no alive bonus that standing could collect; natmo's ``alive_reward`` stays available and defaults
to 0. ``progress_reward="delta"`` gives the earlier form (``progress_weight * d(progress)/dt``,
every step) without the ratchet; ``progress_reward=ProgressReward(...)`` sets the stall rule too
(:class:`ProgressReward`: ``stall_penalty``, ``min_progress_rate``).

**Imitation reward** (``reward="imitation"``), DeepMimic-style (Peng et al. 2018) against a Plan's
reference at the episode's phase (:mod:`natmo.envs.reference`): each term is
``weight * exp(-scale * error)`` and so is largest (its weight) when the robot is exactly on the
Plan: joint path (squared joint-angle error [rad^2]), joint velocity ([rad^2/s^2]), base
(position [m^2] plus orientation [rad^2] errors) and contacts (squared position errors of the
frames of the contacts the Plan holds then [m^2], and the fraction of the Plan's held hands that
are grasping). The torque, angular momentum, fall and success terms of the task reward are added
as they are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from natmo.errors import ConfigError

__all__ = [
    "Ratchet",
    "ProgressReward",
    "ImitationWeights",
    "imitation_terms",
    "StepOutcome",
    "RewardScore",
    "PROGRESS_REWARDS",
    "REWARDS",
    "IMITATION_TERMS",
    "check_reward_arguments",
]

PROGRESS_REWARDS = ("ratchet", "delta")
REWARDS = ("task", "imitation")
IMITATION_TERMS = (
    "reward_imitation_joints",
    "reward_imitation_velocity",
    "reward_imitation_base",
    "reward_imitation_contacts",
)


class StepOutcome(NamedTuple):
    """One scored environment step: the reward terms, the fall reason (or None), success, the state
    (None after a diverged simulation)."""

    terms: dict[str, float]
    fall: str | None
    success: bool
    q: np.ndarray | None
    v: np.ndarray | None


def _check_nonnegative(name: str, value) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
        raise ConfigError(f"{name} must be a finite number >= 0, got {value!r}")


@dataclass(frozen=True)
class ProgressReward:
    """How the task reward pays for progress (a humanoid environment's ``progress_reward``; a kind's
    name stands for its defaults: ``progress_reward="delta"`` is ``ProgressReward("delta")``).

    Attributes:
        kind: ``"ratchet"`` (the best-so-far progress, APEX) or ``"delta"`` (every change; no stall rule).
        stall_penalty: Cost of a ratchet step that does not raise the best-so-far progress by
            ``min_progress_rate * dt``.
        min_progress_rate: The least rate of the best-so-far progress [m/s] that is not a stall.
    """

    kind: str = "ratchet"
    stall_penalty: float = 0.05
    min_progress_rate: float = 0.01

    def __post_init__(self) -> None:
        if self.kind not in PROGRESS_REWARDS:
            raise ConfigError(f"progress_reward must be one of {list(PROGRESS_REWARDS)}, got {self.kind!r}")
        for name in ("stall_penalty", "min_progress_rate"):
            _check_nonnegative(name, getattr(self, name))

    @classmethod
    def of(cls, value: str | ProgressReward) -> ProgressReward:
        """``value`` itself, or the named kind's :class:`ProgressReward` (ConfigError for anything else)."""
        if isinstance(value, ProgressReward):
            return value
        if isinstance(value, str):
            return cls(value)
        raise ConfigError(f"progress_reward must be one of {list(PROGRESS_REWARDS)} or a ProgressReward, got {value!r}")


def check_reward_arguments(a: dict) -> None:
    """Refuse bad reward arguments of a humanoid environment's constructor (ConfigError)."""
    for name in ("fall_penalty", "success_hold"):
        _check_nonnegative(name, a[name])
    ProgressReward.of(a["progress_reward"])
    if a["reward"] not in REWARDS:
        raise ConfigError(f"reward must be one of {list(REWARDS)}, got {a['reward']!r}")
    if a["imitation_weights"] is not None and not isinstance(a["imitation_weights"], ImitationWeights):
        raise ConfigError(f"imitation_weights must be an ImitationWeights, got {type(a['imitation_weights']).__name__}")


@dataclass
class Ratchet:
    """The best-so-far progress of an episode (APEX's ratchet).

    Attributes:
        best: The best progress reached so far.
        last: The latest progress value.
    """

    best: float
    last: float

    @classmethod
    def start(cls, progress: float) -> Ratchet:
        return cls(float(progress), float(progress))

    def update(self, progress: float) -> tuple[float, float]:
        """Record a new progress value; returns (gain of the best-so-far >= 0, change since the last value)."""
        gain = max(0.0, float(progress) - self.best)
        delta = float(progress) - self.last
        self.best += gain
        self.last = float(progress)
        return gain, delta


@dataclass(frozen=True)
class ImitationWeights:
    """Weights and error scales of the imitation reward's terms (each ``weight * exp(-scale * error)``).

    The defaults are DeepMimic's (pose 0.65 / scale 2, velocity 0.1 / 0.1, end effectors 0.15 / 40,
    centre of mass 0.1 / 10 -- here the base's position and orientation).
    """

    joints: float = 0.65
    joints_scale: float = 2.0
    velocity: float = 0.1
    velocity_scale: float = 0.1
    base: float = 0.1
    base_scale: float = 10.0
    contacts: float = 0.15
    contacts_scale: float = 40.0

    def check(self) -> None:
        for name, value in self.__dict__.items():
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ConfigError(f"imitation_weights.{name} must be a finite number >= 0, got {value!r}")

    @property
    def maximum(self) -> float:
        """The largest imitation reward per step (every tracking error 0)."""
        return self.joints + self.velocity + self.base + self.contacts


def imitation_terms(
    q: np.ndarray,
    v: np.ndarray,
    q_ref: np.ndarray,
    v_ref: np.ndarray,
    frame_errors: list[float],
    grasp_match: float,
    weights: ImitationWeights,
) -> dict[str, float]:
    """The imitation reward's terms for a state ``(q, v)`` against a reference ``(q_ref, v_ref)``.

    Args:
        q, v: The robot's configuration and velocity (Pinocchio convention).
        q_ref, v_ref: The Plan's at the same phase.
        frame_errors: Position errors [m] of the frames of the contacts the Plan holds now.
        grasp_match: Fraction of the Plan's held hands that grasp (1 without held hands).
        weights: Weights and scales.
    """
    w = weights
    dq = q[7:] - q_ref[7:]
    dv = v[6:] - v_ref[6:]
    rot = pin.Quaternion(q[3:7]).toRotationMatrix()
    rot_ref = pin.Quaternion(q_ref[3:7]).toRotationMatrix()
    base_err = float(np.sum((q[:3] - q_ref[:3]) ** 2) + np.sum(pin.log3(rot_ref.T @ rot) ** 2))
    frames = float(np.sum(np.square(frame_errors))) if frame_errors else 0.0
    return {
        "reward_imitation_joints": w.joints * math.exp(-w.joints_scale * float(dq @ dq)),
        "reward_imitation_velocity": w.velocity * math.exp(-w.velocity_scale * float(dv @ dv)),
        "reward_imitation_base": w.base * math.exp(-w.base_scale * base_err),
        "reward_imitation_contacts": w.contacts * grasp_match * math.exp(-w.contacts_scale * frames),
    }


@dataclass
class RewardScore:
    """A run that a controller drives through the physics API, scored with the environment's reward.

    Call :meth:`physics_step` after every physics step: every ``env.frame_skip`` of them count as one
    environment step, scored by :meth:`~natmo.envs.base.HumanoidEnv.reward_terms`. As in an
    episode, scoring stops at the first fall or success (``ended`` says which).

    Attributes:
        env: The environment (reset: its progress ratchet starts there).
        terms: Reward term -> its sum over the scored steps.
        steps: Environment steps scored.
        ended: ``"success"``, ``"fall"`` or ``""`` (still running).
    """

    env: object
    terms: dict[str, float] = field(default_factory=dict)
    steps: int = 0
    ended: str = ""
    _cost: float = 0.0
    _n: int = 0

    def physics_step(self) -> None:
        """Count one physics step; every ``frame_skip``-th scores an environment step."""
        if self.ended:
            return
        self._cost += self.env.torque_cost()
        self._n += 1
        if self._n >= self.env.frame_skip:
            self._score()

    def finish(self) -> None:
        """Score the physics steps since the last environment step (a run that stopped between two)."""
        if self._n and not self.ended:
            self._score()

    def _score(self) -> None:
        out = self.env.reward_terms(self._cost / self._n)
        self._cost, self._n = 0.0, 0
        self.steps += 1
        for key, value in out.terms.items():
            self.terms[key] = self.terms.get(key, 0.0) + value
        self.ended = "fall" if out.fall is not None else "success" if out.success else ""

    @property
    def total(self) -> float:
        """The return: the sum of every term."""
        return float(sum(self.terms.values()))
