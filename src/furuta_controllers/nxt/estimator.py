"""State estimation for the NXT from its encoders and gyro.

Measurement ``y = [theta_m_l, theta_m_r, gyro]``. ``theta_m = (theta_m_l + theta_m_r) / 2`` is
``theta - psi`` (the encoders turn with the body); the gyro reads ``dpsi + b`` with an unknown,
slowly varying bias ``b``. Yaw is ``phi = R / W (theta_m_r - theta_m_l)`` exactly (the pitch
cancels), its rate a filtered difference.

:class:`NXTKalman` (default) is a time-varying Kalman filter on the document's linear model
augmented with the bias, ``z = [theta, psi, dtheta, dpsi, b]``, driven by the common voltage:
the absolute pitch is observable from ``theta - psi`` and ``dpsi + b`` through gravity (the
observability matrix has full rank 5), so it recovers a robot started at 0.1 rad and a gyro
offset, which integrating the gyro cannot. :class:`GyroIntegrator` is the NXTway-GS firmware's
own estimate (Yamamoto 2009 sec. 7, the generated ``balance_control`` code): ``psi`` by
integrating ``gyro - offset`` with the offset a 0.999 low-pass of the gyro, ``dtheta`` by a
0.8 low-pass difference; it assumes the robot starts upright.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from furuta_controllers.nxt.model import NXTPriorModel, zoh

__all__ = ["KalmanSettings", "NXTKalman", "GyroIntegrator", "YawEstimator", "innovation", "mean_motor_angle"]


def mean_motor_angle(y: np.ndarray) -> float:
    """``(theta_m_l + theta_m_r) / 2 = theta - psi``, rad."""
    return 0.5 * (float(y[0]) + float(y[1]))


@dataclasses.dataclass(frozen=True)
class KalmanSettings:
    """Noise model of the filter (SI units)."""

    voltage_noise_std: float = 0.05
    """Process noise on the common motor voltage, V (PWM steps are 0.08 V; model error)."""
    acceleration_noise_std: float = 0.1
    """Process noise on both angular accelerations, rad/s^2 (unmodelled dynamics, contact)."""
    bias_walk: float = 0.003
    """Random walk of the gyro bias, rad/s per sqrt(s)."""
    encoder_std: float = math.radians(1.0) / math.sqrt(12.0)
    """Encoder noise, rad (one whole-degree count, uniform)."""
    gyro_std: float = math.radians(1.0) / math.sqrt(12.0) + 0.002
    """Gyro noise, rad/s (one whole deg/s count, uniform, plus noise)."""
    initial_psi_std: float = 0.2
    """Prior uncertainty of the initial pitch, rad."""
    initial_bias_std: float = 0.1
    """Prior uncertainty of the gyro bias, rad/s."""
    initial_rate_std: float = 0.01
    """Prior uncertainty of the initial rates, rad/s: the robot starts at rest, so the first gyro
    readings are bias (a looser prior lets the filter explain the unknown initial pitch by a
    bias; measured: a 0.5 rad/s bias excursion from a 0.1 rad start with 0.1 rad/s)."""
    freeze_after: float = 3.0
    """Seconds after which the gain is held (the covariance has converged; the update then costs
    two small products instead of a Riccati step)."""


_SCHEDULES: dict[bytes, tuple[tuple[np.ndarray, ...], np.ndarray]] = {}
"""Gain schedules already computed in this process: filter matrices -> (the gain of each tick up
to the freeze, the covariance then). Bounded by :data:`_SCHEDULE_LIMIT`."""
_SCHEDULE_LIMIT = 16


class NXTKalman:
    """Time-varying Kalman filter on ``z = [theta, psi, dtheta, dpsi, b]`` (predict, then correct).

    The covariance recursion, and so the gain of every tick, depends only on the filter's
    matrices, never on the measurements: the first episode computes the Riccati steps up to the
    freeze and remembers the gains; a later filter with the same matrices (the next episode)
    reads them instead of repeating the steps, with the same numbers (it does not keep ``P``
    current meanwhile; at the freeze ``P`` is the computed one again).
    """

    def __init__(self, model: NXTPriorModel, period: float, settings: KalmanSettings = KalmanSettings()) -> None:
        A = np.zeros((5, 5))
        A[:4, :4] = model.A1
        b = np.vstack([model.b1, [[0.0]]])
        self.Ad, Bd = zoh(A, b, period)
        self.Bd = Bd[:, 0]
        s = settings
        G_v = self.Bd[:, None]
        Q = (s.voltage_noise_std**2) * (G_v @ G_v.T)
        Q[2, 2] += (s.acceleration_noise_std**2) * period
        Q[3, 3] += (s.acceleration_noise_std**2) * period
        Q[4, 4] += (s.bias_walk**2) * period
        self.Q = Q
        self.C = np.array([[1.0, -1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0, 1.0]])
        self.Rn = np.diag([s.encoder_std**2, s.gyro_std**2])
        self.P0 = np.diag([1e-6, s.initial_psi_std**2, s.initial_rate_std**2, s.initial_rate_std**2, s.initial_bias_std**2])
        self._freeze_ticks = int(round(s.freeze_after / period))
        self._eye = np.eye(5)
        self._schedule_key = b"".join(np.ascontiguousarray(m, dtype=float).tobytes() for m in (self.Ad, self.Q, self.C, self.Rn, self.P0))
        self._schedule_key += self._freeze_ticks.to_bytes(8, "little", signed=True)
        self.reset()

    def reset(self) -> None:
        self.z = np.zeros(5)
        self.P = self.P0.copy()
        self._started = False
        self._ticks = 0
        self._gain: np.ndarray | None = None
        known = _SCHEDULES.get(self._schedule_key)
        self._schedule, self._frozen_P = known if known is not None else (None, None)
        self._gains: list[np.ndarray] = []  # this episode's computed gains, remembered at the freeze

    def update(self, y: np.ndarray, previous_voltage: float) -> np.ndarray:
        """Predict with the common voltage applied over the last period, correct with ``y``; returns ``z``
        (a new array each call)."""
        gain = self._gain
        if self._started:
            z = self.Ad @ self.z + self.Bd * previous_voltage
            if gain is None and self._schedule is None:
                self.P = self.Ad @ self.P @ self.Ad.T + self.Q
        else:
            z = self.z
            z[0] = mean_motor_angle(y)  # psi = 0 guess; the filter corrects it
            self._started = True
        measured = (mean_motor_angle(y), float(y[2]))
        if gain is None:
            gain = self._riccati_gain()
            self._ticks += 1
            if self._ticks >= self._freeze_ticks:
                self._freeze(gain)
        self.z = z + gain @ innovation(measured, z, self.C)
        return self.z

    def _riccati_gain(self) -> np.ndarray:
        """This tick's gain (correcting ``P``), or the remembered one of the same tick."""
        if self._schedule is not None:
            return self._schedule[self._ticks]
        CP = self.C @ self.P
        S = CP @ self.C.T + self.Rn
        gain = np.linalg.solve(S, CP).T
        keep = self._eye - gain @ self.C
        self.P = keep @ self.P @ keep.T + gain @ self.Rn @ gain.T  # Joseph form: stays symmetric PSD
        self._gains.append(gain)
        return gain

    def _freeze(self, gain: np.ndarray) -> None:
        self._gain = gain
        if self._schedule is not None:
            self.P = self._frozen_P.copy()
        elif len(_SCHEDULES) < _SCHEDULE_LIMIT:
            _SCHEDULES[self._schedule_key] = (tuple(self._gains), self.P.copy())
        self._gains = []


