"""Scenarios: versioned, frozen descriptions of one benchmark episode, loaded from TOML data.

A scenario (``qube/balance-v1``) states the plant and its true parameters, the prior
parameters the controller is given (model mismatch is a scenario property), the initial state,
duration, control period, sensor and actuator specs, disturbances, the reference and the
success criteria. The built-in scenarios live in ``src/furuta_bench/sim/scenario_library/*.toml`` (one
file per plant, one table per scenario); a file of your own works the same way
(``--scenario my_scenarios.toml:name``). Errors name the file and the field.

A scenario's behaviour never changes under the same id: change it and bump the version.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib.resources
import json
import math
import pathlib
import tomllib
import typing
from collections.abc import Mapping
from typing import Literal

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.frozen import FrozenMap
from furuta_bench.core.options import check_declared_fields, coerce_declared, option, quantity
from furuta_bench.devices import Device, device_names, get_device
from furuta_bench.sim.references import make_reference
from furuta_bench.sim.settings import LEGACY_NAMES, SCENARIO_KEYS, parse_settings

__all__ = [
    "Disturbance",
    "ActuatorSpec",
    "SuccessSpec",
    "Scenario",
    "SIMULATORS",
    "DEADLINE_MODES",
    "LIMITS",
    "builtin_scenarios",
    "get_scenario",
    "load_scenario_file",
]

SIMULATORS = ("mujoco", "analytic", "analytic:VARIANT")
"""``simulator`` values: the MJCF model, or the device's analytic model (default or named variant)."""
Deadline = Literal["ideal", "hold"]
DEADLINE_MODES = typing.get_args(Deadline)
Task = Literal["balance", "swingup"]

LIMITS = {
    "duration": (1e-3, 3600.0),
    "control_period": (1e-4, 1.0),
    "physics_timestep": (1e-6, 0.01),
    "ticks": (1, 1_000_000),
    "delay_periods": (0, 1000),
}
"""Sane ranges of the scenario's numeric settings (inclusive); outside them a ConfigError says so."""


def current_names(data: Mapping[str, object]) -> dict[str, object]:
    """Scenario data (``Scenario.to_dict`` form, or a TOML scenario table) with the legacy key names of
    :data:`LEGACY_NAMES` replaced by the current ones."""
    data = dict(data)
    for old, new in LEGACY_NAMES.items():
        section, _, old_field = old.rpartition(".")
        new_field = new.rpartition(".")[2]
        table = data if not section else data.get(section)
        if isinstance(table, Mapping) and old_field in table:
            table = dict(table)
            value = table.pop(old_field)
            table.setdefault(new_field, value)
            if section:
                data[section] = table
            else:
                data = table
    return data


def _legacy_names(data: dict[str, object]) -> dict[str, object]:
    """The inverse of :func:`current_names`, for the spec hash."""
    for old, new in LEGACY_NAMES.items():
        section, _, old_field = old.rpartition(".")
        new_field = new.rpartition(".")[2]
        table = data if not section else data[section]
        table[old_field] = table.pop(new_field)
    return data


def _range(name: str, **extra):
    low, high = LIMITS[name]
    return {"low": low, "high": high, **extra}


@dataclasses.dataclass(frozen=True)
class Disturbance:
    """A rectangular pulse: a torque on a joint (N m) or a voltage added to the command (V)."""

    kind: str = quantity(doc="what is pushed: one of the device's disturbance kinds (qube: arm_torque, pendulum_torque, voltage)")
    time: float = quantity(low=0.0, high=LIMITS["duration"][1], doc="start of the pulse, s")
    duration: float = quantity(low=0.0, high=LIMITS["duration"][1], low_exclusive=True, doc="length of the pulse, s")
    magnitude: float = quantity(doc="height of the pulse: N m for a torque, V for a voltage (any finite number: divergence is detected)")

    def __post_init__(self) -> None:
        check_declared_fields(self, "disturbance.")

    def impulse(self) -> float:
        """Integral of the pulse (N m s or V s)."""
        return self.magnitude * self.duration


@dataclasses.dataclass(frozen=True)
class ActuatorSpec:
    """Amplifier: voltage limit (None: the plant's ``V_max``) and a delay of whole control periods."""

    voltage_limit: float | None = option(
        None, "voltage limit of the amplifier, V (none: the plant's V_max; never above it)", low=0.0, high=1000.0, low_exclusive=True
    )
    delay_periods: int = option(0, "delay of the command, whole control periods", **_range("delay_periods"))

    def __post_init__(self) -> None:
        check_declared_fields(self, "actuator.")


