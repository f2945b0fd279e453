"""The NXT's measurement chain and actuator input model ([NXT] Tables 2-1/2-2, sec. 6.2).

Measurement ``y = [theta_m_l, theta_m_r, gyro]`` (:data:`MEASUREMENT_NAMES`):

- ``theta_m_l``, ``theta_m_r``: the motor encoders, the wheel angles *relative to the body*
  (``theta -/+ W phi / (2 R) - psi``), rad, quantised to whole counts (360 per revolution:
  whole degrees, the NXT's int32 ``deg``) and sampled at up to ``encoder_rate`` (1000/s).
- ``gyro``: the HiTechnic gyro's body pitch rate, rad/s, ``dpsi + offset + drift t + walk +
  noise``, quantised to whole deg/s (its uint16 output in deg/s) and sampled at up to
  ``gyro_rate`` (300/s). The document stresses that gyro offset and drift matter; all three
  are scenario settings (``sensor.gyro_offset`` ...), off by default.

Between samples each channel holds its last value (a zero-order hold at the sensor's rate,
counted in control ticks from the episode start). The encoders read the state's angles
(absolute: zero is the state's zero, not the power-on pose). The sensor factory of the device
API gets no parameters, so the track ratio ``W / 2R`` that splits theta and phi into the two
wheels is the preset's unless :class:`NXTSensor` is built with the true parameters. Randomness only through the episode's
generator.

Input model: the NXT drives its motors with an int8 PWM duty in whole percent: the controller's
voltage ``v`` becomes ``duty = trunc(clip(100 v / V_max, -100, 100))`` (the generated code's
``(int8_T)`` cast) and the motor sees ``duty / 100 * V_max`` with ``V_max = 1.089 V_B - 0.625``
([NXT] eq. 6.1): :func:`pwm_input_model`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import check_declared_fields, option
from furuta_bench.devices.nxt.params import PWM_FULL_SCALE, NXTParams

__all__ = ["MEASUREMENT_NAMES", "NXTSensorSpec", "NXTSensor", "make_nxt_sensor", "pwm_input_model", "pwm_duty"]

MEASUREMENT_NAMES = ("theta_m_l", "theta_m_r", "gyro")


@dataclasses.dataclass(frozen=True)
class NXTSensorSpec:
    """Sensor settings (scenario ``sensor`` table, ``--set sensor.X``); SI units."""

    encoder_counts: int = option(360, "counts per wheel revolution (360: whole degrees; 0: unquantised)", low=0, high=10_000_000)
    encoder_rate: float = option(1000.0, "largest encoder sample rate, 1/s ([NXT] Table 2-1: 1000)", low=0.0, high=1e6, low_exclusive=True)
    gyro_resolution: float = option(math.radians(1.0), "gyro quantum, rad/s (1 deg/s; 0: unquantised)", low=0.0, high=10.0)
    gyro_rate: float = option(300.0, "largest gyro sample rate, 1/s ([NXT] Table 2-1: 300)", low=0.0, high=1e6, low_exclusive=True)
    gyro_offset: float = option(0.0, "constant gyro bias, rad/s", low=-100.0, high=100.0)
    gyro_drift: float = option(0.0, "linear change of the gyro bias with time, rad/s per s", low=-100.0, high=100.0)
    gyro_bias_walk: float = option(0.0, "random-walk density of the gyro bias, rad/s per sqrt(s)", low=0.0, high=100.0)
    gyro_noise_std: float = option(0.0, "white noise on each gyro sample, rad/s", low=0.0, high=100.0)
    encoder_noise_counts: float = option(0.0, "standard deviation of noise on the encoders before quantisation, counts", low=0.0, high=1e6)

    def __post_init__(self) -> None:
        check_declared_fields(self, "sensor.")

    @property
    def encoder_resolution(self) -> float:
        """rad per encoder count (0 when unquantised)."""
        return 2.0 * math.pi / self.encoder_counts if self.encoder_counts else 0.0


class NXTSensor:
    """Encoders + gyro of one episode; ``measure`` is called once per control period.

    The spec's products are formed once here (the per-tick arithmetic then multiplies by them in
    the same order as the formulas above, so the numbers are unchanged) and ``measure`` works on
    plain floats: it runs every control tick."""

    def __init__(self, spec: NXTSensorSpec, period: float, rng: np.random.Generator, params: NXTParams) -> None:
        if not period > 0.0:
            raise ConfigError(f"NXT sensor: control period must be > 0, got {period!r}")
        self.spec = spec
        self.period = period
        self._rng = rng
        self._half_turn = params.W / (2.0 * params.R)
        self._turn_left, self._turn_right = -1.0 * self._half_turn, 1.0 * self._half_turn  # sign * W / 2R
        # A sensor whose interval is shorter than the period (by far more than rounding: 0.1 %)
        # is due at every tick; its clock need not be followed.
        self._encoder_every_tick = 1.0 / spec.encoder_rate <= 0.999 * period
        self._gyro_every_tick = 1.0 / spec.gyro_rate <= 0.999 * period
        self._eps = 1e-9 * period
        self._walking = spec.gyro_bias_walk > 0.0
        self._walk_step = spec.gyro_bias_walk * math.sqrt(period)
        self._encoder_noisy = spec.encoder_noise_counts > 0.0
        self._encoder_noise = spec.encoder_noise_counts * spec.encoder_resolution
        self._encoder_step = spec.encoder_resolution
        self._gyro_step = spec.gyro_resolution
        self.reset(np.zeros(6))

    def reset(self, x0: np.ndarray) -> None:
        self._tick = 0
        self._walk = 0.0
        self._next_encoder = 0.0
        self._next_gyro = 0.0
        self._held = [0.0, 0.0, 0.0]

    def measure(self, x: np.ndarray) -> np.ndarray:
        tick = self._tick
        t = tick * self.period
        due = t + self._eps  # a sample is due when its instant is at most this
        held = self._held
        if self._walking and tick > 0:
            self._walk += self._walk_step * float(self._rng.standard_normal())
        encoders = self._encoder_every_tick or due >= self._next_encoder
        gyro = self._gyro_every_tick or due >= self._next_gyro
        if encoders or gyro:
            values = x.tolist() if type(x) is np.ndarray else [float(v) for v in x]
        if encoders:
            theta, psi, phi = values[0], values[1], values[2]
            left = theta + self._turn_left * phi - psi
            right = theta + self._turn_right * phi - psi
            if self._encoder_noisy:
                left += self._encoder_noise * float(self._rng.standard_normal())
                right += self._encoder_noise * float(self._rng.standard_normal())
            step = self._encoder_step
            if step > 0.0:  # whole counts toward zero, as the register truncates
                left, right = math.trunc(left / step) * step, math.trunc(right / step) * step
            held[0], held[1] = left, right
            if not self._encoder_every_tick:
                self._next_encoder = _next_sample(t, self.spec.encoder_rate)
        if gyro:
            s = self.spec
            rate = values[4] + s.gyro_offset + s.gyro_drift * t + self._walk
            if s.gyro_noise_std > 0.0:
                rate += s.gyro_noise_std * float(self._rng.standard_normal())
            step = self._gyro_step
            held[2] = math.trunc(rate / step) * step if step > 0.0 else rate
            if not self._gyro_every_tick:
                self._next_gyro = _next_sample(t, s.gyro_rate)
        self._tick = tick + 1
        return np.array(held)


def _next_sample(t: float, rate: float) -> float:
    """The next instant of the sensor's own clock (``k / rate``) after a sample taken at ``t``.

    A sensor read at the first control tick at or after each instant of its clock samples at its
    rate on average (300/s read every 1 ms: gaps of 4, 3, 3 ms), and at every tick when the
    control period is longer than its interval."""
    return (math.floor(t * rate + 1e-9) + 1.0) / rate


def make_nxt_sensor(spec: NXTSensorSpec, period: float, rng: np.random.Generator, params: NXTParams | None = None) -> NXTSensor:
    """The device's sensor factory (``params`` default: the preset, for the track ``W / 2R``)."""
    from furuta_bench.devices.nxt.params import NXTWAY_GS

    return NXTSensor(spec, period, rng, params if params is not None else NXTWAY_GS)


def pwm_duty(u: np.ndarray, params: NXTParams) -> np.ndarray:
    """The int8 PWM duties (whole percent, -100..100) the NXT firmware would set for volts ``u``."""
    v_max = params.V_max
    duty = np.clip(PWM_FULL_SCALE * np.asarray(u, dtype=float) / v_max, -PWM_FULL_SCALE, PWM_FULL_SCALE)
    return np.trunc(duty)


def pwm_input_model(u: np.ndarray, params: NXTParams) -> np.ndarray:
    """Volts the motors see for commanded volts ``u``: PWM-quantised at the battery's ``V_max``.

    Plain floats per motor (the runner calls it every tick; numpy's per-call cost dominates for
    two values); the same numbers as ``pwm_duty(u) * V_max / 100``."""
    v_max = params.V_max
    scale, volts_per_step = PWM_FULL_SCALE / v_max, v_max / PWM_FULL_SCALE
    high = PWM_FULL_SCALE
    low = -high
    out = []
    for value in u.tolist() if type(u) is np.ndarray else np.asarray(u, dtype=float).tolist():
        duty = value * scale
        out.append(math.trunc(low if duty < low else high if duty > high else duty) * volts_per_step)  # min(max(duty, low), high)
    return np.array(out)
