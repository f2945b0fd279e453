"""Controller settings from ``--set ctrl.NAME=VALUE`` options, validated against a dataclass."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from furuta_bench.errors import ConfigError

__all__ = ["settings_from_options"]


def settings_from_options(defaults, options: Mapping[str, float], controller: str):
    """``defaults`` (a frozen dataclass) with ``options`` applied; unknown names raise ConfigError."""
    names = {f.name for f in dataclasses.fields(defaults)}
    unknown = sorted(set(options) - names)
    if unknown:
        raise ConfigError(
            f"controller {controller}: unknown option(s) {', '.join('ctrl.' + u for u in unknown)}; "
            f"options: {', '.join('ctrl.' + n for n in sorted(names))}"
        )
    try:
        return dataclasses.replace(defaults, **{k: float(v) for k, v in options.items()})
    except (TypeError, ValueError) as error:
        raise ConfigError(f"controller {controller}: {error}") from None
