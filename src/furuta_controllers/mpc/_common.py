"""Pieces the linear and nonlinear MPCs share: their common settings, the arm limit, the
clipped reference preview, and the LQR fallback law."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from furuta_bench.core.options import option
from furuta_bench.interfaces import ControllerContext
from furuta_controllers.lqr import LQRSettings

__all__ = ["MAX_HORIZON", "TrackingMPCSettings", "arm_limit", "reference_bound", "clipped_references", "lqr_fallback"]


MAX_HORIZON = 400
"""Longest horizon any MPC here accepts, steps (the condensed QP is N x N; 400 is 4 s at 10 ms)."""


@dataclasses.dataclass(frozen=True)
class TrackingMPCSettings:
    """Settings both tracking MPCs take: horizon, the LQR weights (stage cost; the DARE gives the
    terminal cost) and the arm limit."""

    horizon: int = option(20, "prediction horizon N, steps (seed 002: 15-40)", low=1, high=MAX_HORIZON)
    q_theta: float = option(LQRSettings.q_theta, "stage weight of the arm angle, 1/rad^2", low=0.0)
    q_alpha: float = option(LQRSettings.q_alpha, "stage weight of the pendulum angle, 1/rad^2", low=0.0)
    q_dtheta: float = option(LQRSettings.q_dtheta, "stage weight of the arm rate, s^2/rad^2", low=0.0)
    q_dalpha: float = option(LQRSettings.q_dalpha, "stage weight of the pendulum rate, s^2/rad^2", low=0.0)
    r: float = option(LQRSettings.r, "weight of the voltage, 1/V^2", low=0.0, low_exclusive=True)
    theta_limit: float | None = option(None, "|theta| limit, rad; none: the scenario's limit, else pi/2 (seed 002)", low=0.0, low_exclusive=True)

    def lqr_settings(self) -> LQRSettings:
        """The weights as the LQR design takes them (the terminal cost and fallback gain)."""
        return LQRSettings(self.q_theta, self.q_alpha, self.q_dtheta, self.q_dalpha, self.r)


def arm_limit(setting: float | None, context: ControllerContext) -> float:
    """The |theta| limit: the controller setting, else the scenario's, else pi/2 (seed 002)."""
    return float(setting if setting is not None else (context.tracked_limit or math.pi / 2))


def reference_bound(theta_limit: float) -> float:
    """The largest |reference| the MPCs track: just inside the arm limit, so that the
    steady state is strictly feasible (which the tracking terminal set needs)."""
    return 0.98 * theta_limit


def clipped_references(reference, times: np.ndarray, theta_limit: float) -> np.ndarray:
    """The reference at ``times``, clipped to :func:`reference_bound` (a minimal target selection)."""
    bound = reference_bound(theta_limit)
    return np.clip(np.asarray(reference(times), dtype=float), -bound, bound)


def lqr_fallback(K: np.ndarray, hold: float, x: np.ndarray, r0: float, v_limit: float) -> float:
    """``u_s - K (x - x_s)`` about the reference's steady state, clipped to the voltage limit."""
    u = hold * r0 - float(K @ (x - np.array([r0, 0.0, 0.0, 0.0])))
    return min(max(u, -v_limit), v_limit)
