"""Constrained linear MPC for the NXT (seed 003 part A, sec. D: MPC with a Kalman estimator).

The prediction model is the servo LQR's: the document's linear pitch/wheel model (Yamamoto 2009
eq. 3.32-3.34), ZOH at the control period, driven by the common voltage ``v`` of both motors,
augmented with the integral ``z_{k+1} = z_k + T (theta_k - theta_ref,k)`` the firmware keeps.
Condensed over ``N`` steps with the prediction matrices of :mod:`furuta_controllers.mpc.prediction`
and solved by the QP backends of :mod:`furuta_controllers.mpc.qp` (DAQP by default)::

    minimise  sum_{k=1..N-1} |s_k - r_k|^2_Q + |s_N - r_N|^2_P + sum_{k=0..N-1} R v_k^2
    subject to  -V_limit <= v_k <= V_limit

with ``s = [theta, psi, dtheta, dpsi, z]``, the document's weights sampled (``Q T``, ``R = 2 r T``
for the two motors), the previewed reference ``r_k = [theta_ref(t + kT), 0, dtheta_ref, 0, 0]``
and ``P`` from the DARE (so the unconstrained MPC is the discrete LQR, without the document's
0.85 factor). The yaw hold and the estimators are the servo LQR's. A failed solve applies the
servo LQR's command and is counted (``solver_failures``, ``fallback_steps``).
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import numpy as np
import scipy.linalg

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import option
from furuta_bench.interfaces import ControllerContext, controller
from furuta_controllers.mpc.prediction import state_prediction
from furuta_controllers.mpc.qp import make_qp
from furuta_controllers.nxt.model import NXT, prior_model, zoh
from furuta_controllers.nxt.servo_lqr import NXTServoLQR, ServoLQRSettings

__all__ = ["NXTMPCSettings", "NXTMPC", "nxt_mpc"]


@dataclasses.dataclass(frozen=True)
class NXTMPCSettings(ServoLQRSettings):
    """Options of ``nxt_mpc``: the servo LQR's (weights, estimator, yaw) plus the horizon and solver."""

    horizon: int = option(40, "prediction horizon N, control periods", low=1, high=400)
    solver: Literal["daqp", "osqp"] = option("daqp", "QP solver")


class NXTMPC(NXTServoLQR):
    """Condensed MPC on the common voltage; ``step`` returns ``[v_l, v_r]``."""

    def __init__(self, context: ControllerContext, settings: NXTMPCSettings = NXTMPCSettings()) -> None:
        super().__init__(context, settings)
        s = settings
        T = self.period
        N = s.horizon
        model = prior_model(context.prior)
        Ad4, bd4 = zoh(model.A1, model.b1, T)
        A = np.zeros((5, 5))
        A[:4, :4] = Ad4
        A[4, 0] = T
        A[4, 4] = 1.0
        b = np.zeros((5, 1))
        b[:4] = bd4
        w = np.zeros((5, 1))
        w[4, 0] = -T  # the reference's share of the integral
        Q = np.diag([s.q_theta, s.q_psi, s.q_dtheta, s.q_dpsi, s.q_integral]) * T
        R = np.array([[2.0 * s.r * T]])
        try:
            P = scipy.linalg.solve_discrete_are(A, b, Q, R)
        except (np.linalg.LinAlgError, ValueError) as error:
            raise ConfigError(f"nxt_mpc: terminal cost (DARE) failed: {error}") from None
        self._Phi, self._Gamma = state_prediction(A, b, N)
        _, self._Gamma_w = state_prediction(A, w, N)
        Q_bar = scipy.linalg.block_diag(*([Q] * (N - 1) + [P]))
        self._GQ = self._Gamma.T @ Q_bar
        H = self._GQ @ self._Gamma + np.kron(np.eye(N), R)
        H = 0.5 * (H + H.T)
        self._N = N
        self._bound = np.full(N, self.limit)
        self._qp = make_qp(s.solver, H, np.zeros((0, N)), -self._bound, self._bound, np.zeros(0), np.zeros(0))
        self._offsets = T * np.arange(N + 1)
        self._failures = 0
        self._fallbacks = 0

    def reset(self) -> None:
        super().reset()
        if hasattr(self, "_qp"):
            self._qp.reset()
        self._failures = 0
        self._fallbacks = 0
        self._last_failure = 0
        self._last_fallback = 0

    def _pitch_command(self, z_hat: np.ndarray, t: float, theta_ref: float, dtheta_ref: float) -> float:
        N, T = self._N, self.period
        preview = np.asarray(self.reference(t + self._offsets), dtype=float)  # theta_ref(t), ..., theta_ref(t + N T)
        s0 = np.array([z_hat[0], z_hat[1], z_hat[2], z_hat[3], self._z])
        target = np.zeros((N, 5))
        target[:, 0] = preview[1:]
        target[:, 2] = np.diff(preview) / T
        free = self._Phi @ s0 + self._Gamma_w @ preview[:N]
        f = self._GQ @ (free - target.ravel())
        result = self._qp.solve(f, -self._bound, self._bound)
        self._last_failure = self._last_fallback = 0
        if not result.ok:
            self._failures += 1
            self._fallbacks += 1
            self._last_failure = self._last_fallback = 1
            return self._lqr_command(z_hat, theta_ref, dtheta_ref)
        return float(result.z[0])

    def internals(self) -> dict[str, float]:
        out = super().internals()
        out["solver_failures"] = float(self._last_failure)
        out["fallback_steps"] = float(self._last_fallback)
        return out


@controller("nxt_mpc", settings=NXTMPCSettings, supports=NXT)
def nxt_mpc(context: ControllerContext, settings: NXTMPCSettings) -> NXTMPC:
    """Constrained MPC (DAQP) on the document's model with the Kalman filter (seed 003 sec. D)."""
    return NXTMPC(context, settings)
