"""One typed settings model: every ``KEY=VALUE`` a run takes, parsed once.

``--set`` on the command line, a sweep file's ``set`` table and grid, a robustness variation and
the Gymnasium environment's ``overrides`` all speak one language of keys, and all of them come
here (:func:`parse_settings`) to become one typed :class:`RunSettings`:

===================  ==========================================================================
key                  what it sets (each value checked against its declaration, in one place)
===================  ==========================================================================
``NAME``             a physical parameter of the true plant (its stated range:
                     :func:`furuta_bench.core.options.quantity` on the device's record)
``prior.NAME``       the same parameter in the controller's prior model
``sensor.X``         the device's sensor spec (``furuta_bench.devices.*.sensors``)
``actuator.X``       :class:`~furuta_bench.sim.scenarios.ActuatorSpec`
``success.X``        :class:`~furuta_bench.sim.scenarios.SuccessSpec`
``duration``, ...    the scenario's own fields (:data:`SCENARIO_KEYS`)
``arm_trip``, ...    a device watchdog's limit (its name)
``ctrl.X``           option ``X`` of the controller: checked against the controller's declared
                     settings (:func:`furuta_bench.core.options.settings_from_options`) by whoever
                     knows the controller; here only split off
===================  ==========================================================================

``furuta-bench list --settings SCENARIO`` (and the generated ``docs/settings.md``) prints every key with its type, range, default and
meaning, generated from the same declarations (:func:`describe_keys`).

The raw mapping stays the record (``metrics.json`` ``settings``; sweep tables): the typed
sections are what the run uses.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.frozen import FrozenMap
from furuta_bench.core.options import OptionInfo, coerce_declared, coerce_value, describe_settings

LEGACY_NAMES = {
    "theta_limit": "tracked_limit",
    "success.alpha_band": "success.balanced_band",
    "success.theta_error_band": "success.tracked_error_band",
    "success.theta_limit_tolerance": "success.tracked_limit_tolerance",
}
"""The names these keys had before they were named by role (theta and alpha are the Furuta plants' channel
names; every device has a tracked and a balanced channel). Still read, in ``--set``, scenario files
(:func:`furuta_bench.sim.scenarios.current_names`) and saved folders; never written. The spec hash is
computed under them (:meth:`furuta_bench.sim.scenarios.Scenario.spec_hash`), so the rename changed no run key."""

__all__ = [
    "LEGACY_NAMES",
    "SECTIONS",
    "SCENARIO_KEYS",
    "CONTROLLER_PREFIX",
    "RunSettings",
    "parse_settings",
    "controller_settings",
    "describe_keys",
    "recorded_settings",
]

CONTROLLER_PREFIX = "ctrl."
SECTIONS = ("prior", "sensor", "actuator", "success", "ctrl")
"""The dotted sections a key may start with."""
SCENARIO_KEYS = ("duration", "control_period", "tracked_limit", "physics_timestep", "simulator", "deadline")
"""Top-level keys that set the scenario itself: reserved, never taken for plant parameters."""
MAX_KEYS = 1000
"""More keys than this in one settings mapping is refused (no run has that many knobs)."""


@dataclasses.dataclass(frozen=True)
class RunSettings:
    """One run's settings by section, each value coerced to its declared type.

    ``raw`` is the mapping as given (the record); the sections are what it means.
    """

    raw: Mapping[str, object]
    true_params: Mapping[str, float]
    prior_params: Mapping[str, float]
    sensor: Mapping[str, object]
    actuator: Mapping[str, object]
    success: Mapping[str, object]
    scenario: Mapping[str, object]
    """Values of :data:`SCENARIO_KEYS` that were given."""
    watchdogs: Mapping[str, float]
    controller: Mapping[str, object]
    """``ctrl.X`` options by ``X`` (uncoerced: the controller's declaration checks them)."""

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            object.__setattr__(self, field.name, FrozenMap(getattr(self, field.name)))

    def apply(self, scenario):
        """``scenario`` with these settings (every value was checked when they were parsed)."""
        return dataclasses.replace(
            scenario,
            true_overrides={**scenario.true_overrides, **self.true_params},
            prior_overrides={**scenario.prior_overrides, **self.prior_params},
            sensor=dataclasses.replace(scenario.sensor, **self.sensor),
            actuator=dataclasses.replace(scenario.actuator, **self.actuator),
            success=dataclasses.replace(scenario.success, **self.success),
            watchdog_limits={**scenario.watchdog_limits, **self.watchdogs},
            **self.scenario,
        )


def _check_raw(values: object, where: str) -> dict[str, object]:
    """Keys are non-empty text, values are finite numbers, booleans or text (one line otherwise)."""
    if not isinstance(values, Mapping):
        raise ConfigError(f"{where}: expected a mapping of KEY to VALUE (e.g. {{'mp': 0.026}}), got {type(values).__name__}")
    if len(values) > MAX_KEYS:
        raise ConfigError(f"{where}: {len(values)} keys; at most {MAX_KEYS}")
    checked = {}
    for key, value in values.items():
        if not isinstance(key, str) or not key.strip() or key != key.strip():
            raise ConfigError(f"{where}: key {key!r}: expected a name such as mp, prior.mp, sensor.velocity or ctrl.horizon")
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"{where} {key}: value must be finite, got {value!r}")
        if not isinstance(value, (bool, int, float, str)):
            raise ConfigError(f"{where} {key}: expected a number, a boolean or text, got {type(value).__name__}")
        checked[key] = value
    return checked


