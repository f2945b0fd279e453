"""``--set KEY=VALUE`` arguments as a mapping: shared by the CLI and the studies' own commands."""

from __future__ import annotations

import math
from collections.abc import Sequence

from furuta_bench.core.errors import ConfigError

__all__ = ["parse_set_arguments"]


def parse_set_arguments(items: Sequence[str]) -> dict[str, float | str]:
    """``["mp=0.026", "sensor.velocity=ideal"]`` -> ``{"mp": 0.026, "sensor.velocity": "ideal"}``.

    Values are numbers where they parse as numbers, else strings (whoever uses the key checks it).
    """
    settings: dict[str, float | str] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key, text = key.strip(), text.strip()
        if not sep or not key or not text:
            raise ConfigError(f"--set {item!r}: expected key=value, e.g. --set mp=0.026")
        try:
            value: float | str = float(text)
        except ValueError:
            value = text
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"--set {item!r}: value must be finite")
        if key in settings:
            raise ConfigError(f"--set {key}: given twice")
        settings[key] = value
    return settings