@dataclasses.dataclass(frozen=True)
class SuccessSpec:
    """When an episode counts as a success (all given criteria must hold, and no fault).

    For balance scenarios ``upright_by = 0``; for swing-up it is the deadline to reach upright.
    ``level_band_fraction`` is seed 003's 2 % criterion. A criterion that cannot be evaluated (a
    deadline after the episode's end, a window longer than the episode, no level change) counts
    as not met.
    """

    balanced_band: float = option(
        0.35, "|balanced channel| (wrapped, from upright) must stay below this from upright_by to the end, rad", low=0.0, high=10.0
    )
    upright_by: float = option(0.0, "see balanced_band, s", low=0.0, high=LIMITS["duration"][1])
    tracked_error_band: float | None = option(
        None, "|tracked - reference| must be below this over the last final_window, rad (none: not checked)", low=0.0, high=100.0
    )
    final_window: float = option(1.0, "see tracked_error_band, s", low=0.0, high=LIMITS["duration"][1])
    tracked_limit_tolerance: float = option(
        0.02, "the tracked channel may exceed the scenario tracked_limit by at most this, rad", low=0.0, high=100.0
    )
    level_band_fraction: float | None = option(
        None,
        "after each level change of a piecewise-constant reference, come within this fraction of the change and stay (none: not checked)",
        low=0.0,
        high=1.0,
    )

    def __post_init__(self) -> None:
        check_declared_fields(self, "success.")


