"""``gp_theta`` along the planner's horizon: the sequential mean rollout of seed 004 eq. (19), then
the variances and gradients of eq. (21) at all stage inputs from the same kernel rows.

The planner's stage inputs are ``z_i = (theta_hat(i), dtheta_hat(i), alpha_hat(i), dalpha_hat(i),
w(i))``, ``i = 0..H``. The last three are linear in the plan (known before the rollout); only the
arm state comes out of the rollout, one stage at a time (``theta_hat(i+1)`` needs ``mu(z_i)``).
So the kernel exponent ``-|z - Z_j|^2 / 2`` (length-scale units) is split into a part fixed by the
plan, computed for all stages in one product, and the arm part ``t1 a_j + t2 b_j + c t1^2 + d t2^2``.
Each stage then costs one small product (a 5-vector times a (5, m) matrix), one ``exp`` and one
dot with the weights; the rows ``k(z_i, Z)`` are kept, and the variances and both gradients at
all stages are one batched computation over them (``GaussianProcess.predict_with_gradients``'s
formulas). The exponent is summed before ``exp``, so nothing overflows; its rounding (~1e-16 of
``|z|^2``) moves the variance by < 1e-8 absolute on the shipped model (measured; the variance is a
small difference of large numbers, see ``regression``), harmless for a cost term.

``PriorHorizon`` gives the same interface for a model without a kernel (``eic``'s physics).
"""

from __future__ import annotations

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_controllers.gp.regression import GaussianProcess

__all__ = ["GPHorizon", "PriorHorizon", "horizon_for"]


class GPHorizon:
    """The rollout and the batched linearisation of one GP over ``horizon + 1`` stages.

    ``rollout`` must come before ``linearise`` (which reads the rows the rollout kept). Arrays are
    allocated once; the returned arrays are fresh.
    """

    has_variance = True

    def __init__(self, gp: GaussianProcess, horizon: int) -> None:
        if gp.input_dim != 5:
            raise ConfigError(f"gp_theta: expected 5 inputs (theta, dtheta, alpha, dalpha, ddalpha), got {gp.input_dim}")
        self.gp = gp
        stages = horizon + 1
        h = gp.hyperparameters
        inv_l = 1.0 / np.asarray(h.length_scales, dtype=float)
        self._inv_l2 = inv_l * inv_l
        scaled = gp.basis * inv_l  # (m, 5)
        m = scaled.shape[0]
        self._fixed_basis_t = np.ascontiguousarray(scaled[:, 2:].T)  # (3, m)
        self._fixed_inv_l = inv_l[2:]
        self._basis_norm = -0.5 * np.einsum("md,md->m", scaled, scaled)
        # per stage, exponent = rows @ (t1, t2, t1^2, t2^2, 1): the arm part (4 columns, fixed) + the plan's part
        self._rows = np.empty((stages, m, 5))
        self._rows[:, :, 0] = scaled[:, 0] * inv_l[0]
        self._rows[:, :, 1] = scaled[:, 1] * inv_l[1]
        self._rows[:, :, 2] = -0.5 * inv_l[0] ** 2
        self._rows[:, :, 3] = -0.5 * inv_l[1] ** 2
        self._arm = np.ones(5)
        self._kernel = np.empty((stages, m))
        # views made once: the loop indexes nothing (3 NumPy calls a stage, 3.6 us at best here)
        self._stage_views = list(zip(list(self._rows), list(self._kernel)))
        self._inputs = np.empty((stages, 5))
        self._weights = gp.weights
        self._basis = gp.basis
        self._s2 = float(h.signal_variance)

    def rollout(self, theta0, fixed: np.ndarray, dt: float) -> np.ndarray:
        """Arm states ``(H+2, 2)`` of eq. (19) from ``theta0`` with the plan's ``fixed`` (H+1, 3) = (alpha, dalpha, w)."""
        xs = fixed * self._fixed_inv_l
        self._rows[:, :, 4] = xs @ self._fixed_basis_t + self._basis_norm - 0.5 * np.einsum("ij,ij->i", xs, xs)[:, None]
        weights, arm, dot, exp = self._weights, self._arm, np.dot, np.exp
        t1, t2 = float(theta0[0]), float(theta0[1])
        positions, rates, means = [t1], [t2], []
        for rows, kernel in self._stage_views:
            arm[0] = t1
            arm[1] = t2
            arm[2] = t1 * t1
            arm[3] = t2 * t2
            dot(rows, arm, out=kernel)
            exp(kernel, out=kernel)
            mu = float(kernel.dot(weights))
            means.append(mu)
            t1, t2 = t1 + dt * t2, t2 + dt * mu
            positions.append(t1)
            rates.append(t2)
        thetas = np.array([positions, rates]).T
        self._means = np.array(means)
        inputs = self._inputs
        inputs[:, :2] = thetas[:-1]
        inputs[:, 2:] = fixed
        return thetas

    def linearise(self, variance_gradient: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """At the last rollout's stage inputs: mean gradients (H+1, 5), latent variances (H+1,), variance gradients or None."""
        K, x, means = self._kernel, self._inputs, self._means
        kw = K * self._weights
        d_mean = (kw @ self._basis - x * means[:, None]) * self._inv_l2
        rk = self.gp.factor_rows(K)
        var = np.maximum(self._s2 - np.einsum("ij,ij->i", rk, rk), 0.0)
        if not variance_gradient:
            return d_mean, var, None
        kak = K * self.gp.factor_back(rk)
        d_var = 2.0 * (x * kak.sum(1)[:, None] - kak @ self._basis) * self._inv_l2
        return d_mean, var, d_var


class PriorHorizon:
    """The same interface for a model with ``mean_at`` / ``predict_with_gradients`` and no variance (``eic``)."""

    has_variance = False

    def __init__(self, model, horizon: int) -> None:
        self.model = model
        self._inputs = np.empty((horizon + 1, 5))

    def rollout(self, theta0, fixed: np.ndarray, dt: float) -> np.ndarray:
        inputs = self._inputs
        inputs[:, 2:] = fixed
        t1, t2 = float(theta0[0]), float(theta0[1])
        thetas = np.empty((len(inputs) + 1, 2))
        thetas[0] = t1, t2
        for i, z in enumerate(inputs):
            z[0], z[1] = t1, t2
            t1, t2 = t1 + dt * t2, t2 + dt * self.model.mean_at(z)
            thetas[i + 1] = t1, t2
        return thetas

    def linearise(self, variance_gradient: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        _, var, d_mean, d_var = self.model.predict_with_gradients(self._inputs)
        return d_mean, var, d_var if variance_gradient else None


def horizon_for(model, horizon: int):
    """``GPHorizon`` for a ``GaussianProcess``, ``PriorHorizon`` for anything else with the GP's interface."""
    return GPHorizon(model, horizon) if isinstance(model, GaussianProcess) else PriorHorizon(model, horizon)