def innovation(measured: tuple[float, float], z: np.ndarray, C: np.ndarray) -> np.ndarray:
    """``measured - C z`` for ``C = [[1, -1, 0, 0, 0], [0, 0, 0, 1, 1]]``: ``[m_0 - (z_0 - z_1), m_1 - (z_3 + z_4)]``.

    In plain floats, bit for bit the matrix product's value: every product in ``C z`` is exact and
    adding an exact zero changes nothing, so in any summation order a nonzero row is the one
    rounding of ``z_0 - z_1`` (``z_3 + z_4``). A zero row (whose sign depends on BLAS's order)
    or a non-finite state goes through numpy itself."""
    z0, z1, z2, z3, z4 = z.tolist()
    row0, row1 = z0 - z1, z3 + z4
    if row0 != 0.0 and row1 != 0.0 and -math.inf < z0 + z1 + z2 + z3 + z4 < math.inf:
        return np.array([measured[0] - row0, measured[1] - row1])
    return np.array(measured) - C @ z


class GyroIntegrator:
    """The NXTway-GS firmware's estimate of ``[theta, psi, dtheta, dpsi]`` (starts upright)."""

    def __init__(self, period: float, offset_filter: float = 0.999, velocity_filter: float = 0.8) -> None:
        self.period = period
        self.offset_filter = offset_filter
        self.velocity_filter = velocity_filter
        self.reset()

    def reset(self) -> None:
        self._offset: float | None = None
        self._psi = 0.0
        self._theta_lp: float | None = None

    def update(self, y: np.ndarray, previous_voltage: float = 0.0) -> np.ndarray:
        gyro = float(y[2])
        if self._offset is None:
            self._offset = gyro  # the firmware calibrates the offset before it balances
        self._offset = self.offset_filter * self._offset + (1.0 - self.offset_filter) * gyro
        dpsi = gyro - self._offset
        self._psi += self.period * dpsi
        theta = mean_motor_angle(y) + self._psi
        previous = theta if self._theta_lp is None else self._theta_lp
        self._theta_lp = (1.0 - self.velocity_filter) * theta + self.velocity_filter * previous
        dtheta = (self._theta_lp - previous) / self.period
        return np.array([theta, self._psi, dtheta, dpsi, self._offset])


class YawEstimator:
    """``phi = R / W (theta_m_r - theta_m_l)`` and its rate by a first-order filtered difference."""

    def __init__(self, model: NXTPriorModel, period: float, cutoff: float = 50.0) -> None:
        self.ratio = model.radius / model.track
        self.period = period
        self._a = math.exp(-cutoff * period)
        self.reset()

    def reset(self) -> None:
        self._previous: float | None = None
        self._rate = 0.0

    def update(self, y: np.ndarray) -> tuple[float, float]:
        phi = self.ratio * (float(y[1]) - float(y[0]))
        if self._previous is not None:
            raw = (phi - self._previous) / self.period
            self._rate = self._a * self._rate + (1.0 - self._a) * raw
        self._previous = phi
        return phi, self._rate
