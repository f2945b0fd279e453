"""The environment's rewards: part of the ids' spec sheet (a change means a new version).

Both read the *true* state after the step, ``x_{k+1}``, and the reference at its time
``(k+1) T``; the device says which channel is balanced (wrapped to [-pi, pi), 0 upright) and
which one tracks the reference (see :class:`~furuta_bench.devices.base.Device`).

``"default"`` (gym-brt's QubeSwingupEnv reward, BlueRiverTech/quanser-openai-driver,
next-wave-anchors E.1)::

    r = max(0, 1 - (0.8 |wrap(x_bal)| + 0.2 |x_track - ref|) / pi)      in [0, 1]

A device with only one of the two channels puts weight 1 on it (the disk: ``1 - |disk -
ref| / pi``). Upright and on target gives 1 per tick, hanging still about 0.2.

``"quadratic_exp"`` (SimuRLacra's ExpQuadrErrRewFcn, swing-up weights; famura/SimuRLacra
``quanser_qube.py``)::

    r = exp(-(e^T Q e + R |u|^2))      in (0, 1]

with ``e = x_{k+1} - x_goal`` (balanced channel wrapped, tracked channel minus ``ref``, all
else minus 0), ``u`` the commanded volts saturated to the voltage limit, ``Q = diag(1, 1, 2e-2, 5e-3)`` and
``R = 4e-3 / V^2`` for the Furuta layout ``[theta, alpha, dtheta, dalpha]``; other devices
weigh positions 1 and velocities 1e-2 (a velocity channel's unit ends in ``/s``).

``"alive"`` (the ``-v2`` balance ids' default; new with them, so no ``-v1`` id changes)::

    r = 1 - 0.5 min(1, (wrap(x_bal) / b)^2) - 0.3 (1 - exp(-((x_track - ref) / s)^2)) - 0.1 mean((u / V)^2)      in [0.1, 1]

with ``b`` the scenario's balance band (``success.balanced_band``, the ``-v2`` fall band), ``s =
max(0.5 rad, success.tracked_error_band)`` and ``u`` the commanded volts saturated to the limit
``V``. Why this shape:

- **alive, bounded, positive**: every step inside the band pays at least 0.1 and at most 1, as
  InvertedPendulum-v5 pays 1 per step alive and gym-brt's balance reward pays ``1 - (...)/pi``
  floored at 0. With the ``-v2`` termination at the band, falling forfeits every remaining
  step's reward, so holding the pendulum up is worth more than anything a fall can buy; and a
  spinning pendulum is paid nothing extra: outside the band the balance term is saturated (the
  v1 default pays a pendulum *passing* upright, which PPO learned to exploit by spinning it).
- **balance error**: normalised by the band, so 0.5 is lost at the band's edge on every device.
- **tracked error**: a bounded Gaussian well (never flat, unlike a clipped quadratic), its slope
  near 0 close to the balance term's (at 0.1 rad: 0.012 lost, against 0.010 for ``alpha =
  0.05`` rad on the QUBE), so the scenario's own tracking criterion
  (``tracked_error_band``, 0.1 rad on ``qube/balance-v1``) is worth learning; wide enough
  (0.5 rad) that a 45 deg reference step still has a slope to follow.
- **effort**: 0.1 at full saturation, small enough that a policy never prefers letting go to
  pushing; it prices bang-bang control.

A device without a balanced (tracked) channel drops that term (the floor rises by its weight).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from furuta_bench.devices.base import Device

__all__ = ["REWARDS", "make_reward"]

REWARDS = ("default", "quadratic_exp", "alive")
"""Names accepted by the environment's ``reward`` argument."""

FURUTA_STATE = ("theta", "alpha", "dtheta", "dalpha")
FURUTA_Q = (1.0, 1.0, 2e-2, 5e-3)
R_PER_VOLT2 = 4e-3
"""SimuRLacra's swing-up weights (next-wave-anchors E.1)."""
ALIVE_WEIGHTS = (0.5, 0.3, 0.1)
"""The ``"alive"`` reward's weights: balance error, tracked error, effort."""
ALIVE_TRACKED_SCALE = 0.5
"""The ``"alive"`` reward's smallest tracked-error scale ``s``, rad."""

