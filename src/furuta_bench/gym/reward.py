"""The environment's rewards: the spec sheet of the ``-v1`` ids (a change means a new version).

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
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from furuta_bench.devices.base import Device

__all__ = ["REWARDS", "make_reward"]

REWARDS = ("default", "quadratic_exp")
"""Names accepted by the environment's ``reward`` argument."""

FURUTA_STATE = ("theta", "alpha", "dtheta", "dalpha")
FURUTA_Q = (1.0, 1.0, 2e-2, 5e-3)
R_PER_VOLT2 = 4e-3
"""SimuRLacra's swing-up weights (next-wave-anchors E.1)."""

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


def make_reward(name: str, device: Device, voltage_limit: float) -> RewardFunction:
    """The reward function ``name`` (one of :data:`REWARDS`) for ``device`` and its amplifier's limit (V)."""
    return _default(device) if name == "default" else _quadratic_exp(device, voltage_limit)
