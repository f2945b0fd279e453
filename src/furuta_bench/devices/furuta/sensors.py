"""Sensors like the hardware's: quantised encoder angles, filtered-derivative velocities, noise.

``y = [theta, alpha, dtheta, dalpha]``: the angles are encoder readings (counts times the
resolution, plus optional Gaussian noise); the velocities are either the true ones
(``velocity = "ideal"``) or, like the Quanser software, the encoder angle passed through the
high-pass filter ``H(s) = wc s / (s + wc)`` (``velocity = "filtered"``, wc = 50 rad/s in
Quanser's QUBE labs), implemented as the backward difference of the angle followed by the
zero-order-hold equivalent of ``wc / (s + wc)``::

    v_k = a v_{k-1} + (1 - a) (angle_k - angle_{k-1}) / T,     a = exp(-wc T)

This is unbiased for a constant rate, which the ZOH discretisation of ``H`` itself is not
(it reads ``wc T / (1 - a)`` times the rate: 27 % high at T = 10 ms). With
``velocity = "none"`` the velocity entries are NaN: the controller must estimate them.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import Literal

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import check_declared_fields, option

__all__ = ["Velocity", "VELOCITY_MODES", "COUNTS_RANGE", "SensorSpec", "EncoderSensor", "Sensor"]


Velocity = Literal["filtered", "ideal", "none"]
"""How the velocity entries of ``y`` are made (see the module docstring)."""
VELOCITY_MODES = typing.get_args(Velocity)

COUNTS_RANGE = {"low": 0, "high": 10_000_000}
"""Encoder counts per revolution: 0 (no quantisation) up to a 10-million-count encoder."""


@dataclasses.dataclass(frozen=True)
class SensorSpec:
    """Measurement model of the Furuta plants (scenario ``sensor`` table, ``--set sensor.X``)."""

    arm_counts: int = option(2048, "encoder counts per revolution on the arm (0: no quantisation)", **COUNTS_RANGE)
    pendulum_counts: int = option(2048, "encoder counts per revolution on the pendulum (0: no quantisation)", **COUNTS_RANGE)
    velocity: Velocity = option("filtered", "velocity entries: filtered encoder differences, the true rates, or none (NaN)")
    velocity_cutoff: float = option(50.0, "cutoff wc of the velocity filter, rad/s", low=0.0, high=1e6, low_exclusive=True)
    angle_noise_std: float = option(0.0, "standard deviation of Gaussian noise added to both angles, rad", low=0.0, high=10.0)

    def __post_init__(self) -> None:
        check_declared_fields(self, "sensor.")

    @property
    def arm_resolution(self) -> float:
        """rad per count (0 when not quantised)."""
        return 2.0 * math.pi / self.arm_counts if self.arm_counts else 0.0

    @property
    def pendulum_resolution(self) -> float:
        return 2.0 * math.pi / self.pendulum_counts if self.pendulum_counts else 0.0


def _quantise(angle: float, resolution: float) -> float:
    return round(angle / resolution) * resolution if resolution else angle


class EncoderSensor:
    """Quantised, optionally noisy angles of the first ``n`` state entries, and their velocities.

    The state is ``[q_1..q_n, dq_1..dq_n]``; the measurement has the same layout. Any device
    whose sensors are encoders on its joints uses this (the Furuta plants, the inertia disk).
    """

    def __init__(
        self,
        resolutions: tuple[float, ...],
        *,
        velocity: str,
        velocity_cutoff: float,
        angle_noise_std: float,
        period: float,
        rng: np.random.Generator,
    ) -> None:
        if velocity not in VELOCITY_MODES:
            raise ConfigError(f"sensor.velocity: expected one of {', '.join(VELOCITY_MODES)}, got {velocity!r}")
        self._resolutions = tuple(float(r) for r in resolutions)
        self._n = len(self._resolutions)
        self._mode = velocity
        self._rng = rng
        self._noise = angle_noise_std
        self._a = math.exp(-velocity_cutoff * period)
        self._gain = (1.0 - self._a) / period
        self._previous = [0.0] * self._n
        self._velocity = [0.0] * self._n

    def reset(self, x0) -> None:
        """Start the filters at rest at the initial angles (as if the sensor had been on)."""
        self._previous = self._angles(x0, noise=False)
        self._velocity = [0.0] * self._n

    def _angles(self, x, noise: bool = True) -> list[float]:
        angles = [_quantise(float(x[i]), r) for i, r in enumerate(self._resolutions)]
        if noise and self._noise:
            draws = self._rng.normal(0.0, self._noise, self._n)
            for i in range(self._n):
                angles[i] += float(draws[i])
        return angles

    def measure(self, x) -> np.ndarray:
        """Measurement for true state ``x``; advances the velocity filters by one period.

        (Plain floats throughout: it runs every control tick, and numpy's per-call cost exceeds
        the arithmetic for a handful of entries; the numbers are those of the array form.)"""
        values = x.tolist() if type(x) is np.ndarray else [float(v) for v in x]
        angles = [round(value / r) * r if r else value for value, r in zip(values, self._resolutions)]
        n = self._n
        if self._noise:
            for i, draw in enumerate(self._rng.normal(0.0, self._noise, n).tolist()):
                angles[i] += draw
        if self._mode == "ideal":
            return np.array(angles + values[n : 2 * n])
        if self._mode == "none":
            return np.array(angles + [math.nan] * n)
        a, gain = self._a, self._gain
        velocity = self._velocity = [a * v + gain * (angle - previous) for v, angle, previous in zip(self._velocity, angles, self._previous)]
        self._previous = angles
        return np.array(angles + velocity)


class Sensor(EncoderSensor):
    """The Furuta plants' measurement chain: arm and pendulum encoders of a :class:`SensorSpec`."""

    def __init__(self, spec: SensorSpec, period: float, rng: np.random.Generator) -> None:
        self.spec = spec
        self.period = period
        super().__init__(
            (spec.arm_resolution, spec.pendulum_resolution),
            velocity=spec.velocity,
            velocity_cutoff=spec.velocity_cutoff,
            angle_noise_std=spec.angle_noise_std,
            period=period,
            rng=rng,
        )
