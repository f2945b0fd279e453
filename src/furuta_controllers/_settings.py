"""Controller settings from ``--set ctrl.NAME=VALUE`` options: re-exported from the judge's
public :mod:`furuta_bench.core.options` (typed coercion, bounds, one-line errors), so that older
imports of ``furuta_controllers._settings`` keep working."""

from __future__ import annotations

from furuta_bench.core.options import option, settings_from_options, validate_settings

__all__ = ["option", "settings_from_options", "validate_settings"]