def controller_settings(values: Mapping[str, object]) -> dict[str, object]:
    """The ``ctrl.X`` entries of a settings mapping, by ``X`` (the one split of the prefix)."""
    return {key.removeprefix(CONTROLLER_PREFIX): value for key, value in values.items() if key.startswith(CONTROLLER_PREFIX)}


def _number(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def parse_settings(values: Mapping[str, object], scenario, *, where: str = "--set") -> RunSettings:
    """Parse ``values`` against ``scenario`` (its device's parameters, sensor and watchdogs).

    Raises:
        ConfigError: one line naming ``where`` and the key: an unknown section, field or
            parameter, a value of the wrong type, out of its stated range.
    """
    raw = _check_raw(values, where)
    device = scenario.device
    renamed = {LEGACY_NAMES.get(key, key): value for key, value in raw.items()}
    watchdog_names = {w.name for w in device.watchdogs}
    sections: dict[str, dict[str, object]] = {
        name: {} for name in ("true", "prior", "sensor", "actuator", "success", "scenario", "watchdogs", "ctrl")
    }
    for key, value in renamed.items():
        head, dot, rest = key.partition(".")
        if dot and head in SECTIONS and rest:
            sections[head][rest] = value
        elif dot:
            raise ConfigError(f"{where} {key}: unknown section {head!r}; expected {', '.join(s + '.' for s in SECTIONS)}")
        elif key in SCENARIO_KEYS:
            sections["scenario"][key] = value
        elif key in watchdog_names:
            limit = _number(value, f"{where} {key}")
            if not limit > 0.0:
                raise ConfigError(f"{where} {key}: a watchdog limit must be > 0, got {value!r}")
            sections["watchdogs"][key] = limit
        else:
            sections["true"][key] = value
    typed = {
        "sensor": coerce_declared(scenario.sensor, sections["sensor"], f"{where} sensor."),
        "actuator": coerce_declared(scenario.actuator, sections["actuator"], f"{where} actuator."),
        "success": coerce_declared(scenario.success, sections["success"], f"{where} success."),
    }
    known = {f.name for f in dataclasses.fields(device.params)} - {"device"}
    for prefix, parameters, base in (("", sections["true"], scenario.true_overrides), ("prior.", sections["prior"], scenario.prior_overrides)):
        for key, value in parameters.items():
            if key not in known:
                try:
                    device.params.replace({key: value})
                except ConfigError as error:
                    raise ConfigError(f"{where} {prefix}{key}: {error}") from None
            parameters[key] = coerce_value(device.params, key, value, f"{where} {prefix}")
        try:
            device.params.replace({**base, **parameters})
        except ConfigError as error:
            raise ConfigError(f"{where}: {error}") from None
    for key, value in sections["scenario"].items():
        if key == "simulator" and not isinstance(value, str):  # its variants are the device's: the scenario checks them
            raise ConfigError(f"{where} simulator: expected mujoco, analytic or analytic:VARIANT, got {value!r}")
        sections["scenario"][key] = coerce_value(scenario, key, value, f"{where} ")
    return RunSettings(
        raw=raw,
        true_params=sections["true"],
        prior_params=sections["prior"],
        sensor={k: getattr(typed["sensor"], k) for k in sections["sensor"]},
        actuator={k: getattr(typed["actuator"], k) for k in sections["actuator"]},
        success={k: getattr(typed["success"], k) for k in sections["success"]},
        scenario=sections["scenario"],
        watchdogs=sections["watchdogs"],
        controller=sections["ctrl"],
    )


def describe_keys(scenario) -> list[tuple[str, OptionInfo]]:
    """Every settable key of ``scenario`` (without ``ctrl.``) with its declaration: ``(key, info)``."""
    device = scenario.device
    rows: list[tuple[str, OptionInfo]] = []
    for info in describe_settings(scenario):
        if info.name in SCENARIO_KEYS:
            rows.append((info.name, dataclasses.replace(info, default=getattr(scenario, info.name))))
    for watchdog in scenario.watchdogs():
        rows.append((watchdog.name, OptionInfo(watchdog.name, "float > 0", watchdog.limit, "watchdog limit (the episode stops when it trips)")))
    for section, spec in (("sensor", scenario.sensor), ("actuator", scenario.actuator), ("success", scenario.success)):
        rows.extend((f"{section}.{info.name}", info) for info in describe_settings(spec))
    for info in describe_settings(scenario.true_params()):
        rows.append((info.name, dataclasses.replace(info, doc=info.doc or f"physical parameter of {device.name}")))
    return rows


def recorded_settings(metrics: Mapping[str, object]) -> dict[str, object]:
    """A saved episode's settings as one ``--set`` mapping: ``metrics.json``'s ``settings`` (the
    scenario's keys) with its ``controller_options`` as ``ctrl.X`` (they win: they are what the
    controller was given)."""
    settings = {k: v for k, v in dict(metrics.get("settings") or {}).items() if not k.startswith(CONTROLLER_PREFIX)}
    settings.update({CONTROLLER_PREFIX + k: v for k, v in dict(metrics.get("controller_options") or {}).items()})
    return settings
