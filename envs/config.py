"""The simulation settings of a humanoid environment, in one typed value: :class:`SimulatorConfig`.

A :class:`~natmo.envs.base.HumanoidEnv` takes its task and reward settings as keywords (as
Gymnasium's ``Humanoid-v5`` does) and everything about the simulation -- the physics steps per
environment step, the actuators and their gains, the grasp welds, the fall criteria, the nominal
and initial posture, the ``rgb_array`` frames -- as one ``simulator=SimulatorConfig(...)``::

    env = gymnasium.make("natmo/LadderClimb-v0", simulator=SimulatorConfig(reset_noise_scale=0.0))

Its fields are checked when it is made (:class:`~natmo.errors.ConfigError` naming the field); the
camera name is checked against the scene's cameras when the environment is built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from natmo.envs.scene import ACTUATIONS, PDGains
from natmo.errors import ConfigError

__all__ = ["SimulatorConfig"]


@dataclass(frozen=True)
class SimulatorConfig:
    """How a humanoid environment simulates (its ``simulator`` argument).

    Attributes:
        frame_skip: Physics steps per environment step (MuJoCo's step is the MJCF's, 0.002 s).
        gains: Joint PD gains of the position actuators (:class:`~natmo.envs.scene.PDGains` when None).
        actuation: Joint actuators: ``"position"`` (PD on joint targets, the environment's action
            space) or ``"motor"`` (torques; used by the Plan validator's whole-body controller).
        grasp_tolerance: Largest distance from the grasp frame to a rung's axis at which a hand
            attaches [m].
        grasp_speed: Largest speed of the grasp frame relative to the rung at which a hand attaches
            [m/s].
        grasp_torquescale: The grasp weld's ``torquescale`` (MuJoCo): 1 holds the hand's orientation as
            firmly as its position, 0 leaves it free (a ball joint at the grasp point).
        min_base_height: Fall criterion: lowest base height above the ground [m].
        max_tilt_deg: Fall criterion: largest tilt of the base's z axis from vertical [deg].
        posture: Name of the nominal posture (action 0) and the initial posture.
        reset_noise_scale: Half-width of the uniform noise on the initial joint angles [rad].
        width, height: Frame size for ``rgb_array`` [pixels].
        camera: Camera for ``rgb_array``: ``side``, ``oblique``, ``back`` or ``track``.
    """

    frame_skip: int = 10
    gains: PDGains | None = None
    actuation: str = "position"
    grasp_tolerance: float = 0.03
    grasp_speed: float = 0.1
    grasp_torquescale: float = 1.0
    min_base_height: float = 0.35
    max_tilt_deg: float = 60.0
    posture: str = "half_sitting"
    reset_noise_scale: float = 0.01
    width: int = 640
    height: int = 480
    camera: str = "side"

    def __post_init__(self) -> None:
        frame_skip = self.frame_skip
        if not isinstance(frame_skip, int) or frame_skip < 1:
            raise ConfigError(f"frame_skip must be an integer >= 1, got {frame_skip!r}")
        for name in ("reset_noise_scale", "grasp_tolerance", "grasp_speed", "min_base_height"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ConfigError(f"{name} must be a finite number >= 0, got {value!r}")
        if self.actuation not in ACTUATIONS:
            raise ConfigError(f"actuation must be one of {ACTUATIONS}, got {self.actuation!r}")

    def simulator_arguments(self) -> dict[str, Any]:
        """The keyword arguments of :class:`~natmo.envs.simulator.Simulator` among these settings."""
        names = ("gains", "actuation", "grasp_tolerance", "grasp_speed", "grasp_torquescale")
        return {name: getattr(self, name) for name in (*names, "min_base_height", "max_tilt_deg")}
