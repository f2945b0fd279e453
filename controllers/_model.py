"""The prior model a controller designs with: the upright linearisation, discretised by ZOH."""

from __future__ import annotations

import math

import numpy as np

from furuta_bench.dynamics import UPRIGHT, FurutaDynamics
from furuta_bench.params import FurutaParams

__all__ = ["upright_model", "wrap"]

_TWO_PI = 2.0 * math.pi


def upright_model(prior: FurutaParams, period: float, variant: str = "exact") -> tuple[np.ndarray, np.ndarray]:
    """``(A_d, B_d)`` of the prior model about upright, zero-order hold at ``period`` seconds."""
    return FurutaDynamics(prior, variant).discrete_linearization(period, UPRIGHT, 0.0)


def wrap(angle: float) -> float:
    """Scalar wrap to [-pi, pi) (the controllers' hot path; same rule as conventions.wrap_to_pi)."""
    return (angle + math.pi) % _TWO_PI - math.pi
