"""The prior model a controller designs with: the upright linearisation, discretised by ZOH."""

from __future__ import annotations

import numpy as np

from furuta_bench.devices.furuta.conventions import wrap_to_pi
from furuta_bench.devices.furuta.dynamics import UPRIGHT, FurutaDynamics
from furuta_bench.devices.furuta.params import FurutaParams
from furuta_bench.interfaces import Supports

__all__ = ["FURUTA_DEVICES", "FURUTA", "upright_model", "wrap", "measured_state"]

FURUTA_DEVICES = ("qube", "srv02")
"""The rotary-pendulum devices: every controller designed on :class:`FurutaParams` runs on both."""

FURUTA = Supports(devices=FURUTA_DEVICES)
"""``factory.supports`` of a Furuta balance/tracking controller."""


def upright_model(prior: FurutaParams, period: float, variant: str = "exact") -> tuple[np.ndarray, np.ndarray]:
    """``(A_d, B_d)`` of the prior model about upright, zero-order hold at ``period`` seconds."""
    return FurutaDynamics(prior, variant).discrete_linearization(period, UPRIGHT, 0.0)


def wrap(angle: float) -> float:
    """A scalar angle wrapped to [-pi, pi) by the project's one helper, :func:`furuta_bench.devices.furuta.conventions.wrap_to_pi`."""
    return wrap_to_pi(float(angle))


def measured_state(y) -> np.ndarray:
    """The Furuta measurement ``[theta, alpha, dtheta, dalpha]`` as a state about upright: float64,
    with the pendulum angle wrapped to [-pi, pi) (the controllers' one conversion)."""
    return np.array([float(y[0]), wrap_to_pi(float(y[1])), float(y[2]), float(y[3])])