@dataclasses.dataclass(frozen=True)
class Scenario:
    """One benchmark episode, fully described by data (frozen and hashable: every mapping is a FrozenMap)."""

    id: str
    plant: str
    """The device's name (``qube``, ``srv02``, ...)."""
    description: str
    duration: float = quantity(**_range("duration"), doc="episode length, s (a whole number of control periods)")
    control_period: float = quantity(**_range("control_period"), doc="seconds between controller steps")
    initial_state: tuple[float, ...]
    """In the device's state layout (``[theta, alpha, dtheta, dalpha]`` for the Furuta plants)."""
    true_overrides: Mapping[str, float]
    prior_overrides: Mapping[str, float]
    reference_spec: Mapping[str, object]
    sensor: object
    """The device's sensor specification (for the Furuta plants a :class:`~furuta_bench.devices.furuta.sensors.SensorSpec`)."""
    actuator: ActuatorSpec = ActuatorSpec()
    disturbances: tuple[Disturbance, ...] = ()
    success: SuccessSpec = SuccessSpec()
    tracked_limit: float | None = quantity(
        default=None, low=0.0, high=100.0, low_exclusive=True, doc="|tracked channel| the controller should respect, rad"
    )
    """Constraint |tracked channel| <= tracked_limit that the controller should respect (rad)."""
    watchdog_limits: Mapping[str, float] = dataclasses.field(default_factory=FrozenMap)
    """Device watchdog name -> limit; a watchdog not named here keeps the device's limit."""
    physics_timestep: float | None = quantity(default=None, **_range("physics_timestep"), doc="physics step, s (none: the model's)")
    """None: the MJCF model's step (1 ms)."""
    simulator: str = quantity(default="mujoco", doc="mujoco, analytic or analytic:VARIANT (the device's analytic model, RK4)")
    """``mujoco`` or ``analytic`` / ``analytic:VARIANT`` (the device's analytic model, RK4 at the physics step)."""
    deadline: Deadline = quantity(default="ideal", doc="ideal: compute time never reaches the plant; hold: a late step holds the previous command")
    """``ideal``: compute time never reaches the plant (bit-identical on any machine); ``hold``: a late
    ``step`` leaves the previous voltage on for the periods it overran (machine-dependent)."""
    task: Task = quantity(default="balance", doc="what the controller must do: balance or swingup")
    """What the controller must do (:data:`furuta_bench.interfaces.TASKS`): ``balance`` or ``swingup``.
    It changes nothing in the episode; it tells the judge which controllers attempt it."""

    def __post_init__(self) -> None:
        where = f"scenario {self.id}"
        for name in ("true_overrides", "prior_overrides", "reference_spec", "watchdog_limits"):
            object.__setattr__(self, name, FrozenMap(getattr(self, name)))
        object.__setattr__(self, "initial_state", tuple(self.initial_state))
        object.__setattr__(self, "disturbances", tuple(self.disturbances))
        device = self.device
        check_declared_fields(self, f"{where}: ")
        if len(self.initial_state) != device.n_state or not all(math.isfinite(v) for v in self.initial_state):
            raise ConfigError(
                f"{where}: initial_state needs {device.n_state} finite numbers ({', '.join(device.state_names)}), got {self.initial_state!r}"
            )
        for name, limit in self.watchdog_limits.items():
            device.watchdog(name)
            if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not limit > 0.0:
                raise ConfigError(f"{where}: {name} must be > 0, got {limit!r}")
        ratio = self.duration / self.control_period
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
            raise ConfigError(f"{where}: duration {self.duration:g} s is not a whole number of control periods ({self.control_period:g} s)")
        low, high = LIMITS["ticks"]
        if not low <= round(ratio) <= high:
            raise ConfigError(f"{where}: duration / control_period = {ratio:.0f} ticks; expected {low} to {high:,}")
        if not isinstance(self.sensor, type(device.sensor_spec)):
            raise ConfigError(f"{where}: sensor: expected a {type(device.sensor_spec).__name__} for {device.name}")
        kinds = device.disturbance_kinds()
        for d in self.disturbances:
            if d.kind not in kinds:
                raise ConfigError(f"{where}: disturbance.kind: expected one of {', '.join(kinds)}, got {d.kind!r}")
        _check_simulator(self.simulator, device, where)
        self.true_params()  # validate both parameter sets now, not mid-run
        self.prior_params()
        self.reference()

    @property
    def device(self) -> Device:
        """The device record of this scenario's plant."""
        return get_device(self.plant)

    @property
    def version(self) -> int:
        return int(self.id.rsplit("-v", 1)[1]) if "-v" in self.id else 0

    def true_params(self):
        """Parameters of the simulated plant (preset + this scenario's true overrides)."""
        return self.device.params.replace(self.true_overrides)

    def prior_params(self):
        """Parameters the controller is told (preset + this scenario's prior overrides)."""
        return self.device.params.replace(self.prior_overrides)

    def voltage_limit(self) -> float:
        """The limit the amplifier enforces: the actuator spec's, never above the plant's own."""
        v_max = self.device.voltage_limit(self.true_params())
        return min(self.actuator.voltage_limit, v_max) if self.actuator.voltage_limit is not None else v_max

    def watchdogs(self) -> tuple:
        """The device's watchdogs with this scenario's limits."""
        return tuple(
            dataclasses.replace(w, limit=float(self.watchdog_limits[w.name])) if w.name in self.watchdog_limits else w for w in self.device.watchdogs
        )

    @property
    def arm_trip(self) -> float | None:
        """The Furuta arm watchdog's limit (rad), or None for a device without one."""
        return next((w.limit for w in self.watchdogs() if w.name == "arm_trip"), None)

    def reference(self):
        return make_reference(self.reference_spec, where=f"scenario {self.id}: reference")

    def reserved_keys(self) -> tuple[str, ...]:
        """Top-level ``--set`` names that set the scenario, never a plant parameter."""
        return (*SCENARIO_KEYS, *(w.name for w in self.device.watchdogs))

    def with_settings(self, settings: Mapping[str, object], *, where: str = "--set") -> Scenario:
        """Apply ``--set`` style settings (the keys of :mod:`furuta_bench.sim.settings`).

        ``KEY`` changes the true plant only; ``prior.KEY`` the controller's prior; ``sensor.X``,
        ``actuator.X``, ``success.X`` those specs; the scenario's own fields and the device's
        watchdog names (``arm_trip``) are reserved, never taken for plant parameters. ``ctrl.X``
        keys are not applied here (they go to the controller).
        """
        return parse_settings(settings, self, where=where).apply(self)

    def to_dict(self) -> dict:
        """Plain data (JSON-ready) that fully describes the scenario."""
        data = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        for name in ("true_overrides", "prior_overrides", "reference_spec", "watchdog_limits"):
            data[name] = getattr(self, name).to_dict()
        for name in ("sensor", "actuator", "success"):
            data[name] = dataclasses.asdict(getattr(self, name))
        data["disturbances"] = [dataclasses.asdict(d) for d in self.disturbances]
        data["initial_state"] = list(self.initial_state)
        return data

    def spec_hash(self) -> str:
        """sha256 of the scenario's data (with the resolved parameters), for result keys."""
        data = _legacy_names(self.to_dict())  # under the names keys were first made with: a rename changes no key
        del data["task"]  # metadata for choosing controllers: it changes no result, so no result key
        data["true_params"] = self.true_params().as_dict()
        data["prior_params"] = self.prior_params().as_dict()
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def _check_simulator(simulator: str, device: Device, where: str) -> None:
    kind, _, variant = simulator.partition(":") if isinstance(simulator, str) else ("", "", "")
    if kind == "mujoco" and not variant:
        return
    if kind == "analytic":
        if device.analytic is None:
            raise ConfigError(f"{where}: simulator: {device.name} has no analytic model (use mujoco)")
        if not variant or variant in device.analytic_variants:
            return
        raise ConfigError(
            f"{where}: simulator: unknown analytic model {variant!r} for {device.name}; expected one of: "
            + ", ".join(f"analytic:{v}" for v in device.analytic_variants)
        )
    raise ConfigError(f"{where}: simulator: expected one of {', '.join(SIMULATORS)}, got {simulator!r}")


