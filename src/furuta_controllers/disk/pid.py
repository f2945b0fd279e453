"""Ziegler-Nichols PID on the disk angle (seed 003 part A's tuning rule, applied to the disk).

Seed 003 tunes its NXT PID by Ziegler and Nichols' ultimate-gain rule::

    Kp = 0.6 Ku,   Ki = 1.2 Ku / Tu,   Kd = 3 Ku Tu / 40

On the disk this is our choice. The plant ``K / (s (tau s + 1))`` has no finite ultimate gain in
continuous time; sampled with a zero-order hold it has one, and it depends on the period
(measured on the QUBE disk prior: 84 / 8.5 / 1.0 V/rad at 1 / 10 / 100 ms). So the
ultimate-gain experiment is done in code, at the controller's own period: the proportional
gain at which the sampled closed loop ``x+ = (A_d - k B_d C) x`` reaches the unit circle
(:func:`ultimate_gain`), with ``Tu = 2 pi T / angle(z)`` of the critical pole pair.

Control law (derivative on the measured rate, so a reference step does not kick)::

    V = Kp e + Ki z - Kd dtheta,    e = r - theta,    z_{k+1} = z_k + T e_k

with conditional integration (anti-windup): ``z`` holds while the command is saturated and the
error would drive it further.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.optimize

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import option
from furuta_bench.interfaces import ControllerContext, Supports, controller
from furuta_controllers.disk._model import discrete_model

__all__ = ["UltimateGain", "ultimate_gain", "ziegler_nichols", "DiskPIDSettings", "DiskPID", "disk_pid"]


@dataclasses.dataclass(frozen=True)
class UltimateGain:
    """``Ku`` (V/rad) and ``Tu`` (s) of the sampled proportional loop, and the period it holds for."""

    Ku: float
    Tu: float
    period: float


def ultimate_gain(prior, period: float) -> UltimateGain:
    """The proportional gain at which the ZOH-sampled loop ``V = k (r - theta)`` becomes marginally stable."""
    A, B = discrete_model(prior, period)
    C = np.array([[1.0, 0.0]])

    def margin(k: float) -> float:
        return float(np.max(np.abs(np.linalg.eigvals(A - k * B @ C)))) - 1.0

    low, high = 1e-6, 1.0
    while margin(high) < 0.0:
        high *= 2.0
        if high > 1e9:
            raise ConfigError(f"disk_pid: no ultimate gain below 1e9 V/rad at T = {period:g} s")
    Ku = float(scipy.optimize.brentq(margin, low, high, xtol=1e-12, rtol=1e-12))
    poles = np.linalg.eigvals(A - Ku * B @ C)
    angle = float(np.max(np.abs(np.angle(poles))))
    if not angle > 0.0:
        raise ConfigError(f"disk_pid: the critical poles at T = {period:g} s are real; no oscillation period")
    return UltimateGain(Ku=Ku, Tu=2.0 * math.pi * period / angle, period=period)


def ziegler_nichols(ultimate: UltimateGain) -> tuple[float, float, float]:
    """``(Kp, Ki, Kd)`` by the rule seed 003 states (V/rad, V/(rad s), V s/rad)."""
    Ku, Tu = ultimate.Ku, ultimate.Tu
    return 0.6 * Ku, 1.2 * Ku / Tu, 3.0 * Ku * Tu / 40.0


@dataclasses.dataclass(frozen=True)
class DiskPIDSettings:
    """Gains left at None are taken from the Ziegler-Nichols rule at the control period."""

    kp: float | None = option(None, "proportional gain, V/rad; none: 0.6 Ku")
    ki: float | None = option(None, "integral gain, V/(rad s); none: 1.2 Ku / Tu")
    kd: float | None = option(None, "derivative gain on the measured rate, V s/rad; none: 3 Ku Tu / 40")


class DiskPID:
    """PID on the disk angle; ``y = [angle, rate]`` (the rate measured or filtered by the sensor)."""

    def __init__(self, context: ControllerContext, settings: DiskPIDSettings = DiskPIDSettings()) -> None:
        if not context.measured_velocities:
            raise ConfigError("disk_pid: needs a measured disk rate (sensor.velocity = 'filtered' or 'ideal')")
        self.ultimate = ultimate_gain(context.prior, context.control_period)
        rule = dict(zip(("kp", "ki", "kd"), ziegler_nichols(self.ultimate)))
        self.settings = dataclasses.replace(settings, **{k: v for k, v in rule.items() if getattr(settings, k) is None})
        self._period, self._reference, self._v_limit = context.control_period, context.reference, context.voltage_limit
        self.reset()

    def reset(self) -> None:
        self._integral = 0.0

    def step(self, y, t: float) -> float:
        s = self.settings
        error = float(self._reference(t)) - float(y[0])
        u = s.kp * error + s.ki * self._integral - s.kd * float(y[1])
        saturated = abs(u) >= self._v_limit and error * u > 0.0
        if not saturated:
            self._integral += self._period * error
        return u

    def internals(self) -> dict[str, float]:
        return {"integral": self._integral}


@controller("disk_pid", settings=DiskPIDSettings, supports=Supports(devices=("qube_disk",)))
def disk_pid(context: ControllerContext, settings: DiskPIDSettings) -> DiskPID:
    """Ziegler-Nichols PID from the ultimate gain at the control period (seed 003's rule)."""
    return DiskPID(context, settings)
