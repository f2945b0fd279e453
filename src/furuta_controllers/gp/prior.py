"""The physical (prior) model in the GP's place: the ``eic`` baseline of seed 004 (its ref. [2]).

The scenario's prior parameters give the Furuta dynamics ``ddq = f(x, V)``, affine in ``V``.
For an input ``z = (theta, dtheta, alpha, dalpha, ddalpha)`` of eq. (13) the voltage that
gives ``ddalpha`` is ``V = (ddalpha - a(x)) / b(x)`` with ``a = f(x, 0)[3]``, ``b = f(x, 1)[3] - a``;
then ``ddtheta = f(x, V)[2]`` (the role of ``gp_theta``) and ``V - ddalpha`` (of ``gp_alpha``).
Gradients from the model's analytic Jacobians and the implicit function ``dV/dx = -A_3 / B_3``.
The variance is zero: with this model the planner's covariance terms and ``rho`` vanish. Near
``|alpha| = pi/2`` the voltage no longer moves ``ddalpha`` (``b -> 0``); ``|b|`` is kept above 5 % of
its upright value there, so a balance controller far from upright still gives finite volts.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from furuta_bench.devices.furuta.dynamics import FurutaDynamics

__all__ = ["PriorModel"]

_X_OF_Z = (0, 2, 1, 3)  # z = (theta, dtheta, alpha, dalpha) -> x = (theta, alpha, dtheta, dalpha)


class PriorModel:
    """``ddtheta`` (``output='theta'``) or ``V - ddalpha`` (``'alpha'``) of the prior, with the GP's interface."""

    def __init__(self, dynamics: FurutaDynamics, output: Literal["theta", "alpha"]) -> None:
        self.dynamics, self.output = dynamics, output
        upright = np.zeros(4)
        # d ddalpha / dV vanishes with cos(alpha) (pendulum horizontal): keep |b| above 5 % of
        # its upright value, so the inversion stays finite away from upright
        self._b_min = 0.05 * abs(dynamics.f(upright, 1.0)[3] - dynamics.f(upright, 0.0)[3])

    def _value_and_gradient(self, z: np.ndarray, gradient: bool) -> tuple[float, np.ndarray | None]:
        x = np.array([z[0], z[2], z[1], z[3]])
        f = self.dynamics.f
        a = f(x, 0.0)[3]
        b = f(x, 1.0)[3] - a
        b = math.copysign(max(abs(b), self._b_min), b)
        volts = (z[4] - a) / b
        value = f(x, volts)[2] if self.output == "theta" else volts - z[4]
        if not gradient:
            return float(value), None
        A, B = self.dynamics.jacobians(x, volts)
        B = np.ravel(B).copy()
        B[3] = b  # the same guarded gain as the inversion
        dv_dx = -A[3] / B[3]
        grad = np.empty(5)
        if self.output == "theta":
            grad[:4] = (A[2] + B[2] * dv_dx)[list(_X_OF_Z)]
            grad[4] = B[2] / B[3]
        else:
            grad[:4] = dv_dx[list(_X_OF_Z)]
            grad[4] = 1.0 / B[3] - 1.0
        return float(value), grad

    def mean_at(self, z: np.ndarray) -> float:
        return self._value_and_gradient(z, False)[0]

    def predict_point(self, z: np.ndarray, gradient: bool = False) -> tuple[float, float, np.ndarray | None]:
        """The GP's ``predict_point``: value, variance (0) and the variance's gradient (zeros)."""
        return self.mean_at(z), 0.0, np.zeros(5) if gradient else None

    def predict(self, x) -> tuple[np.ndarray, np.ndarray]:
        x = np.atleast_2d(np.asarray(x, dtype=float))
        return np.array([self.mean_at(z) for z in x]), np.zeros(len(x))

    def mean_gradients(self, x) -> np.ndarray:
        x = np.atleast_2d(np.asarray(x, dtype=float))
        return np.array([self._value_and_gradient(z, True)[1] for z in x])

    def predict_with_gradients(self, x) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        x = np.atleast_2d(np.asarray(x, dtype=float))
        pairs = [self._value_and_gradient(z, True) for z in x]
        mean = np.array([p[0] for p in pairs])
        return mean, np.zeros(len(x)), np.array([p[1] for p in pairs]), np.zeros_like(x)