# --- loading from TOML --------------------------------------------------------------------------
_TOP_KEYS = {
    "description",
    "duration",
    "control_period",
    "initial_state",
    "true_params",
    "prior_params",
    "reference",
    "sensor",
    "actuator",
    "disturbances",
    "success",
    "tracked_limit",
    "physics_timestep",
    "simulator",
    "deadline",
    "task",
}


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def _angles_table(table: Mapping[str, object], where: str) -> dict[str, float]:
    """``{alpha_deg = 10}`` -> ``{"alpha": 0.1745...}``; other keys as numbers."""
    out = {}
    for key, value in table.items():
        number = _number(value, f"{where}.{key}")
        if key.endswith("_deg"):
            out[key[:-4]] = math.radians(number)
        else:
            out[key] = number
    return out


def _spec(defaults, table, where: str):
    """``defaults`` (a declared spec) with a TOML table applied; ``NAME_deg`` keys are degrees."""
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where}: expected a table")
    values = {}
    for key, value in table.items():
        if key.endswith("_deg"):
            values[key[:-4]] = math.radians(_number(value, f"{where}.{key}"))
        else:
            values[key] = value
    return coerce_declared(defaults, values, f"{where}.")


def _parse_scenario(scenario_id: str, plant: str, table: Mapping[str, object], where: str) -> Scenario:
    table = current_names(table)
    device = get_device(plant)
    watchdog_names = {w.name for w in device.watchdogs}
    known = _TOP_KEYS | watchdog_names
    unknown = set(table) - known
    if unknown:
        raise ConfigError(f"{where}: unknown field(s) {', '.join(sorted(unknown))} (fields: {', '.join(sorted(known))})")
    for required in ("duration", "control_period", "initial_state"):
        if required not in table:
            raise ConfigError(f"{where}.{required}: missing")
    if not isinstance(table["initial_state"], Mapping):
        raise ConfigError(f"{where}.initial_state: expected a table with {', '.join(device.state_names)} (or *_deg)")
    state = _angles_table(table["initial_state"], f"{where}.initial_state")
    disturbances = table.get("disturbances", [])
    if not isinstance(disturbances, list):
        raise ConfigError(f"{where}.disturbances: expected an array of tables ([[...disturbances]])")
    parsed_disturbances = []
    for i, d in enumerate(disturbances):
        if not isinstance(d, Mapping) or not isinstance(d.get("kind"), str):
            raise ConfigError(f"{where}.disturbances[{i}]: expected a table with kind, time, duration, magnitude")
        missing = [k for k in ("time", "duration", "magnitude") if k not in d and f"{k}_deg" not in d]
        if missing:
            raise ConfigError(f"{where}.disturbances[{i}].{missing[0]}: missing (a disturbance needs kind, time, duration, magnitude)")
        parsed_disturbances.append(_spec(Disturbance(d["kind"], 0.0, 1.0, 0.0), d, f"{where}.disturbances[{i}]"))
    reference = table.get("reference", {"kind": "constant", "value": 0.0})
    if not isinstance(reference, Mapping):
        raise ConfigError(f"{where}.reference: expected a table")
    for key in ("true_params", "prior_params"):
        if not isinstance(table.get(key, {}), Mapping):
            raise ConfigError(f"{where}.{key}: expected a table of parameter overrides")
    simulator = table.get("simulator", "mujoco")
    if not isinstance(simulator, str):
        raise ConfigError(f"{where}.simulator: expected one of {', '.join(SIMULATORS)}, got {simulator!r}")
    try:
        return Scenario(
            id=scenario_id,
            plant=plant,
            description=str(table.get("description", "")),
            duration=_number(table["duration"], f"{where}.duration"),
            control_period=_number(table["control_period"], f"{where}.control_period"),
            initial_state=device.initial_state(state),
            true_overrides=_angles_table(table.get("true_params", {}), f"{where}.true_params"),
            prior_overrides=_angles_table(table.get("prior_params", {}), f"{where}.prior_params"),
            reference_spec=dict(reference),
            sensor=_spec(device.sensor_spec, table.get("sensor", {}), f"{where}.sensor"),
            actuator=_spec(ActuatorSpec(), table.get("actuator", {}), f"{where}.actuator"),
            disturbances=tuple(parsed_disturbances),
            success=_spec(SuccessSpec(), table.get("success", {}), f"{where}.success"),
            tracked_limit=_number(table["tracked_limit"], f"{where}.tracked_limit") if "tracked_limit" in table else None,
            watchdog_limits={name: _number(table[name], f"{where}.{name}") for name in sorted(watchdog_names) if name in table},
            physics_timestep=_number(table["physics_timestep"], f"{where}.physics_timestep") if "physics_timestep" in table else None,
            simulator=simulator,
            deadline=str(table.get("deadline", "ideal")),
            task=str(table.get("task", "balance")),
        )
    except ConfigError as error:
        message = str(error)
        raise ConfigError(message if message.startswith(where) else f"{where}: {message}") from None