RewardFunction = Callable[[np.ndarray, float, np.ndarray], float]
"""``reward(x_next, ref_next, volts_commanded) -> float``."""


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclasses.dataclass(frozen=True)
class _DefaultReward:
    """``1 - (w_b |balanced| + w_t |tracked - ref|) / pi``, floored at 0 (a picklable callable: envs are copied and sent to workers)."""

    balanced: int | None
    tracked: int | None
    w_balanced: float
    w_tracked: float

    def __call__(self, x: np.ndarray, ref: float, volts: np.ndarray) -> float:
        cost = 0.0
        if self.balanced is not None:
            cost += self.w_balanced * abs(_wrap(float(x[self.balanced])))
        if self.tracked is not None:
            cost += self.w_tracked * abs(float(x[self.tracked]) - ref)
        return max(0.0, 1.0 - cost / math.pi)


def _default(device: Device) -> RewardFunction:
    balanced, tracked = device.balanced_index, device.tracked_index
    return _DefaultReward(balanced, tracked, 0.8 if tracked is not None else 1.0, 0.2 if balanced is not None else 1.0)


@dataclasses.dataclass(frozen=True, eq=False)
class _QuadraticExpReward:
    """``exp(-(e' Q e + R u^2))`` on the wrapped, reference-relative state (picklable)."""

    q: np.ndarray
    balanced: int | None
    tracked: int | None
    voltage_limit: float

    def __call__(self, x: np.ndarray, ref: float, volts: np.ndarray) -> float:
        error = np.array(x, dtype=float)
        if self.balanced is not None:
            error[self.balanced] = _wrap(float(error[self.balanced]))
        if self.tracked is not None:
            error[self.tracked] -= ref
        u = np.clip(volts, -self.voltage_limit, self.voltage_limit)
        return math.exp(-(float(error @ (self.q * error)) + R_PER_VOLT2 * float(u @ u)))


def _quadratic_exp(device: Device, voltage_limit: float) -> RewardFunction:
    if device.state_names == FURUTA_STATE:
        q = np.array(FURUTA_Q)
    else:
        q = np.array([1e-2 if channel.unit.endswith("/s") else 1.0 for channel in device.state])
    return _QuadraticExpReward(q, device.balanced_index, device.tracked_index, voltage_limit)


@dataclasses.dataclass(frozen=True)
class _AliveReward:
    """``1 - w_b min(1, (bal/b)^2) - w_t (1 - exp(-((track - ref)/s)^2)) - w_u mean((u/V)^2)`` (picklable)."""

    balanced: int | None
    tracked: int | None
    band: float
    tracked_scale: float
    voltage_limit: float

    def __call__(self, x: np.ndarray, ref: float, volts: np.ndarray) -> float:
        w_balanced, w_tracked, w_effort = ALIVE_WEIGHTS
        reward = 1.0
        if self.balanced is not None:
            reward -= w_balanced * min(1.0, (_wrap(float(x[self.balanced])) / self.band) ** 2)
        if self.tracked is not None:
            reward -= w_tracked * (1.0 - math.exp(-(((float(x[self.tracked]) - ref) / self.tracked_scale) ** 2)))
        u = np.clip(np.asarray(volts, dtype=float), -self.voltage_limit, self.voltage_limit) / self.voltage_limit
        return reward - w_effort * float(np.mean(u * u))


def _alive(device: Device, voltage_limit: float, scenario) -> RewardFunction:
    if scenario is None:
        raise ValueError("the alive reward needs the scenario (its balance band and tracking tolerance)")
    success = scenario.success
    scale = max(ALIVE_TRACKED_SCALE, success.tracked_error_band or 0.0)
    return _AliveReward(device.balanced_index, device.tracked_index, success.balanced_band, scale, voltage_limit)


def make_reward(name: str, device: Device, voltage_limit: float, scenario=None) -> RewardFunction:
    """The reward function ``name`` (one of :data:`REWARDS`) for ``device`` and its amplifier's limit (V);
    ``"alive"`` also reads ``scenario`` (its success band and tracking tolerance)."""
    if name == "alive":
        return _alive(device, voltage_limit, scenario)
    return _default(device) if name == "default" else _quadratic_exp(device, voltage_limit)
