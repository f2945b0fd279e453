"""LQR on the ZOH-discretised upright linearisation (scipy DARE), with the reference
feed-forward gain of seed 002 sec. VI-B and an optional integral state.

Control law (``e`` the state relative to upright, ``r`` the arm-angle reference)::

    u_k = -K x_k + G r_k                    G = 1 / (C_theta (I - A + B K)^-1 B)   (seed 002 VI-B)
    u_k = -K x_k - k_i z_k + G r_k,  z_{k+1} = z_k + T (theta_k - r_k)   (with the integral state)

``P`` from the DARE is kept: ``x0' P x0`` is the cost-to-go the tests check in simulation.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import option
from furuta_bench.interfaces import ControllerContext, controller
from furuta_controllers._model import FURUTA, measured_state, upright_model

__all__ = ["LQRSettings", "LQRIntegralSettings", "LQRDesign", "design_lqr", "LQR"]


@dataclasses.dataclass(frozen=True)
class LQRSettings:
    """Weights of ``sum x' Q x + R u^2`` (SI units: rad, rad/s, V), Q diagonal.

    The defaults balance both plants from 10 deg with encoder quantisation and filtered
    velocities without saturating the 10 V amplifier.
    """

    q_theta: float = option(5.0, "weight of the arm angle theta, 1/rad^2", low=0.0)
    q_alpha: float = option(20.0, "weight of the pendulum angle alpha, 1/rad^2", low=0.0)
    q_dtheta: float = option(0.1, "weight of the arm rate, s^2/rad^2", low=0.0)
    q_dalpha: float = option(0.1, "weight of the pendulum rate, s^2/rad^2", low=0.0)
    r: float = option(1.0, "weight of the voltage, 1/V^2", low=0.0, low_exclusive=True)
    q_integral: float = option(0.0, "weight of the integral of the arm-angle error; 0: no integral state", low=0.0)


@dataclasses.dataclass(frozen=True)
class LQRIntegralSettings(LQRSettings):
    """:class:`LQRSettings` with the integral state on (``lqr_integral``)."""

    q_integral: float = option(2.0, "weight of the integral of the arm-angle error; 0: no integral state", low=0.0)


@dataclasses.dataclass(frozen=True)
class LQRDesign:
    """Gains and the matrices they came from."""

    K: np.ndarray  # (4,) or (5,) with the integral gain last
    G: float
    P: np.ndarray
    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray


def design_lqr(A: np.ndarray, B: np.ndarray, settings: LQRSettings, period: float) -> LQRDesign:
    """Solve the DARE for the (optionally integral-augmented) discrete model."""
    s = settings
    weights = [s.q_theta, s.q_alpha, s.q_dtheta, s.q_dalpha]
    if s.q_integral > 0.0:
        A = np.block([[A, np.zeros((4, 1))], [period * np.eye(1, 4), np.eye(1)]])
        B = np.vstack([B, np.zeros((1, 1))])
        weights.append(s.q_integral)
    if min(weights) < 0.0 or not s.r > 0.0:
        raise ConfigError("LQR weights must be >= 0 and r > 0")
    Q = np.diag(weights)
    R = np.array([[s.r]])
    try:
        P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as error:
        raise ConfigError(f"LQR design failed (DARE): {error}") from None
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A).ravel()
    n = 4
    A4, B4, K4 = A[:n, :n], B[:n], K[:n]
    dc = (np.linalg.solve(np.eye(n) - A4 + B4 @ K4[None, :], B4))[0, 0]
    return LQRDesign(K=K, G=1.0 / dc, P=P, A=A, B=B, Q=Q, R=R)


@controller("lqr", settings=LQRSettings, supports=FURUTA, doc="LQR with the reference feed-forward gain (no integral state).")
@controller("lqr_integral", settings=LQRIntegralSettings, supports=FURUTA, doc="LQR with an integral state on the arm-angle error.")
class LQR:
    """State-feedback LQR; ``y`` must carry velocities (measured or estimated).

    Registered twice: ``lqr`` (:class:`LQRSettings`) and ``lqr_integral`` (:class:`LQRIntegralSettings`).
    """

    def __init__(self, context: ControllerContext, settings: LQRSettings = LQRSettings()) -> None:
        self.context = context
        self.settings = settings
        A, B = upright_model(context.prior, context.control_period)
        self.design = design_lqr(A, B, settings, context.control_period)
        self._k = [float(v) for v in self.design.K]
        self._g = float(self.design.G)
        self._reference = context.reference
        self._period = context.control_period
        self._integral = settings.q_integral > 0.0
        self.reset()

    def reset(self) -> None:
        self._z = 0.0

    def step(self, y, t: float) -> float:
        k = self._k
        r = self._reference(t)
        theta, alpha, dtheta, dalpha = measured_state(y).tolist()
        u = self._g * r - (k[0] * theta + k[1] * alpha + k[2] * dtheta + k[3] * dalpha)
        if self._integral:
            u -= k[4] * self._z
            self._z += self._period * (theta - r)
        return u

    def internals(self) -> dict[str, float]:
        return {"integral": self._z} if self._integral else {}
