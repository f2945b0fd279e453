"""Seed 001's lifted (unconstrained) MPC and its two variants.

Outputs ``y = C x = [theta, alpha]`` of the ZOH-discretised upright model. With the lifted
prediction ``Y = E x_k + F rho`` (eq. (8)) and the cost ``(W - Y)' Q (W - Y) + rho' R rho``
(eq. (9)) the optimum is eq. (10)::

    rho* = (F' Q F + R)^-1 F' Q (W - E x_k),      u_k = [1 0 ... 0] rho*   (eq. (11))

``Q = I_N (x) diag(q1, q2)`` weights the arm and pendulum angles, ``R = r I``; the paper's
simulation settings are T = 0.02 s, N = 50, q1 = 1000, q2 = 5, R = I. ``W`` stacks the
arm reference over the horizon (preview) with alpha = 0. Being unconstrained, the law is a
fixed gain pair ``u = K_w W - K_x x`` computed once.

Variants:

``integral`` (eq. (18))
    The increment form ``u_k = v_k + u_{k-1}``: the model is augmented with the previous input,
    ``[x; u]+ = [A B; 0 1] [x; u] + [B; 1] v``, and the optimised variable is the increment
    ``v``; the weight ``R`` then penalises input *changes*. (Eq. (18) printed literally adds
    ``u_{k-1}`` to the output of eq. (10); the augmented model is what makes that consistent.)

``compensated`` (eq. (12)-(17))
    An input-equivalent disturbance ``d`` is estimated each period by least squares from the
    Euler model ``(x_k - x_{k-1}) / T = A_c x_{k-1} + H (u_{k-1} + d)`` (eq. (13)-(14), with
    ``H = B_c``), and the applied input is ``u = v - d_hat`` (eq. (12), (17)); ``v`` is the
    plain lifted MPC. (Eq. (13) evaluates ``A x`` at ``x(t_k)``; the Euler model it discretises
    needs ``x(t_{k-1})``, which is what we use.)

The law is a fixed gain pair, so no solver can fail; ``internals()`` still reports
``solver_failures`` and ``fallback_steps`` (the diagnostics every MPC gives): 1 for a period
whose input came out non-finite (a non-finite reference or disturbance estimate), in which
case the last applied voltage is held.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import option
from furuta_bench.devices.furuta.dynamics import UPRIGHT, FurutaDynamics
from furuta_bench.interfaces import ControllerContext, controller
from furuta_controllers._model import FURUTA, measured_state, upright_model
from furuta_controllers.mpc._common import MAX_HORIZON
from furuta_controllers.mpc.prediction import output_prediction

__all__ = ["LiftedMPCSettings", "LiftedMPC", "lifted_mpc", "lifted_mpc_integral", "lifted_mpc_compensated"]

VARIANTS = ("plain", "integral", "compensated")


@dataclasses.dataclass(frozen=True)
class LiftedMPCSettings:
    """Horizon and weights of eq. (9) (seed 001 sec. 4: N = 50, q1 = 1000, q2 = 5, R = I)."""

    horizon: int = option(50, "prediction horizon N, steps (seed 001: 50)", low=1, high=MAX_HORIZON)
    q1: float = option(1000.0, "weight of the arm angle theta (seed 001 sec. 4: 1000)", low=0.0)
    q2: float = option(5.0, "weight of the pendulum angle alpha (seed 001 sec. 4: 5)", low=0.0)
    r: float = option(1.0, "weight of the input (of its increment in the integral variant), 1/V^2", low=0.0, low_exclusive=True)


def lifted_gains(A: np.ndarray, B: np.ndarray, C: np.ndarray, settings: LiftedMPCSettings) -> tuple[np.ndarray, np.ndarray]:
    """``(K_w, K_x)`` with ``u = K_w W - K_x x`` from eq. (10)-(11)."""
    N = int(settings.horizon)
    if N < 1 or N != settings.horizon:
        raise ConfigError(f"lifted MPC: horizon must be a whole number >= 1, got {settings.horizon!r}")
    E, F = output_prediction(A, B, C, N)
    Q = np.kron(np.eye(N), np.diag([settings.q1, settings.q2]))
    R = settings.r * np.eye(N)
    first = np.linalg.solve(F.T @ Q @ F + R, F.T @ Q)[0]  # [1 0 ... 0] (F'QF + R)^-1 F'Q
    return first, first @ E


class LiftedMPC:
    def __init__(self, context: ControllerContext, settings: LiftedMPCSettings = LiftedMPCSettings(), variant: str = "plain") -> None:
        if variant not in VARIANTS:
            raise ConfigError(f"lifted MPC: unknown variant {variant!r}; expected one of {', '.join(VARIANTS)}")
        self.settings, self.variant = settings, variant
        T = context.control_period
        self._period, self._reference = T, context.reference
        self._v_limit = context.voltage_limit
        A, B = upright_model(context.prior, T)
        C = np.eye(2, 4)
        if variant == "integral":
            A = np.block([[A, B], [np.zeros((1, 4)), np.ones((1, 1))]])
            B = np.vstack([B, np.ones((1, 1))])
            C = np.hstack([C, np.zeros((2, 1))])
        self.K_w, self.K_x = lifted_gains(A, B, C, settings)
        N = int(settings.horizon)
        self._offsets = np.arange(1, N + 1) * T
        self._W = np.zeros(2 * N)
        if variant == "compensated":
            A_c, B_c = FurutaDynamics(context.prior).linearize(UPRIGHT, 0.0)
            self._A_c, self._B_c = A_c, B_c[:, 0]
            self._pinv_B = np.linalg.pinv(B_c)[0]
        self.reset()

    def reset(self) -> None:
        self._u_prev = 0.0
        self._x_prev: np.ndarray | None = None
        self._d_hat = 0.0
        self._failures = self._fallback = 0.0

    def _state(self, y) -> np.ndarray:
        return measured_state(y)

    def step(self, y, t: float) -> float:
        x = self._state(y)
        self._W[0::2] = self._reference(t + self._offsets)
        if self.variant == "integral":
            v = float(self.K_w @ self._W - self.K_x @ np.append(x, self._u_prev))
            u = self._u_prev + v
        else:
            u = float(self.K_w @ self._W - self.K_x @ x)
            if self.variant == "compensated":
                if self._x_prev is not None:
                    residual = (x - self._x_prev) / self._period - self._A_c @ self._x_prev - self._B_c * self._u_prev
                    self._d_hat = float(self._pinv_B @ residual)
                self._x_prev = x
                u -= self._d_hat
        # The law is a fixed gain (no solver can fail), but a non-finite input (a non-finite
        # reference or disturbance estimate) is caught the same way: hold the last voltage.
        self._failures = self._fallback = 0.0 if np.isfinite(u) else 1.0
        if self._fallback:
            u = self._u_prev
            self._d_hat = 0.0 if not np.isfinite(self._d_hat) else self._d_hat
        u_applied = min(max(u, -self._v_limit), self._v_limit)  # what the amplifier will apply
        self._u_prev = u_applied
        return u

    def internals(self) -> dict[str, float]:
        values = {"solver_failures": self._failures, "fallback_steps": self._fallback}
        if self.variant == "compensated":
            values["disturbance_estimate"] = self._d_hat
        return values


@controller("lifted_mpc", settings=LiftedMPCSettings, supports=FURUTA)
def lifted_mpc(context: ControllerContext, settings: LiftedMPCSettings) -> LiftedMPC:
    """Seed 001 lifted MPC, eq. (6)-(11) (T = 0.02, N = 50, q1 = 1000, q2 = 5, R = I)."""
    return LiftedMPC(context, settings, "plain")


@controller("lifted_mpc_integral", settings=LiftedMPCSettings, supports=FURUTA)
def lifted_mpc_integral(context: ControllerContext, settings: LiftedMPCSettings) -> LiftedMPC:
    """Seed 001 MPC with an integral component, eq. (18) (increment form)."""
    return LiftedMPC(context, settings, "integral")


@controller("lifted_mpc_compensated", settings=LiftedMPCSettings, supports=FURUTA)
def lifted_mpc_compensated(context: ControllerContext, settings: LiftedMPCSettings) -> LiftedMPC:
    """Seed 001 MPC with uncertainty compensation, eq. (12)-(17)."""
    return LiftedMPC(context, settings, "compensated")
