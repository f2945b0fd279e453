"""Grey-box fit of physical parameters from the same identification data.

The structure is the exact analytic model linearised about hanging; the masses and lengths
come from the prior (geometry one can measure), and the hard-to-measure ones are fitted by
output error: the damping ``Dr`` and ``Dp``, the cable stiffness ``K_cable`` and the motor's
back-EMF constant ``km`` (on log scales, so they stay positive). The result is a
:class:`~furuta_bench.devices.furuta.params.FurutaParams` that the plant and the controllers accept.

Identifiability: linear data only see the arm's *total* viscous damping
``Dr + eta Kg^2 kt km / Rm``, not how it splits between friction and back-EMF (a free fit of
both lands anywhere on that line; measured). By default ``km`` is therefore tied to ``kt``
(in SI units the back-EMF and torque constants of a DC motor are the same number), which
makes ``Dr`` identifiable; ``tie_km_to_kt=False`` fits ``km`` too and then only
``arm_damping_`` is meaningful.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.optimize

from furuta_bench.core.options import declared_bounds
from furuta_bench.devices.furuta.dynamics import HANGING, FurutaDynamics
from furuta_bench.devices.furuta.params import FurutaParams
from furuta_controllers.sysid.identify import check_data
from furuta_controllers.sysid.structured import simulate

__all__ = ["GreyBoxFit"]

FITTED = ("Dr", "Dp", "K_cable", "km")


@dataclasses.dataclass
class GreyBoxFit:
    """``fit(u, y)`` returns self with ``params_`` and ``values_`` (the fitted fields)."""

    prior: FurutaParams
    period: float = 0.01
    start: tuple[float, float, float, float] = (1e-4, 1e-5, 1e-4, 0.01)
    """Initial values of Dr, Dp, K_cable, km: generic small numbers, not the data sheet's."""
    tie_km_to_kt: bool = True

    def _names(self) -> tuple[str, ...]:
        return FITTED[:3] if self.tie_km_to_kt else FITTED

    def _params(self, log_values: np.ndarray) -> FurutaParams:
        values = dict(zip(self._names(), np.exp(log_values)))
        if self.tie_km_to_kt:
            values["km"] = self.prior.kt
        return self.prior.replace(values)

    def _log_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The fitted parameters' stated ranges (their declarations on :class:`FurutaParams`), in log space:
        the search never leaves the physical parameters the plant accepts."""
        stated = [declared_bounds(FurutaParams, name) for name in self._names()]
        low = [0.0 if bound is None else bound for bound, _ in stated]
        high = [np.inf if bound is None else bound for _, bound in stated]
        with np.errstate(divide="ignore"):
            return np.log(np.asarray(low, dtype=float)), np.log(np.asarray(high, dtype=float))

    def fit(self, u, y) -> GreyBoxFit:
        u, y = check_data(u, y)
        scale = np.std(y, axis=0) + 1e-12
        x0 = np.concatenate([y[0], [0.0, 0.0]])

        def residuals(log_values):
            A, B = FurutaDynamics(self._params(log_values)).linearize(HANGING)
            return ((simulate(A, B, u, self.period, x0) - y) / scale).ravel()

        # a few deterministic starts a decade apart (the damping pair has shallow valleys); best cost wins
        base = np.log(self.start[: len(self._names())])
        starts = [base, base + np.log(10.0), base - np.log(10.0)]
        bounds = self._log_bounds()
        starts = [np.clip(start, bounds[0] + 1e-9, bounds[1] - 1e-9) for start in starts]
        results = [scipy.optimize.least_squares(residuals, start, method="trf", bounds=bounds, max_nfev=300) for start in starts]
        result = min(results, key=lambda r: r.cost)
        self.params_ = self._params(result.x)
        self.values_ = {name: float(getattr(self.params_, name)) for name in FITTED}
        self.arm_damping_ = float(self.params_.Dr + self.params_.motor_damping)
        self.cost_ = float(result.cost)
        return self
