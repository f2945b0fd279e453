"""The do-nothing baseline: 0 V always. Every metric of a real controller should beat it."""

from __future__ import annotations

import dataclasses

import numpy as np

from furuta_bench.interfaces import ControllerContext, Supports, controller

__all__ = ["ZeroSettings", "ZeroVoltage", "zero"]


@dataclasses.dataclass(frozen=True)
class ZeroSettings:
    """The zero controller takes no options (any ``ctrl.NAME`` is rejected)."""


class ZeroVoltage:
    """0 V on every input: a float for a one-input device, zeros of shape (n_inputs,) otherwise."""

    def __init__(self, n_inputs: int = 1) -> None:
        self._n_inputs = n_inputs

    def reset(self) -> None:
        pass

    def step(self, y, t: float) -> float | np.ndarray:
        return 0.0 if self._n_inputs == 1 else np.zeros(self._n_inputs)


@controller("zero", settings=ZeroSettings, supports=Supports(devices=None, tasks=("balance", "swingup")))
def zero(context: ControllerContext, settings: ZeroSettings) -> ZeroVoltage:
    """Always 0 V: the baseline every controller should beat (any device)."""
    return ZeroVoltage(context.n_inputs)
