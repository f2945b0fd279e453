"""The NXTway-GS servo LQR (Yamamoto 2009 sec. 4.2, ``param_controller.m``).

Design: continuous-time LQR on the augmented state ``[theta, psi, dtheta, dpsi, int theta]``
(``A_BAR = [A1, 0; C1(1, :), 0]``, ``B_BAR = [B1; 0 0]``) with the document's
``Q = diag(1, 6e5, 1, 1, 4e2)``, ``R = 1e3 I`` (two motors); ``k_f = KK(1, 1:4)``,
``k_i = KK(1, 5)``, then ``k_f(3) *= 0.85`` ("suppress velocity gain"). The document's result is
``k_f = [-0.8351, -34.1896, -1.0995, -2.8141]``, ``k_i = -0.4472``;
:func:`servo_lqr_gain` reproduces it (tests/test_nxt.py: within 0.01 %).

Law, as the generated firmware runs it every period ``T`` (4 ms)::

    v = -k_f (x_hat - [theta_ref, 0, dtheta_ref, 0]) - k_i z,    z += T (theta_hat - theta_ref)

with both motors at ``v`` plus a yaw hold ``-/+ d`` from an LQR on the yaw subsystem
(eq. 3.33-3.35; the document's wheel-synchronisation P control plays this role).
``design = "discrete"`` solves the DARE of the ZOH model at ``T`` with ``Q T``, ``R T`` instead.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np
import scipy.linalg

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import option
from furuta_bench.interfaces import ControllerContext, controller
from furuta_bench.sim.references import Constant
from furuta_controllers.nxt.estimator import (
    GyroIntegrator,
    KalmanSettings,
    NXTKalman,
    YawEstimator,
)
from furuta_controllers.nxt.model import NXT, NXTPriorModel, prior_model, pwm_volts, zoh

__all__ = [
    "DOCUMENT_Q",
    "DOCUMENT_R",
    "DOCUMENT_K_F",
    "DOCUMENT_K_I",
    "servo_lqr_gain",
    "yaw_gain",
    "ServoLQRSettings",
    "NXTServoLQR",
    "nxt_servo_lqr",
]

DOCUMENT_Q = (1.0, 6e5, 1.0, 1.0, 4e2)
DOCUMENT_R = 1e3
DOCUMENT_K_F = (-0.8351, -34.1896, -1.0995, -2.8141)
"""Yamamoto 2009 sec. 4.2, after the 0.85 factor on k_f(3)."""
DOCUMENT_K_I = -0.4472


def servo_lqr_gain(
    model: NXTPriorModel,
    q: tuple[float, ...] = DOCUMENT_Q,
    r: float = DOCUMENT_R,
    velocity_factor: float = 0.85,
    period: float | None = None,
) -> tuple[np.ndarray, float]:
    """``(k_f, k_i)`` per motor; continuous ARE when ``period`` is None, else the ZOH model's DARE."""
    A_bar = np.zeros((5, 5))
    A_bar[:4, :4] = model.A1
    A_bar[4, 0] = 1.0
    B_bar = np.vstack([model.B1, np.zeros((1, 2))])
    Q = np.diag(q)
    R = r * np.eye(2)
    try:
        if period is None:
            P = scipy.linalg.solve_continuous_are(A_bar, B_bar, Q, R)
            K = np.linalg.solve(R, B_bar.T @ P)
        else:
            Ad, Bd = zoh(A_bar, B_bar, period)
            Qd, Rd = Q * period, R * period
            P = scipy.linalg.solve_discrete_are(Ad, Bd, Qd, Rd)
            K = np.linalg.solve(Rd + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
    except (np.linalg.LinAlgError, ValueError) as error:
        raise ConfigError(f"nxt_servo_lqr: LQR design failed: {error}") from None
    k_f = K[0, :4].copy()
    k_f[2] *= velocity_factor
    return k_f, float(K[0, 4])


def yaw_gain(model: NXTPriorModel, q_phi: float, q_dphi: float, r: float) -> np.ndarray:
    """Continuous LQR gain of the yaw subsystem on the differential voltage ``d``, shape (2,)."""
    P = scipy.linalg.solve_continuous_are(model.A2, model.b2, np.diag([q_phi, q_dphi]), np.array([[r]]))
    return (model.b2.T @ P / r).ravel()


@dataclasses.dataclass(frozen=True)
class ServoLQRSettings:
    """Options of ``nxt_servo_lqr`` (``--set ctrl.NAME=VALUE``)."""

    q_theta: float = option(DOCUMENT_Q[0], "weight of the wheel angle, 1/rad^2", low=0.0)
    q_psi: float = option(DOCUMENT_Q[1], "weight of the body pitch, 1/rad^2", low=0.0)
    q_dtheta: float = option(DOCUMENT_Q[2], "weight of the wheel rate", low=0.0)
    q_dpsi: float = option(DOCUMENT_Q[3], "weight of the pitch rate", low=0.0)
    q_integral: float = option(DOCUMENT_Q[4], "weight of the integral of the wheel-angle error", low=0.0)
    r: float = option(DOCUMENT_R, "input weight per motor, 1/V^2", low=0.0, low_exclusive=True)
    velocity_factor: float = option(0.85, "the document's factor on the wheel-rate gain k_f(3)", low=0.0)
    design: Literal["continuous", "discrete"] = option("continuous", "continuous ARE (the document) or DARE of the ZOH model")
    estimator: Literal["kalman", "document"] = option("kalman", "Kalman filter with gyro bias, or the firmware's gyro integration")
    q_phi: float = option(1.0, "yaw LQR: weight of the yaw angle", low=0.0)
    q_dphi: float = option(0.0, "yaw LQR: weight of the yaw rate", low=0.0)
    r_yaw: float = option(1.0, "yaw LQR: weight of the differential voltage", low=0.0, low_exclusive=True)


class NXTServoLQR:
    """The document's servo LQR with a state estimator; ``step`` returns ``[v_l, v_r]``."""

    def __init__(self, context: ControllerContext, settings: ServoLQRSettings = ServoLQRSettings()) -> None:
        if context.n_inputs != 2:
            raise ConfigError(f"nxt_servo_lqr: needs the NXT's two motors, got a device with {context.n_inputs} input(s)")
        s = settings
        self.settings = s
        self.period = context.control_period
        self.limit = context.voltage_limit
        self.prior = context.prior
        self.reference = context.reference
        self._constant_reference = float(context.reference.value) if type(context.reference) is Constant else None
        model = prior_model(context.prior)
        q = (s.q_theta, s.q_psi, s.q_dtheta, s.q_dpsi, s.q_integral)
        self.k_f, self.k_i = servo_lqr_gain(model, q, s.r, s.velocity_factor, None if s.design == "continuous" else self.period)
        self.k_yaw = yaw_gain(model, s.q_phi, s.q_dphi, s.r_yaw)
        self._k = [float(g) for g in self.k_f]
        self._k_yaw = [float(g) for g in self.k_yaw]
        self._v_max = float(context.prior.V_max)
        self.estimator = NXTKalman(model, self.period, KalmanSettings()) if s.estimator == "kalman" else GyroIntegrator(self.period)
        self.yaw = YawEstimator(model, self.period)
        self.reset()

    def reset(self) -> None:
        self.estimator.reset()
        self.yaw.reset()
        self._z = 0.0
        self._v = 0.0
        self._estimate = np.zeros(5)
        self._last_reference = (math.nan, math.nan)  # (t, theta_ref(t)) of the last step

    def _reference_at(self, t: float) -> float:
        """``theta_ref(t)``. A reference is a pure function of time, so a constant one is read
        once, and the last step's value is reused when ``t`` is its time (one call per tick)."""
        if self._constant_reference is not None:
            return self._constant_reference
        last_t, last_value = self._last_reference
        return last_value if t == last_t else float(self.reference(t))

    def step(self, y: np.ndarray, t: float) -> np.ndarray:
        z_hat = self.estimator.update(y, self._v)
        self._estimate = z_hat
        phi, dphi = self.yaw.update(y)
        theta_ref = self._constant_reference if self._constant_reference is not None else float(self.reference(t))
        dtheta_ref = (theta_ref - self._reference_at(t - self.period)) / self.period if t > 0.0 else 0.0
        self._last_reference = (t, theta_ref)
        v = self._pitch_command(z_hat, t, theta_ref, dtheta_ref)
        self._z += self.period * (float(z_hat[0]) - theta_ref)
        k_phi, k_dphi = self._k_yaw
        d = -(k_phi * phi + k_dphi * dphi)
        limit = self.limit
        v = -limit if v < -limit else limit if v > limit else v  # min(max(v, -limit), limit), written out
        headroom = limit - abs(v)  # the pitch loop has priority over the yaw hold
        d = -headroom if d < -headroom else headroom if d > headroom else d
        v_l, v_r = v - d, v + d
        v_max = self._v_max
        self._v = 0.5 * (pwm_volts(v_l, v_max) + pwm_volts(v_r, v_max))
        return np.array([v_l, v_r])

    def _lqr_command(self, z_hat: np.ndarray, theta_ref: float, dtheta_ref: float) -> float:
        """The servo law ``-k_f (x_hat - x_ref) - k_i z`` (plain floats: this runs every 4 ms)."""
        k = self._k
        theta, psi, dtheta, dpsi = z_hat[:4].tolist()
        return -(k[0] * (theta - theta_ref) + k[1] * psi + k[2] * (dtheta - dtheta_ref) + k[3] * dpsi) - self.k_i * self._z

    def _pitch_command(self, z_hat: np.ndarray, t: float, theta_ref: float, dtheta_ref: float) -> float:
        """The common voltage of both motors (the MPC overrides this)."""
        return self._lqr_command(z_hat, theta_ref, dtheta_ref)

    def internals(self) -> dict[str, float]:
        theta, psi, dtheta, dpsi, bias = self._estimate.tolist()
        return {"x_hat.theta": theta, "x_hat.psi": psi, "x_hat.dtheta": dtheta, "x_hat.dpsi": dpsi, "gyro_bias": bias, "integral": self._z}


@controller("nxt_servo_lqr", settings=ServoLQRSettings, supports=NXT)
def nxt_servo_lqr(context: ControllerContext, settings: ServoLQRSettings) -> NXTServoLQR:
    """The NXTway-GS servo LQR (Yamamoto 2009 sec. 4.2) with a Kalman filter."""
    return NXTServoLQR(context, settings)