def load_scenario_file(path: str | pathlib.Path, plant: str | None = None) -> dict[str, Scenario]:
    """All scenarios of a TOML file, by id ``PLANT/NAME``.

    The plant is the file's top-level ``plant = "qube"`` key (or the argument). Each other
    top-level table is one scenario named after its key.
    """
    path = pathlib.Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise ConfigError(f"{path}: cannot read ({error.strerror or error})") from None
    except UnicodeDecodeError as error:
        raise ConfigError(f"{path}: not UTF-8 text (byte {error.start}: {error.reason}); scenario files are UTF-8 TOML") from None
    except (tomllib.TOMLDecodeError, RecursionError) as error:
        raise ConfigError(f"{path}: not valid TOML ({'nested too deeply' if isinstance(error, RecursionError) else error})") from None
    plant = data.pop("plant", plant)
    if plant not in device_names():
        raise ConfigError(f"{path}: plant: expected one of {', '.join(device_names())}, got {plant!r}")
    scenarios = {}
    for name, table in data.items():
        if not isinstance(table, Mapping):
            raise ConfigError(f"{path}: {name}: expected a table")
        scenario_id = f"{plant}/{name}"
        scenarios[scenario_id] = _parse_scenario(scenario_id, plant, table, f"{path}: {name}")
    return scenarios


def builtin_scenarios() -> dict[str, Scenario]:
    """Every built-in scenario, by id (``qube/balance-v1``, ...).

    The library's files are parsed once per process (a Scenario is frozen; the dict is a new one
    each call): ``get_scenario`` is called for every row of a results page, every grid point and
    every saved episode, and parsing the ~30 library scenarios costs ~0.15 s."""
    return dict(_builtin_scenarios())


@functools.lru_cache(maxsize=1)
def _builtin_scenarios() -> dict[str, Scenario]:
    library = importlib.resources.files("furuta_bench.sim.scenario_library")
    scenarios: dict[str, Scenario] = {}
    for plant in device_names():
        path = pathlib.Path(str(library.joinpath(f"{plant}.toml")))
        if path.is_file():
            scenarios.update(load_scenario_file(path, plant))
    return scenarios


def get_scenario(name: str) -> Scenario:
    """A built-in scenario by id, or ``path/to/file.toml:NAME`` from a file."""
    if not isinstance(name, str):
        raise ConfigError(f"scenario: expected a scenario id such as qube/balance-v1 or FILE.toml:NAME, got {type(name).__name__}")
    if ".toml:" in name:
        path, _, table = name.rpartition(":")
        scenarios = load_scenario_file(path)
        matches = [s for sid, s in scenarios.items() if sid.split("/", 1)[1] == table]
        if not matches:
            raise ConfigError(f"{path}: no scenario {table!r} (has: {', '.join(s.split('/', 1)[1] for s in scenarios)})")
        return matches[0]
    scenarios = builtin_scenarios()
    if name not in scenarios:
        raise ConfigError(f"unknown scenario {name!r}; expected one of: {', '.join(scenarios)}")
    return scenarios[name]


def scenario_id(plant: str | None, scenario: str) -> str:
    """The full id a command line names: ``PLANT/NAME``, ``FILE.toml:NAME``, or ``NAME`` with ``--plant PLANT``."""
    if "/" in scenario or ".toml:" in scenario:
        return scenario
    if plant is None:
        raise ConfigError(f"--scenario {scenario!r}: give --plant too, or a full id such as qube/{scenario}")
    return f"{plant}/{scenario}"
