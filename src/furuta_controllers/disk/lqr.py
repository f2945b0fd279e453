"""Discrete LQR with an integral state on the disk angle (``disk_lqr``).

Model: the prior ``K / (s (tau s + 1))`` sampled with a zero-order hold at the control period,
augmented with the integral of the angle error (a constant torque or voltage offset is then
rejected without a steady error)::

    xi_k = [theta_k - r_k, dtheta_k, z_k],   z_{k+1} = z_k + T (theta_k - r_k)
    V_k  = -K xi_k,   K from the DARE of (A_aug, B_aug, diag(q_angle, q_rate, q_integral), r)

The disk at rest holds any angle at 0 V, so no feed-forward term is needed. The integral is
frozen while the command saturates in the direction the error pushes it (anti-windup).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import option
from furuta_bench.interfaces import ControllerContext, Supports, controller
from furuta_controllers.disk._model import discrete_model

__all__ = ["DiskLQRSettings", "design_disk_lqr", "DiskLQR", "disk_lqr"]


@dataclasses.dataclass(frozen=True)
class DiskLQRSettings:
    """Weights of ``sum xi' Q xi + r V^2`` (rad, rad/s, rad s; V)."""

    q_angle: float = option(100.0, "weight of the angle error, 1/rad^2", low=0.0)
    q_rate: float = option(0.01, "weight of the disk rate, s^2/rad^2", low=0.0)
    q_integral: float = option(100.0, "weight of the integral of the angle error, 1/(rad s)^2; 0: no integral state", low=0.0)
    r: float = option(1.0, "weight of the voltage, 1/V^2", low=0.0, low_exclusive=True)


def design_disk_lqr(A: np.ndarray, B: np.ndarray, settings: DiskLQRSettings, period: float) -> tuple[np.ndarray, np.ndarray]:
    """``(K, P)`` of the (integral-augmented when ``q_integral > 0``) discrete LQR."""
    s = settings
    weights = [s.q_angle, s.q_rate]
    if s.q_integral > 0.0:
        A = np.block([[A, np.zeros((2, 1))], [period * np.eye(1, 2), np.eye(1)]])
        B = np.vstack([B, np.zeros((1, 1))])
        weights.append(s.q_integral)
    Q, R = np.diag(weights), np.array([[s.r]])
    try:
        P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as error:
        raise ConfigError(f"disk_lqr: design failed (DARE): {error}") from None
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A).ravel()
    return K, P


class DiskLQR:
    """``V = -K [theta - r, dtheta, z]``; ``y = [angle, rate]``."""

    def __init__(self, context: ControllerContext, settings: DiskLQRSettings = DiskLQRSettings()) -> None:
        if not context.measured_velocities:
            raise ConfigError("disk_lqr: needs a measured disk rate (sensor.velocity = 'filtered' or 'ideal')")
        self.settings = settings
        A, B = discrete_model(context.prior, context.control_period)
        self.K, self.P = design_disk_lqr(A, B, settings, context.control_period)
        self._k = [float(v) for v in self.K]
        self._integral_on = settings.q_integral > 0.0
        self._period, self._reference, self._v_limit = context.control_period, context.reference, context.voltage_limit
        self.reset()

    def reset(self) -> None:
        self._z = 0.0

    def step(self, y, t: float) -> float:
        error = float(y[0]) - float(self._reference(t))
        k = self._k
        u = -(k[0] * error + k[1] * float(y[1]))
        if self._integral_on:
            u -= k[2] * self._z
            if not (abs(u) >= self._v_limit and error * u < 0.0):
                self._z += self._period * error
        return u

    def internals(self) -> dict[str, float]:
        return {"integral": self._z} if self._integral_on else {}


@controller("disk_lqr", settings=DiskLQRSettings, supports=Supports(devices=("qube_disk",)))
def disk_lqr(context: ControllerContext, settings: DiskLQRSettings) -> DiskLQR:
    """Discrete LQR with an integral state on the disk angle, at the control period."""
    return DiskLQR(context, settings)
