"""Steady-state Kalman filter for the disk with an input-disturbance state (3 states, as seed 003's MPC).

Seed 003 part B builds its MPC on a "3-state continuous model (A 3x3, B 3x1, C 1x3)" with a
discrete Kalman filter. Ours: the prior ``K / (s (tau s + 1))`` sampled at the filter's period
and a constant voltage disturbance ``w`` (offset-free tracking), measuring the encoder angle::

    [theta, dtheta, w]_{k+1} = [[A_d, B_d], [0, 1]] [theta, dtheta, w]_k + [B_d; 0] u_k
    y_k = theta_k + v_k

Filter form (the estimate at time k uses y_k), the stationary gain from the DARE (scipy)::

    x_k|k = x_k|k-1 + M (y_k - C x_k|k-1),    x_k+1|k = A x_k|k + B sat(u_k)
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from furuta_bench.core.errors import ConfigError
from furuta_controllers.disk._model import discrete_model

__all__ = ["DisturbanceKalman"]


class DisturbanceKalman:
    """Estimates ``[theta, dtheta, w]`` (rad, rad/s, V) from the measured angle and the applied voltage."""

    def __init__(self, prior, period: float, *, q_angle: float, q_rate: float, q_disturbance: float, r_angle: float, v_limit: float) -> None:
        A, B = discrete_model(prior, period)
        self.A = np.block([[A, B], [np.zeros((1, 2)), np.ones((1, 1))]])
        self.B = np.vstack([B, np.zeros((1, 1))])[:, 0]
        self.C = np.array([[1.0, 0.0, 0.0]])
        Q = np.diag([q_angle, q_rate, q_disturbance])
        R = np.array([[r_angle]])
        try:
            P = scipy.linalg.solve_discrete_are(self.A.T, self.C.T, Q, R)
        except (np.linalg.LinAlgError, ValueError) as error:
            raise ConfigError(f"disk Kalman filter design failed (DARE): {error}") from None
        self.gain = (P @ self.C.T @ np.linalg.inv(self.C @ P @ self.C.T + R))[:, 0]
        self._v_limit = v_limit
        self.reset()

    def reset(self) -> None:
        self._prior: np.ndarray | None = None
        self.x = np.zeros(3)

    def update(self, angle: float) -> np.ndarray:
        """Correct with the measured angle; returns ``x_k|k`` (a copy)."""
        if self._prior is None:  # first sample: at rest at the measured angle, no disturbance
            self._prior = np.array([angle, 0.0, 0.0])
        self.x = self._prior + self.gain * (angle - self._prior[0])
        return self.x.copy()

    def predict(self, u: float) -> None:
        """Propagate with the voltage the amplifier applies (clamped to the limit)."""
        u = min(max(u, -self._v_limit), self._v_limit)
        self._prior = self.A @ self.x + self.B * u
