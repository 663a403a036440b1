"""Trajectories through via points (paper Fig. 2).

``eta2(t)`` on ``[0, T]`` passes through ``m + 1`` via points ``eta2_0 ... eta2_m`` at evenly
spaced times ``t_k = k T / m``; between them it is a clamped cubic spline (piecewise third-order
polynomials, zero velocity at both ends, continuous acceleration). The spline is linear in the
via points, so at any set of sample times ``eta2(t_j) = B_j V``, ``eta2_dot = Bd_j V`` and
``eta2_ddot = Bdd_j V`` with constant basis matrices: the optimization variables are the via
points, and every derivative of a sample with respect to them is exact and free.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from natmo.errors import ConfigError

__all__ = ["ViaPointTrajectory"]


class ViaPointTrajectory:
    """A clamped cubic spline through evenly spaced via points, with its basis at sample times.

    Args:
        duration: T [s] (> 0).
        n_via: Number of via points ``m + 1`` including both ends (>= 2).
        samples: Number of sample (quadrature) times, evenly spaced on ``[0, T]`` including ends.

    Raises:
        ConfigError: Non-positive duration, fewer than 2 via points or 2 samples.
    """

    def __init__(self, duration: float, n_via: int, *, samples: int = 30):
        if not duration > 0:
            raise ConfigError(f"duration must be > 0, got {duration}")
        if n_via < 2:
            raise ConfigError(f"a trajectory needs at least 2 via points (start and end), got {n_via}")
        if samples < 2:
            raise ConfigError(f"samples must be >= 2, got {samples}")
        self.duration = float(duration)
        self.n_via = int(n_via)
        self.via_times = np.linspace(0.0, duration, n_via)
        self.times = np.linspace(0.0, duration, samples)
        self.basis, self.basis_d, self.basis_dd = self.basis_at(self.times)
        # Trapezoid quadrature weights for integrals over the samples.
        dt = np.diff(self.times)
        self.weights = np.zeros(samples)
        self.weights[:-1] += dt / 2
        self.weights[1:] += dt / 2

    def basis_at(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Basis matrices ``(B, Bd, Bdd)`` of shape ``(len(times), n_via)`` at the given times."""
        eye = np.eye(self.n_via)
        spline = CubicSpline(self.via_times, eye, bc_type="clamped", axis=0)
        t = np.asarray(times, dtype=float)
        return spline(t), spline(t, 1), spline(t, 2)

    def evaluate(self, via: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Values, velocities and accelerations at the sample times, each ``(samples, dim)``.

        Args:
            via: Via points, shape ``(n_via, dim)``.
        """
        via = np.asarray(via, dtype=float)
        if via.shape[0] != self.n_via:
            raise ConfigError(f"expected {self.n_via} via points, got {via.shape[0]}")
        return self.basis @ via, self.basis_d @ via, self.basis_dd @ via

    def acceleration_energy(self, via: np.ndarray) -> float:
        """Exact ``integral_0^T |eta_ddot|^2 dt`` of the spline (piecewise-linear acceleration)."""
        via = np.asarray(via, dtype=float)
        acc = CubicSpline(self.via_times, via, bc_type="clamped", axis=0)(self.via_times, 2)
        h = np.diff(self.via_times)
        a0, a1 = acc[:-1], acc[1:]
        return float(np.sum(h[:, None] * (a0 * a0 + a0 * a1 + a1 * a1) / 3.0))
