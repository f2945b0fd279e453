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

import numpy as np

from furuta_bench.core.errors import ConfigError

__all__ = ["VELOCITY_MODES", "SensorSpec", "validate_encoder_spec", "EncoderSensor", "Sensor"]

VELOCITY_MODES = ("filtered", "ideal", "none")


@dataclasses.dataclass(frozen=True)
class SensorSpec:
    """Measurement model.

    Attributes:
        arm_counts: encoder counts per revolution on the arm (0: no quantisation).
        pendulum_counts: encoder counts per revolution on the pendulum (0: no quantisation).
        velocity: ``filtered``, ``ideal`` or ``none`` (see the module docstring).
        velocity_cutoff: wc of the velocity filter, rad/s.
        angle_noise_std: standard deviation of Gaussian noise added to both angles, rad.
    """

    arm_counts: int = 2048
    pendulum_counts: int = 2048
    velocity: str = "filtered"
    velocity_cutoff: float = 50.0
    angle_noise_std: float = 0.0

    def __post_init__(self) -> None:
        validate_encoder_spec(self, ("arm_counts", "pendulum_counts"))

    @property
    def arm_resolution(self) -> float:
        """rad per count (0 when not quantised)."""
        return 2.0 * math.pi / self.arm_counts if self.arm_counts else 0.0

    @property
    def pendulum_resolution(self) -> float:
        return 2.0 * math.pi / self.pendulum_counts if self.pendulum_counts else 0.0


def validate_encoder_spec(spec, counts_fields: tuple[str, ...]) -> None:
    """ConfigError naming the field unless ``spec`` has whole counts >= 0 in ``counts_fields``, a
    known ``velocity`` mode, ``velocity_cutoff > 0`` and ``angle_noise_std >= 0`` (every encoder
    sensor spec: the Furuta plants', the inertia disk's)."""
    for name in ("velocity_cutoff", "angle_noise_std"):
        value = getattr(spec, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"sensor.{name}: expected a finite number, got {value!r}")
    for name in counts_fields:
        value = getattr(spec, name)
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ConfigError(f"sensor.{name}: expected a whole number of counts >= 0, got {value!r}")
    if spec.velocity not in VELOCITY_MODES:
        raise ConfigError(f"sensor.velocity: expected one of {', '.join(VELOCITY_MODES)}, got {spec.velocity!r}")
    if not spec.velocity_cutoff > 0.0:
        raise ConfigError(f"sensor.velocity_cutoff: must be > 0 rad/s, got {spec.velocity_cutoff!r}")
    if not spec.angle_noise_std >= 0.0:
        raise ConfigError(f"sensor.angle_noise_std: must be >= 0, got {spec.angle_noise_std!r}")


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
