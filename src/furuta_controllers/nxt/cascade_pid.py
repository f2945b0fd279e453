"""Seed 003 part A's PID designs for the NXT: a single PID on the pitch, and the cascade.

Inner loop (both): PID on the pitch error ``e = psi - psi_ref`` (``v = Kp e + Ki int e + Kd dpsi``,
positive: leaning forward drives forward), tuned by Ziegler-Nichols from an ultimate-gain
experiment done in code (seed 003 sec. C: "set I and D gains at zero and then P is increased
until the output starts to oscillate"; ``Kp = 0.6 Ku``, ``Ki = 1.2 Ku / Tu``, ``Kd = 3 Ku Tu / 40``).
The experiment runs on the prior model (the document's linear model, ZOH at the control
period): ``Ku`` is the P gain at which a complex pair of the closed loop leaves the unit circle
(bisection), ``Tu`` the period of that pair. Measured on the preset at 4 ms: Ku = 939 V/rad,
Tu = 19.3 ms (a sampling limit: in continuous time P control on psi never oscillates), so
Kp = 563 V/rad, Ki = 58 271 V/(rad s), Kd = 1.36 V s/rad. The integral is frozen while the
command saturates (conditional integration), without which a push winds it up (measured: the
robot fell in ``nxt/impulse-v1``).

``nxt_single_pid``: the inner loop alone with ``psi_ref = 0``. It balances but leaves the wheel
angle uncontrolled, so the robot drives away: seed 003's reported failure (measured on the
MuJoCo robot from 0.1 rad: |psi| <= 0.024 rad, the wheels 10.9 rad = 43 cm away after 10 s).

``nxt_cascade_pid``: an outer loop on the wheel angle sets the pitch reference,
``psi_ref = -(kp_o (theta - theta_ref) + kd_o (dtheta - dtheta_ref))``, low-pass filtered
(``tau``) so that it stays slower than the inner loop. Ziegler-Nichols has nothing to measure
there: with the inner loop closed, outer P control oscillates undamped at every gain (a pair at
|lambda| = 1 for any K on the prior model), so the outer PD is placed on the inner loop's
steady lean ``theta'' = c psi_ref`` (``c`` from the same model, 149.6 rad/s^2 per rad):
``kp_o = w^2 / c``, ``kd_o = 2 zeta w / c``, ``w = 1.5 rad/s``, ``zeta = 1`` by default (our choice).
The estimator (Kalman filter by default) and the yaw hold are the servo LQR's.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import option
from furuta_bench.interfaces import ControllerContext, controller
from furuta_controllers.nxt.model import NXT, NXTPriorModel, prior_model, zoh
from furuta_controllers.nxt.servo_lqr import NXTServoLQR, ServoLQRSettings

__all__ = [
    "ultimate_gain",
    "ziegler_nichols",
    "steady_lean_gain",
    "CascadePIDSettings",
    "NXTPitchPID",
    "nxt_cascade_pid",
    "nxt_single_pid",
]


def ultimate_gain(model: NXTPriorModel, period: float, high: float = 1e4) -> tuple[float, float]:
    """``(Ku, Tu)`` of P control ``v = K psi`` on both motors, on the ZOH model at ``period``.

    Bisection for the smallest K at which an oscillatory closed-loop mode (a complex pair, or a
    negative real eigenvalue: period 2 T) reaches |lambda| = 1; the real drive-away pole (just
    above 1 for every K: P on psi leaves theta free) is not the oscillation the experiment looks for. ConfigError if no K up to ``high`` oscillates.
    """
    Ad, bd = zoh(model.A1, model.b1, period)
    pick = np.array([0.0, 1.0, 0.0, 0.0])

    def oscillation(K: float) -> tuple[float, float]:
        eigenvalues = np.linalg.eigvals(Ad + K * np.outer(bd[:, 0], pick))
        pair = eigenvalues[(np.abs(eigenvalues.imag) > 1e-9) | (eigenvalues.real < 0.0)]  # oscillatory modes
        if pair.size == 0:
            return 0.0, 0.0
        i = int(np.argmax(np.abs(pair)))
        return float(np.abs(pair[i])), float(abs(np.angle(pair[i])))

    if oscillation(high)[0] < 1.0:
        raise ConfigError(f"nxt PID: no sustained oscillation of P control on psi up to K = {high:g} V/rad")
    low = 0.0
    for _ in range(80):
        mid = 0.5 * (low + high)
        if oscillation(mid)[0] >= 1.0:
            high = mid
        else:
            low = mid
    angle = oscillation(high)[1]
    return high, 2.0 * math.pi * period / angle


def ziegler_nichols(Ku: float, Tu: float) -> tuple[float, float, float]:
    """Seed 003 sec. C: ``(Kp, Ki, Kd) = (0.6 Ku, 1.2 Ku / Tu, 3 Ku Tu / 40)``."""
    return 0.6 * Ku, 1.2 * Ku / Tu, 3.0 * Ku * Tu / 40.0


def steady_lean_gain(model: NXTPriorModel) -> float:
    """Wheel acceleration per radian of pitch the inner loop holds at rest, rad/s^2 per rad.

    With ``psi'' = psi' = dtheta = 0`` the model's pitch row fixes the voltage, its wheel row then
    gives ``theta'' = (A32 - b3 A42 / b4) psi`` (document's rows 3 and 4)."""
    A, b = model.A1, model.b1[:, 0]
    return float(A[2, 1] - b[2] * A[3, 1] / b[3])


@dataclasses.dataclass(frozen=True)
class CascadePIDSettings:
    """Options of ``nxt_cascade_pid`` / ``nxt_single_pid`` (``--set ctrl.NAME=VALUE``)."""

    outer_omega: float = option(1.5, "outer loop natural frequency, rad/s", low=0.0, low_exclusive=True)
    outer_zeta: float = option(1.0, "outer loop damping ratio", low=0.0)
    reference_filter: float = option(0.1, "time constant of the low-pass on psi_ref, s (0: none)", low=0.0)
    estimator: Literal["kalman", "document"] = option("kalman", "Kalman filter with gyro bias, or the firmware's gyro integration")
    q_phi: float = option(1.0, "yaw LQR: weight of the yaw angle", low=0.0)
    q_dphi: float = option(0.0, "yaw LQR: weight of the yaw rate", low=0.0)
    r_yaw: float = option(1.0, "yaw LQR: weight of the differential voltage", low=0.0, low_exclusive=True)


class NXTPitchPID(NXTServoLQR):
    """The ZN pitch PID, with (cascade) or without (single loop) the outer wheel-angle loop.

    Built on :class:`NXTServoLQR` for the estimator, the yaw hold and the PWM bookkeeping; its
    LQR gains are not used.
    """

    def __init__(self, context: ControllerContext, settings: CascadePIDSettings, *, outer: bool) -> None:
        base = ServoLQRSettings(estimator=settings.estimator, q_phi=settings.q_phi, q_dphi=settings.q_dphi, r_yaw=settings.r_yaw)
        super().__init__(context, base)
        self.pid_settings = settings
        model = prior_model(context.prior)
        self.Ku, self.Tu = ultimate_gain(model, self.period)
        self.Kp, self.Ki, self.Kd = ziegler_nichols(self.Ku, self.Tu)
        self.outer = outer
        c = steady_lean_gain(model)
        if not c > 0.0:
            raise ConfigError(f"nxt_cascade_pid: the prior model holds a lean with theta'' = {c:g} psi; expected > 0")
        self.kp_outer = settings.outer_omega**2 / c
        self.kd_outer = 2.0 * settings.outer_zeta * settings.outer_omega / c
        tau = settings.reference_filter
        self._blend = 1.0 - math.exp(-self.period / tau) if tau > 0.0 else 1.0

    def reset(self) -> None:
        super().reset()
        self._pitch_integral = 0.0
        self._psi_ref = 0.0

    def _pitch_command(self, z_hat: np.ndarray, t: float, theta_ref: float, dtheta_ref: float) -> float:
        if self.outer:
            raw = -(self.kp_outer * (float(z_hat[0]) - theta_ref) + self.kd_outer * (float(z_hat[2]) - dtheta_ref))
            self._psi_ref += self._blend * (raw - self._psi_ref)
        error = float(z_hat[1]) - self._psi_ref
        integral = self._pitch_integral + self.period * error
        v = self.Kp * error + self.Ki * integral + self.Kd * float(z_hat[3])
        if abs(v) < self.limit:  # conditional integration: no wind-up while saturated
            self._pitch_integral = integral
        return v

    def internals(self) -> dict[str, float]:
        out = super().internals()
        out["psi_ref"] = self._psi_ref
        return out


@controller("nxt_cascade_pid", settings=CascadePIDSettings, supports=NXT)
def nxt_cascade_pid(context: ControllerContext, settings: CascadePIDSettings) -> NXTPitchPID:
    """Seed 003's cascade: ZN pitch PID inside, wheel-angle PD outside, Kalman filter."""
    return NXTPitchPID(context, settings, outer=True)


@controller("nxt_single_pid", settings=CascadePIDSettings, supports=NXT)
def nxt_single_pid(context: ControllerContext, settings: CascadePIDSettings) -> NXTPitchPID:
    """Seed 003's single loop: the ZN pitch PID alone (balances, drives away)."""
    return NXTPitchPID(context, settings, outer=False)
