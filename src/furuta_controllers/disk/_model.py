"""The prior model every disk controller designs with: ``K / (s (tau s + 1))`` (seed 003 eq. (8)).

State ``x = [theta, dtheta]``; ``xdot = A x + B V`` with ``A = [[0, 1], [0, -1/tau]]``,
``B = [0, K/tau]'``. ``K`` and ``tau`` come from the prior parameters' public properties, so
a scenario's ``prior_params`` mismatch reaches every controller.
"""

from __future__ import annotations

import math

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices.furuta.dynamics import discretize_zoh

__all__ = ["continuous_model", "discrete_model", "whole_periods"]


def continuous_model(prior) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of ``tau theta'' + theta' = K V`` from ``prior.K`` (rad/(V s)) and ``prior.tau`` (s)."""
    K, tau = float(prior.K), float(prior.tau)
    if not (K > 0.0 and tau > 0.0 and math.isfinite(K) and math.isfinite(tau)):
        raise ConfigError(f"disk prior: expected K > 0 and tau > 0, got K = {K!r}, tau = {tau!r}")
    A = np.array([[0.0, 1.0], [0.0, -1.0 / tau]])
    B = np.array([[0.0], [K / tau]])
    return A, B


def discrete_model(prior, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold ``(A_d, B_d)`` at ``period`` seconds."""
    A, B = continuous_model(prior)
    return discretize_zoh(A, B, period)


def whole_periods(period: float, control_period: float, what: str) -> int:
    """``period / control_period`` as a whole number >= 1 (ConfigError otherwise)."""
    ratio = period / control_period
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise ConfigError(f"{what}: {period:g} s is not a whole multiple of the control period {control_period:g} s")
    return n
