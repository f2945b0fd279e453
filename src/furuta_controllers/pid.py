"""Cascade PID for the Furuta pendulum (seed 003 part A's structure, adapted).

Seed 003 balances its two-wheeled robot with a cascade: an inner loop keeps the body angle
upright, an outer loop moves the reference of the inner loop to control the position that
the inner loop alone cannot hold. On the Furuta pendulum the body angle is alpha and the
position is the arm angle theta::

    outer PID on the arm:     alpha_ref = -(kp_theta e + ki_theta int(e) + kd_theta de/dt),  e = theta - theta_ref
    inner PD on the pendulum: V = kp_alpha (alpha_ref - alpha) - kd_alpha dalpha

The derivatives are the measured velocities (no differentiation of encoder steps). The
integral is clamped (anti-windup) so that it can never ask for more than ``alpha_ref_limit``.
Default gains: when a gain is left at None it is taken from the LQR design on the prior model
(the cascade then equals LQR plus an integral in the linear range), so the defaults adapt to
the plant; every gain can be set with ``--set ctrl.NAME=VALUE``.
"""

from __future__ import annotations

import dataclasses

from furuta_bench.core.options import option
from furuta_bench.interfaces import ControllerContext, controller
from furuta_controllers._model import FURUTA, measured_state, upright_model
from furuta_controllers.lqr import LQRSettings, design_lqr

__all__ = ["CascadePIDSettings", "CascadePID", "pid"]


@dataclasses.dataclass(frozen=True)
class CascadePIDSettings:
    """Gains (SI: V/rad, V s/rad for the inner loop; rad/rad, rad s/rad, rad/(rad s) for the outer).

    A gain left at None is taken from the LQR design on the prior model (module docstring).
    """

    kp_alpha: float | None = option(None, "inner P gain on alpha, V/rad; none: from the LQR design")
    kd_alpha: float | None = option(None, "inner D gain on dalpha, V s/rad; none: from the LQR design")
    kp_theta: float | None = option(None, "outer P gain on the arm error, rad/rad; none: from the LQR design")
    kd_theta: float | None = option(None, "outer D gain on dtheta, rad s/rad; none: from the LQR design")
    ki_theta: float | None = option(None, "outer I gain on the arm error, rad/(rad s); none: kp_theta / 2 (integral time 2 s)")
    alpha_ref_limit: float = option(0.2, "largest pendulum-angle reference the outer loop may request, rad", low=0.0)


class CascadePID:
    """Inner PD on alpha, outer PID on theta; see the module docstring."""

    def __init__(self, context: ControllerContext, settings: CascadePIDSettings = CascadePIDSettings()) -> None:
        A, B = upright_model(context.prior, context.control_period)
        k1, k2, k3, k4 = design_lqr(A, B, LQRSettings(), context.control_period).K[:4]
        # u = -(k1 e + k2 alpha + k3 de + k4 dalpha) == kp_a (alpha_ref - alpha) - kd_a dalpha with
        # kp_a = k2, kd_a = k4, alpha_ref = -(k1 e + k3 de) / k2
        defaults = {"kp_alpha": k2, "kd_alpha": k4, "kp_theta": k1 / k2, "kd_theta": k3 / k2, "ki_theta": 0.5 * k1 / k2}
        self.settings = dataclasses.replace(settings, **{k: float(v) for k, v in defaults.items() if getattr(settings, k) is None})
        self._reference = context.reference
        self._period = context.control_period
        self.reset()

    def reset(self) -> None:
        self._integral = 0.0
        self._alpha_ref = 0.0

    def step(self, y, t: float) -> float:
        s = self.settings
        theta, alpha, dtheta, dalpha = measured_state(y).tolist()
        error = theta - self._reference(t)
        limit = s.alpha_ref_limit
        if s.ki_theta:
            bound = limit / abs(s.ki_theta)
            self._integral = min(max(self._integral + self._period * error, -bound), bound)
        alpha_ref = -(s.kp_theta * error + s.ki_theta * self._integral + s.kd_theta * dtheta)
        alpha_ref = min(max(alpha_ref, -limit), limit)
        self._alpha_ref = alpha_ref
        return s.kp_alpha * (alpha_ref - alpha) - s.kd_alpha * dalpha

    def internals(self) -> dict[str, float]:
        return {"alpha_ref": self._alpha_ref, "integral": self._integral}


@controller("pid", settings=CascadePIDSettings, supports=FURUTA)
def pid(context: ControllerContext, settings: CascadePIDSettings) -> CascadePID:
    """Cascade PID: outer PID on the arm angle, inner PD on the pendulum (gains from LQR by default)."""
    return CascadePID(context, settings)
