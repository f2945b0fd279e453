"""The do-nothing baseline: 0 V always. Every metric of a real controller should beat it."""

from __future__ import annotations

from furuta_bench.errors import ConfigError
from furuta_bench.interfaces import ControllerContext

__all__ = ["ZeroVoltage", "make_zero"]


class ZeroVoltage:
    def reset(self) -> None:
        pass

    def step(self, y, t: float) -> float:
        return 0.0


def make_zero(context: ControllerContext) -> ZeroVoltage:
    if context.options:
        raise ConfigError(f"controller zero takes no options (got {', '.join('ctrl.' + k for k in context.options)})")
    return ZeroVoltage()
