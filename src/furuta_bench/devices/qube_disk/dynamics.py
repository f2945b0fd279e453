"""Analytic models of the QUBE inertia disk, state ``x = [theta, dtheta]`` (rad, rad/s), input volts.

Two variants of the AnalyticModel protocol (``f(x, u, generalized_forces) -> xdot``):

- ``exact``: the rigid body as the MJCF builds it (seed 003 eqs. (3)-(6), ``L_m`` neglected)::

      J_total theta'' = (kt / Rm) V - (kt km / Rm + D_disk) theta' + tau_ext

- ``first_order``: seed 003 eq. (8), ``theta(s) / V(s) = K / (s (tau s + 1))``, i.e.
  ``tau theta'' + theta' = K V`` with ``K`` and ``tau`` from :class:`DiskParams`; an external
  torque enters as ``tau_ext / J_total``. It is the same equation written with two lumped
  constants, so the two variants agree to rounding; they differ from the plant only where the
  plant has more (the optional armature current, ``ModelOptions.motor_inductance``).

Both are linear: :meth:`linear` returns the continuous ``(A, B)`` the controllers and the
lifted ILC model discretise.
"""

from __future__ import annotations

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices.qube_disk.params import DiskParams

__all__ = ["VARIANTS", "DiskDynamics", "FirstOrderDisk", "analytic_model"]

VARIANTS = ("exact", "first_order")


class DiskDynamics:
    """``J_total theta'' = k V - b theta' + tau_ext`` with ``k = kt / Rm``, ``b = kt km / Rm + D_disk``."""

    variant = "exact"

    def __init__(self, params: DiskParams) -> None:
        self.params = params
        self._inverse_inertia = 1.0 / params.J_total
        self._gain = params.motor_gain
        self._damping = params.damping

    def f(self, x: np.ndarray, u: np.ndarray, generalized_forces: np.ndarray) -> np.ndarray:
        """``[dtheta, theta'']``; ``u`` shape (1,) volts, ``generalized_forces`` shape (1,) N m."""
        rate = float(x[1])
        torque = self._gain * float(u[0]) - self._damping * rate + float(generalized_forces[0])
        return np.array([rate, torque * self._inverse_inertia])

    def linear(self) -> tuple[np.ndarray, np.ndarray]:
        """Continuous ``xdot = A x + B V``."""
        A = np.array([[0.0, 1.0], [0.0, -self._damping * self._inverse_inertia]])
        B = np.array([[0.0], [self._gain * self._inverse_inertia]])
        return A, B


class FirstOrderDisk:
    """``tau theta'' + theta' = K V`` (seed 003 eq. (8)); an external torque adds ``tau_ext / J_total``."""

    variant = "first_order"

    def __init__(self, params: DiskParams) -> None:
        self.params = params
        self.K, self.tau = params.K, params.tau
        self._inverse_inertia = 1.0 / params.J_total

    def f(self, x: np.ndarray, u: np.ndarray, generalized_forces: np.ndarray) -> np.ndarray:
        rate = float(x[1])
        acceleration = (self.K * float(u[0]) - rate) / self.tau + float(generalized_forces[0]) * self._inverse_inertia
        return np.array([rate, acceleration])

    def linear(self) -> tuple[np.ndarray, np.ndarray]:
        A = np.array([[0.0, 1.0], [0.0, -1.0 / self.tau]])
        B = np.array([[0.0], [self.K / self.tau]])
        return A, B


def analytic_model(params: DiskParams, variant: str = "exact") -> DiskDynamics | FirstOrderDisk:
    """The named variant (``exact`` or ``first_order``) for ``params``."""
    if variant == "exact":
        return DiskDynamics(params)
    if variant == "first_order":
        return FirstOrderDisk(params)
    raise ConfigError(f"qube_disk analytic model: unknown variant {variant!r}; expected one of: {', '.join(VARIANTS)}")
