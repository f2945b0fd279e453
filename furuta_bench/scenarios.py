"""Scenarios: versioned, frozen descriptions of one benchmark episode, loaded from TOML data.

A scenario (``qube/balance-v1``) states the plant and its true parameters, the prior
parameters the controller is given (model mismatch is a scenario property), the initial state,
duration, control period, sensor and actuator specs, disturbances, the reference and the
success criteria. The built-in scenarios live in ``furuta_bench/scenario_library/*.toml`` (one
file per plant, one table per scenario); a file of your own works the same way
(``--scenario my_scenarios.toml:name``). Errors name the file and the field.

A scenario's behaviour never changes under the same id: change it and bump the version.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.resources
import json
import math
import pathlib
import tomllib
from collections.abc import Mapping

from furuta_bench.errors import ConfigError
from furuta_bench.params import FurutaParams, params_for
from furuta_bench.references import make_reference
from furuta_bench.sensors import SensorSpec

__all__ = [
    "DEVICE_DEFAULTS",
    "Disturbance",
    "ActuatorSpec",
    "SuccessSpec",
    "Scenario",
    "DISTURBANCE_KINDS",
    "builtin_scenarios",
    "get_scenario",
    "load_scenario_file",
]

DEVICE_DEFAULTS: dict[str, dict[str, float]] = {
    # Encoders: QUBE 2048 counts/rev on both axes (Quanser PAL qube.py); SRV02 arm 4096
    # (1024-line quadrature, K_ENC = 2 pi / 4096 in config_srv02.m); ROTPEN pendulum 4096
    # (seed 000 Table 2). Arm trip: the QUBE's pendulum cable limits the arm to about
    # +-2 rad (literature convention; sensor range 2.3 rad); the SRV02 arm trips at +-pi.
    "qube": {"arm_counts": 2048, "pendulum_counts": 2048, "arm_trip": 2.0},
    "srv02": {"arm_counts": 4096, "pendulum_counts": 4096, "arm_trip": math.pi},
}

DISTURBANCE_KINDS = ("pendulum_torque", "arm_torque", "voltage")


@dataclasses.dataclass(frozen=True)
class Disturbance:
    """A rectangular pulse: a torque on a joint (N m) or a voltage added to the command (V)."""

    kind: str
    time: float
    duration: float
    magnitude: float

    def __post_init__(self) -> None:
        if self.kind not in DISTURBANCE_KINDS:
            raise ConfigError(f"disturbance.kind: expected one of {', '.join(DISTURBANCE_KINDS)}, got {self.kind!r}")
        if not self.duration > 0.0 or not self.time >= 0.0:
            raise ConfigError(f"disturbance at t = {self.time!r}: needs time >= 0 and duration > 0")

    def impulse(self) -> float:
        """Integral of the pulse (N m s or V s)."""
        return self.magnitude * self.duration


@dataclasses.dataclass(frozen=True)
class ActuatorSpec:
    """Amplifier: voltage limit (None: the plant's ``V_max``) and a delay of whole control periods."""

    voltage_limit: float | None = None
    delay_periods: int = 0

    def __post_init__(self) -> None:
        if self.voltage_limit is not None and (
            isinstance(self.voltage_limit, bool) or not isinstance(self.voltage_limit, (int, float))
        ):
            raise ConfigError(f"actuator.voltage_limit: expected a number of volts, got {self.voltage_limit!r}")
        if self.voltage_limit is not None and not self.voltage_limit > 0.0:
            raise ConfigError(f"actuator.voltage_limit: must be > 0 V, got {self.voltage_limit!r}")
        if isinstance(self.delay_periods, bool) or not isinstance(self.delay_periods, int) or self.delay_periods < 0:
            raise ConfigError(f"actuator.delay_periods: expected a whole number >= 0, got {self.delay_periods!r}")


@dataclasses.dataclass(frozen=True)
class SuccessSpec:
    """When an episode counts as a success (all given criteria must hold, and no fault).

    Attributes:
        alpha_band: |alpha| (wrapped, from upright) must stay below this from ``upright_by``
            to the end, rad. For balance scenarios ``upright_by = 0``; for swing-up it is the
            deadline to reach upright.
        upright_by: see ``alpha_band``, s.
        theta_error_band: |theta - theta_ref| must be below this over the last
            ``final_window`` seconds, rad (None: not checked).
        final_window: s.
        theta_limit_tolerance: the arm may exceed the scenario's ``theta_limit`` by at most
            this, rad (checked only when the scenario has a ``theta_limit``).
    """

    alpha_band: float = 0.35
    upright_by: float = 0.0
    theta_error_band: float | None = None
    final_window: float = 1.0
    theta_limit_tolerance: float = 0.02

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if value is None and field.name == "theta_error_band":
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise ConfigError(f"success.{field.name}: expected a number >= 0, got {value!r}")


@dataclasses.dataclass(frozen=True)
class Scenario:
    """One benchmark episode, fully described by data."""

    id: str
    plant: str
    description: str
    duration: float
    control_period: float
    initial_state: tuple[float, float, float, float]
    true_overrides: Mapping[str, float]
    prior_overrides: Mapping[str, float]
    reference_spec: Mapping[str, object]
    sensor: SensorSpec
    actuator: ActuatorSpec = ActuatorSpec()
    disturbances: tuple[Disturbance, ...] = ()
    success: SuccessSpec = SuccessSpec()
    theta_limit: float | None = None
    """Arm-angle constraint |theta| <= theta_limit that the controller should respect (rad)."""
    arm_trip: float = 2.0
    """The plant's watchdog: |theta| beyond this ends the episode (0 V from then on), rad."""
    physics_timestep: float | None = None
    """None: the MJCF model's step (1 ms)."""

    def __post_init__(self) -> None:
        where = f"scenario {self.id}"
        if not self.duration > 0.0:
            raise ConfigError(f"{where}: duration must be > 0 s, got {self.duration!r}")
        if not self.control_period > 0.0:
            raise ConfigError(f"{where}: control_period must be > 0 s, got {self.control_period!r}")
        if len(self.initial_state) != 4 or not all(math.isfinite(v) for v in self.initial_state):
            raise ConfigError(f"{where}: initial_state needs 4 finite numbers, got {self.initial_state!r}")
        if not self.arm_trip > 0.0:
            raise ConfigError(f"{where}: arm_trip must be > 0 rad, got {self.arm_trip!r}")
        if self.theta_limit is not None and not self.theta_limit > 0.0:
            raise ConfigError(f"{where}: theta_limit must be > 0 rad, got {self.theta_limit!r}")
        ratio = self.duration / self.control_period
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
            raise ConfigError(f"{where}: duration {self.duration:g} s is not a whole number of control periods ({self.control_period:g} s)")
        self.true_params()  # validate both parameter sets now, not mid-run
        self.prior_params()
        self.reference()

    @property
    def version(self) -> int:
        return int(self.id.rsplit("-v", 1)[1]) if "-v" in self.id else 0

    def true_params(self) -> FurutaParams:
        """Parameters of the simulated plant (preset + this scenario's true overrides)."""
        return params_for(self.plant).replace(self.true_overrides)

    def prior_params(self) -> FurutaParams:
        """Parameters the controller is told (preset + this scenario's prior overrides)."""
        return params_for(self.plant).replace(self.prior_overrides)

    def voltage_limit(self) -> float:
        """The limit the amplifier enforces: the actuator spec's, never above the plant's ``V_max``."""
        v_max = self.true_params().V_max
        return min(self.actuator.voltage_limit, v_max) if self.actuator.voltage_limit is not None else v_max

    def reference(self):
        return make_reference(self.reference_spec, where=f"scenario {self.id}: reference")

    def with_settings(self, settings: Mapping[str, float]) -> Scenario:
        """Apply ``--set`` style settings.

        ``KEY`` changes the true plant only; ``prior.KEY`` the controller's prior; ``sensor.X``,
        ``actuator.X``, ``success.X`` those specs; ``duration``, ``control_period``,
        ``theta_limit``, ``arm_trip`` the scenario itself. ``ctrl.X`` keys are not handled here
        (they go to the controller factory).
        """
        true_o, prior_o = dict(self.true_overrides), dict(self.prior_overrides)
        specs = {"sensor": {}, "actuator": {}, "success": {}}
        top: dict[str, object] = {}
        for key, value in settings.items():
            head, _, rest = key.partition(".")
            if key.startswith("ctrl."):
                continue
            if head == "prior" and rest:
                prior_o[rest] = value
            elif head in specs and rest:
                specs[head][rest] = _coerce(getattr(self, head), rest, value, head)
            elif key in ("duration", "control_period", "theta_limit", "arm_trip"):
                top[key] = _number(value, key)
            else:
                true_o[key] = value
        changed = dataclasses.replace(
            self,
            true_overrides=true_o,
            prior_overrides=prior_o,
            sensor=dataclasses.replace(self.sensor, **specs["sensor"]),
            actuator=dataclasses.replace(self.actuator, **specs["actuator"]),
            success=dataclasses.replace(self.success, **specs["success"]),
            **top,
        )
        return changed

    def to_dict(self) -> dict:
        """Plain data (JSON-ready) that fully describes the scenario."""
        data = dataclasses.asdict(self)
        data["true_overrides"] = dict(self.true_overrides)
        data["prior_overrides"] = dict(self.prior_overrides)
        data["reference_spec"] = dict(self.reference_spec)
        return data

    def spec_hash(self) -> str:
        """sha256 of the scenario's data (with the resolved parameters), for result keys."""
        data = self.to_dict()
        data["true_params"] = self.true_params().as_dict()
        data["prior_params"] = self.prior_params().as_dict()
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def _coerce(spec, name: str, value, where: str):
    """A ``--set`` value for ``spec.name``, converted to the field's kind (ConfigError if it cannot be)."""
    fields = {f.name: f for f in dataclasses.fields(spec)}
    if name not in fields:
        raise ConfigError(f"{where}.{name}: unknown field (fields: {', '.join(sorted(fields))})")
    current = getattr(spec, name)
    if isinstance(current, str):
        return str(value)
    number = _number(value, f"{where}.{name}")
    if isinstance(current, int) and not isinstance(current, bool):
        if number != int(number):
            raise ConfigError(f"{where}.{name}: expected a whole number, got {value!r}")
        return int(number)
    return number


# --- loading from TOML --------------------------------------------------------------------------
_TOP_KEYS = {
    "description", "duration", "control_period", "initial_state", "true_params", "prior_params", "reference",
    "sensor", "actuator", "disturbances", "success", "theta_limit", "arm_trip", "physics_timestep",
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


def _spec(cls, table, where: str, defaults: Mapping[str, object] | None = None):
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where}: expected a table")
    names = {f.name for f in dataclasses.fields(cls)}
    values = dict(defaults or {})
    for key, value in table.items():
        name = key[:-4] if key.endswith("_deg") else key
        if name not in names:
            raise ConfigError(f"{where}.{key}: unknown field (fields: {', '.join(sorted(names))})")
        if isinstance(value, str) and not key.endswith("_deg"):
            values[name] = value
        else:
            values.update(_angles_table({key: value}, where))
    for f in dataclasses.fields(cls):  # TOML integers for integer fields
        if f.name in values and f.type in ("int", int):
            if isinstance(values[f.name], str) or float(values[f.name]) != int(values[f.name]):
                raise ConfigError(f"{where}.{f.name}: expected a whole number, got {values[f.name]!r}")
            values[f.name] = int(values[f.name])
    return cls(**values)


def _parse_scenario(scenario_id: str, plant: str, table: Mapping[str, object], where: str) -> Scenario:
    unknown = set(table) - _TOP_KEYS
    if unknown:
        raise ConfigError(f"{where}: unknown field(s) {', '.join(sorted(unknown))} (fields: {', '.join(sorted(_TOP_KEYS))})")
    for required in ("duration", "control_period", "initial_state"):
        if required not in table:
            raise ConfigError(f"{where}.{required}: missing")
    state = _angles_table(table["initial_state"], f"{where}.initial_state") if isinstance(table["initial_state"], Mapping) else None
    if state is None or set(state) - {"theta", "alpha", "dtheta", "dalpha"}:
        raise ConfigError(f"{where}.initial_state: expected a table with theta, alpha, dtheta, dalpha (or *_deg)")
    device = DEVICE_DEFAULTS[plant]
    sensor_defaults = {"arm_counts": int(device["arm_counts"]), "pendulum_counts": int(device["pendulum_counts"])}
    disturbances = table.get("disturbances", [])
    if not isinstance(disturbances, list):
        raise ConfigError(f"{where}.disturbances: expected an array of tables ([[...disturbances]])")
    parsed_disturbances = []
    for i, d in enumerate(disturbances):
        if not isinstance(d, Mapping) or not isinstance(d.get("kind"), str):
            raise ConfigError(f"{where}.disturbances[{i}]: expected a table with kind, time, duration, magnitude")
        numbers = {k: v for k, v in d.items() if k != "kind"}
        parsed_disturbances.append(_spec(Disturbance, numbers, f"{where}.disturbances[{i}]", {"kind": d["kind"]}))
    reference = table.get("reference", {"kind": "constant", "value": 0.0})
    if not isinstance(reference, Mapping):
        raise ConfigError(f"{where}.reference: expected a table")
    for key in ("true_params", "prior_params"):
        if not isinstance(table.get(key, {}), Mapping):
            raise ConfigError(f"{where}.{key}: expected a table of parameter overrides")
    try:
        return Scenario(
            id=scenario_id,
            plant=plant,
            description=str(table.get("description", "")),
            duration=_number(table["duration"], f"{where}.duration"),
            control_period=_number(table["control_period"], f"{where}.control_period"),
            initial_state=tuple(state.get(k, 0.0) for k in ("theta", "alpha", "dtheta", "dalpha")),
            true_overrides=_angles_table(table.get("true_params", {}), f"{where}.true_params"),
            prior_overrides=_angles_table(table.get("prior_params", {}), f"{where}.prior_params"),
            reference_spec=dict(reference),
            sensor=_spec(SensorSpec, table.get("sensor", {}), f"{where}.sensor", sensor_defaults),
            actuator=_spec(ActuatorSpec, table.get("actuator", {}), f"{where}.actuator"),
            disturbances=tuple(parsed_disturbances),
            success=_spec(SuccessSpec, table.get("success", {}), f"{where}.success"),
            theta_limit=_number(table["theta_limit"], f"{where}.theta_limit") if "theta_limit" in table else None,
            arm_trip=_number(table.get("arm_trip", device["arm_trip"]), f"{where}.arm_trip"),
            physics_timestep=_number(table["physics_timestep"], f"{where}.physics_timestep") if "physics_timestep" in table else None,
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
        raise ConfigError(f"{path}: cannot read ({error.strerror})") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML ({error})") from None
    plant = data.pop("plant", plant)
    if plant not in DEVICE_DEFAULTS:
        raise ConfigError(f"{path}: plant: expected one of {', '.join(DEVICE_DEFAULTS)}, got {plant!r}")
    scenarios = {}
    for name, table in data.items():
        if not isinstance(table, Mapping):
            raise ConfigError(f"{path}: {name}: expected a table")
        scenario_id = f"{plant}/{name}"
        scenarios[scenario_id] = _parse_scenario(scenario_id, plant, table, f"{path}: {name}")
    return scenarios


def builtin_scenarios() -> dict[str, Scenario]:
    """Every built-in scenario, by id (``qube/balance-v1``, ...)."""
    library = importlib.resources.files("furuta_bench.scenario_library")
    scenarios: dict[str, Scenario] = {}
    for plant in sorted(DEVICE_DEFAULTS):
        scenarios.update(load_scenario_file(pathlib.Path(str(library.joinpath(f"{plant}.toml")))))
    return scenarios


def get_scenario(name: str) -> Scenario:
    """A built-in scenario by id, or ``path/to/file.toml:NAME`` from a file."""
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
