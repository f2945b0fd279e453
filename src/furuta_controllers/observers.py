"""Steady-state Kalman filter observer (seed 002 sec. V, weights of its Table IV).

Model: the prior's upright linearisation, ZOH at the control period, measuring the two
encoder angles (``C = [I 0]``). Filter form (the estimate at time k uses y_k)::

    x_k|k   = x_k|k-1 + M (y_k - C x_k|k-1)          M = P C' (C P C' + R)^-1
    x_k+1|k = A x_k|k + B sat(u_k)

with ``P`` the stationary prior covariance from the DARE (scipy). Seed 002 tunes
``Q = diag(1e-2, 1e-3, 1e-2, 1e-2)`` (large: model error) and ``R = 1e-9`` (the encoders
are nearly noise-free); its state order (arm, pendulum, their rates) is ours.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import option
from furuta_bench.interfaces import ControllerContext, controller
from furuta_controllers._model import FURUTA, upright_model, wrap
from furuta_controllers.compose import WithObserver
from furuta_controllers.lqr import LQR, LQRSettings

__all__ = ["KalmanSettings", "LQRKalmanSettings", "SteadyStateKalman", "lqr_kalman"]


@dataclasses.dataclass(frozen=True)
class KalmanSettings:
    """Diagonal process-noise weights (state order theta, alpha, dtheta, dalpha) and measurement
    weight (seed 002 Table IV)."""

    q_theta: float = option(1e-2, "process-noise weight of the arm angle", low=0.0)
    q_alpha: float = option(1e-3, "process-noise weight of the pendulum angle", low=0.0)
    q_dtheta: float = option(1e-2, "process-noise weight of the arm rate", low=0.0)
    q_dalpha: float = option(1e-2, "process-noise weight of the pendulum rate", low=0.0)
    r: float = option(1e-9, "measurement-noise weight of each encoder angle", low=0.0, low_exclusive=True)


_KALMAN_PREFIX = "kf_"


@dataclasses.dataclass(frozen=True)
class LQRKalmanSettings(LQRSettings):
    """``lqr_kalman``: the LQR's weights and, prefixed ``kf_``, the Kalman filter's."""

    kf_q_theta: float = option(KalmanSettings.q_theta, "Kalman process-noise weight of the arm angle", low=0.0)
    kf_q_alpha: float = option(KalmanSettings.q_alpha, "Kalman process-noise weight of the pendulum angle", low=0.0)
    kf_q_dtheta: float = option(KalmanSettings.q_dtheta, "Kalman process-noise weight of the arm rate", low=0.0)
    kf_q_dalpha: float = option(KalmanSettings.q_dalpha, "Kalman process-noise weight of the pendulum rate", low=0.0)
    kf_r: float = option(KalmanSettings.r, "Kalman measurement-noise weight of each encoder angle", low=0.0, low_exclusive=True)

    def lqr_settings(self) -> LQRSettings:
        return LQRSettings(**{f.name: getattr(self, f.name) for f in dataclasses.fields(LQRSettings)})

    def kalman_settings(self) -> KalmanSettings:
        return KalmanSettings(**{f.name: getattr(self, _KALMAN_PREFIX + f.name) for f in dataclasses.fields(KalmanSettings)})


class SteadyStateKalman:
    """Estimates ``[theta, alpha, dtheta, dalpha]`` from the two measured angles and the applied voltage."""

    def __init__(self, context: ControllerContext, settings: KalmanSettings = KalmanSettings()) -> None:
        A, B = upright_model(context.prior, context.control_period)
        C = np.eye(2, 4)
        Q = np.diag([settings.q_theta, settings.q_alpha, settings.q_dtheta, settings.q_dalpha])
        R = settings.r * np.eye(2)
        try:
            P = scipy.linalg.solve_discrete_are(A.T, C.T, Q, R)
        except (np.linalg.LinAlgError, ValueError) as error:
            raise ConfigError(f"Kalman filter design failed (DARE): {error}") from None
        self.gain = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
        self.A, self.B, self.C = A, B, C
        self._v_limit = context.voltage_limit
        self.reset()

    def reset(self) -> None:
        self._prior: np.ndarray | None = None
        self._x = np.zeros(4)

    def update(self, y) -> np.ndarray:
        angles = np.array([float(y[0]), wrap(float(y[1]))])
        if self._prior is None:  # first sample: start at rest at the measured angles
            self._prior = np.array([angles[0], angles[1], 0.0, 0.0])
        innovation = angles - self.C @ self._prior
        innovation[1] = wrap(innovation[1])
        self._x = self._prior + self.gain @ innovation
        return self._x

    def predict(self, u: float) -> None:
        u = min(max(u, -self._v_limit), self._v_limit)
        self._prior = self.A @ self._x + self.B[:, 0] * u

    def internals(self) -> dict[str, float]:
        x = self._x
        return {"x_hat.theta": x[0], "x_hat.alpha": x[1], "x_hat.dtheta": x[2], "x_hat.dalpha": x[3]}


@controller("lqr_kalman", settings=LQRKalmanSettings, supports=FURUTA)
def lqr_kalman(context: ControllerContext, settings: LQRKalmanSettings) -> WithObserver:
    """LQR on the Kalman estimate (velocities estimated from the angles alone)."""
    observer = SteadyStateKalman(context, settings.kalman_settings())
    controller = LQR(context, settings.lqr_settings())
    return WithObserver(observer, controller)
