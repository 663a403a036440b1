"""Sensitivity analysis (paper Table I) and an automatic choice of the relevant coordinates.

At a posture on a stance, with the coordinate transformation of eq. 4 (``T = [J_eta; J_c]``,
``dq = T^-1 [d eta; 0]``):

* the contribution of coordinate ``eta_i`` to ``tau^T tau`` is ``d(tau^T tau)/d eta_i`` with the
  static torques (inverse dynamics with the contact QP at rest), by central differences along
  ``T^-1[:, i]`` (which stays on the stance to first order);
* its contribution to the angular momentum about the CoG is ``L = A_g T^-1[:, i]`` per unit rate
  ``eta_dot_i`` (Pinocchio's centroidal momentum map, exact).

The paper chose the coordinates by hand from this table (``z_c`` for the torque, the body
inclination, waist yaw, shoulder pitch and elbow for the angular momentum). natmo chooses
automatically: each contribution is scaled by a typical excursion of its coordinate (5 cm for a
position, 0.1 rad for an angle), and the smallest set of candidates whose scaled contributions add
up to ``coverage`` (75 %) of the total is kept -- first for the torque, then for L (the norm of
(Lx, Ly, Lz)) among the remaining candidates. The reason for each choice -- its share of the
total -- is reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from natmo.errors import ConfigError
from natmo.robot import ContactDynamics, CoordinateSet, Robot, Stance

__all__ = ["SensitivityTable", "sensitivity_table", "choose_coordinates", "Choice"]

POSITION_SCALE = 0.05  # [m] typical excursion of a position coordinate
ANGLE_SCALE = 0.1  # [rad] typical excursion of an angle coordinate


@dataclass(frozen=True)
class SensitivityTable:
    """Contributions of each coordinate (columns) to tau^T tau, Lx, Ly, Lz (rows).

    Attributes:
        names: Coordinate names.
        torque: ``d(tau^T tau)/d eta_i`` [N^2 m^2 per m or rad].
        momentum: ``dL/d eta_dot_i``, shape ``(3, n)`` [kg m^2/s per m/s or rad/s].
        scale: The typical excursion of each coordinate [m or rad].
    """

    names: tuple[str, ...]
    torque: np.ndarray
    momentum: np.ndarray
    scale: np.ndarray

    def column(self, name: str) -> tuple[float, float, float, float]:
        """(tau^T tau, Lx, Ly, Lz) contributions of one coordinate."""
        i = self.names.index(name)
        return (float(self.torque[i]), *map(float, self.momentum[:, i]))

    def format(self, names=None) -> str:
        """The table as text, like the paper's Table I."""
        names = list(self.names if names is None else names)
        idx = [self.names.index(n) for n in names]
        width = max(10, *(len(n) for n in names))
        rows = ["".ljust(8) + "".join(n.rjust(width + 1) for n in names)]
        rows.append("tau'tau".ljust(8) + "".join(f"{self.torque[i]:{width + 1}.4g}" for i in idx))
        for k, label in enumerate(("Lx", "Ly", "Lz")):
            rows.append(label.ljust(8) + "".join(f"{self.momentum[k, i]:{width + 1}.4g}" for i in idx))
        return "\n".join(rows)


def sensitivity_table(robot: Robot, stance: Stance, coords: CoordinateSet, q, *, eps: float = 1e-5) -> SensitivityTable:
    """The contributions of every coordinate of ``coords`` at posture q (at rest) on ``stance``.

    Raises:
        ConfigError: The coordinates and the stance do not make eq. 4's T square.
    """
    if coords.dim + stance.dim != robot.nv:
        raise ConfigError(f"coordinates ({coords.dim}) + stance ({stance.dim}) must equal nv = {robot.nv}")
    q = robot.check_q(q)
    t = np.vstack([coords.jacobian(q), stance.jacobian(robot.configuration(q))])
    u = np.linalg.inv(t)
    dyn = ContactDynamics(robot, stance)
    z = np.zeros(robot.nv)

    def cost(qq):
        tau = dyn.inverse_dynamics(qq, z, z).tau
        return float(tau @ tau)

    torque = np.empty(coords.dim)
    for i in range(coords.dim):
        plus = pin.integrate(robot.model, q, eps * u[:, i])
        minus = pin.integrate(robot.model, q, -eps * u[:, i])
        torque[i] = (cost(plus) - cost(minus)) / (2 * eps)
    ag = pin.computeCentroidalMap(robot.model, robot.model.createData(), q)
    momentum = ag[3:6] @ u[:, : coords.dim]
    scale = np.array([POSITION_SCALE if _is_position(n) else ANGLE_SCALE for n in coords.names])
    return SensitivityTable(coords.names, torque, momentum, scale)


def _is_position(name: str) -> bool:
    return name.endswith(("_x", "_y", "_z"))


@dataclass(frozen=True)
class Choice:
    """Coordinates chosen for one objective, with why."""

    objective: str
    names: tuple[str, ...]
    shares: dict[str, float]  # chosen name -> its share of the candidates' scaled total

    def __str__(self) -> str:
        parts = ", ".join(f"{n} ({100 * self.shares[n]:.0f} %)" for n in self.names)
        return (
            f"{self.objective}: {parts} -- together {100 * sum(self.shares.values()):.0f} % of the scaled contributions"
        )


def choose_coordinates(table: SensitivityTable, *, candidates, coverage: float = 0.75) -> tuple[Choice, Choice]:
    """Pick the coordinates to optimize for tau^T tau, then for L among the rest, from a table.

    Args:
        table: From :func:`sensitivity_table`.
        candidates: Coordinate names allowed (those not prescribed by the task).
        coverage: Fraction of the total scaled contribution each chosen set must reach.

    Returns:
        (choice for tau^T tau, choice for L).

    Raises:
        ConfigError: Unknown candidate name or coverage outside (0, 1].
    """
    if not 0 < coverage <= 1:
        raise ConfigError(f"coverage must be in (0, 1], got {coverage}")
    unknown = [n for n in candidates if n not in table.names]
    if unknown:
        raise ConfigError(f"unknown coordinate(s) {unknown}; the table has {list(table.names)}")
    candidates = list(candidates)
    idx = [table.names.index(n) for n in candidates]
    tau_choice = _pick("tau^T tau", candidates, np.abs(table.torque[idx]) * table.scale[idx], coverage)
    rest = [n for n in candidates if n not in tau_choice.names]
    idx = [table.names.index(n) for n in rest]
    l_choice = _pick("L", rest, np.linalg.norm(table.momentum[:, idx], axis=0) * table.scale[idx], coverage)
    return tau_choice, l_choice


def _pick(label: str, names, values: np.ndarray, coverage: float) -> Choice:
    total = float(values.sum())
    order = np.argsort(-values)
    chosen, acc = [], 0.0
    for k in order:
        chosen.append(k)
        acc += values[k]
        if acc >= coverage * total:
            break
    return Choice(label, tuple(names[k] for k in chosen), {names[k]: float(values[k] / total) for k in chosen})
