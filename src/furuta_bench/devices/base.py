"""What a device is: one record per plant family, read by the runner, metrics, plots and CLI.

A :class:`Device` gathers everything the judge needs to know about a plant family that used
to be spread over string-keyed tables: its MJCF file and how parameters are written into it,
its parameter preset, the state layout (channel names, units, angles), the actuator inputs,
the sensor model and its defaults, disturbance channels, watchdogs, the analytic models
that can stand in for MuJoCo, and the default tuning of the baseline controllers.

Adding a device is one module in ``src/furuta_bench/devices/`` that defines ``DEVICE``, one MJCF
file in ``src/furuta_bench/models/`` and one scenario file ``src/furuta_bench/sim/scenario_library/<name>.toml``
(``docs/devices.md``). The registry (:mod:`furuta_bench.devices`) finds the module.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, Generic, Protocol, TypeVar

import numpy as np

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.events import Status
from furuta_bench.core.frozen import FrozenMap, freeze
from furuta_bench.core.param_record import ParamsRecord

if TYPE_CHECKING:  # MuJoCo loads on first use, so importing a device record (or furuta_bench) stays light
    import mujoco

__all__ = [
    "Channel",
    "Watchdog",
    "DisturbanceChannel",
    "AnalyticModel",
    "Sensor",
    "BoundStateCodec",
    "MujocoStateCodec",
    "JointCodec",
    "Device",
]


@dataclasses.dataclass(frozen=True)
class Channel:
    """One entry of the state vector."""

    name: str
    unit: str
    angle: bool = False
    """An angle: wrapped to [-pi, pi) where its value modulo a turn is what matters (balance checks, plots)."""


@dataclasses.dataclass(frozen=True)
class Watchdog:
    """A protective limit checked at every control-tick boundary (as the hardware's watchdog would).

    ``|x[channel]| > limit`` ends the episode with ``status``; 0 V from then on. ``name`` is the
    scenario key that overrides the limit (``arm_trip = 3.0`` in TOML, ``--set arm_trip=3``).
    """

    name: str
    channel: str
    limit: float
    status: Status
    description: str = ""


@dataclasses.dataclass(frozen=True)
class DisturbanceChannel:
    """A disturbance kind that applies a torque (N m) to one generalised coordinate.

    ``joint`` is the MJCF joint that receives it (``qfrc_applied``), ``coordinate`` the index
    of the same coordinate in the state's positions (for the analytic models).
    """

    kind: str
    joint: str
    coordinate: int


class AnalyticModel(Protocol):
    """``xdot = f(x, u, generalised forces)``: what the analytic plant integrates."""

    def f(self, x: np.ndarray, u: np.ndarray, generalized_forces: np.ndarray) -> np.ndarray:
        """State derivative for state ``x`` (n_state,), inputs ``u`` (n_inputs,) in volts as applied,
        and torques ``generalized_forces`` (n_dof,) on the position coordinates."""
        ...


class Sensor(Protocol):
    """The measurement chain of one episode; ``measure`` is called once per control period."""

    def reset(self, x0: np.ndarray) -> None: ...

    def measure(self, x: np.ndarray) -> np.ndarray: ...


class BoundStateCodec(Protocol):
    """A codec bound to one compiled model: reads and writes the device's state vector."""

    def read(self, data: mujoco.MjData) -> np.ndarray: ...

    def write(self, data: mujoco.MjData, x: np.ndarray) -> None: ...


class MujocoStateCodec(Protocol):
    """How the device's state vector sits in MuJoCo's ``qpos``/``qvel`` (stateless: bind per model)."""

    def bind(self, model: mujoco.MjModel) -> BoundStateCodec:
        """Resolve names to addresses once per compiled model."""
        ...


class _BoundJoints:
    def __init__(self, qpos: np.ndarray, dof: np.ndarray, whole: bool) -> None:
        self._qpos, self._dof, self._whole, self._n = qpos, dof, whole, len(qpos)

    def read(self, data: mujoco.MjData) -> np.ndarray:
        if self._whole:
            return np.concatenate((data.qpos, data.qvel))
        return np.concatenate((data.qpos[self._qpos], data.qvel[self._dof]))

    def write(self, data: mujoco.MjData, x: np.ndarray) -> None:
        data.qpos[self._qpos] = x[: self._n]
        data.qvel[self._dof] = x[self._n :]


@dataclasses.dataclass(frozen=True)
class JointCodec:
    """State = positions of named one-dof joints, then their velocities (the Furuta layout).

    When the joints are the model's only degrees of freedom, in order, the state is simply
    ``[qpos, qvel]`` and is read without indexing.
    """

    joints: tuple[str, ...]

    def bind(self, model: mujoco.MjModel) -> _BoundJoints:
        import mujoco

        ids = []
        for name in self.joints:
            joint_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if joint_id < 0:
                raise ConfigError(f"MJCF model has no joint {name!r} (device joints: {', '.join(self.joints)})")
            ids.append(joint_id)
        qpos = np.array([model.jnt_qposadr[i] for i in ids], dtype=int)
        dof = np.array([model.jnt_dofadr[i] for i in ids], dtype=int)
        n = len(ids)
        whole = model.nq == n and model.nv == n and list(qpos) == list(range(n)) and list(dof) == list(range(n))
        return _BoundJoints(qpos, dof, whole)


P = TypeVar("P", bound=ParamsRecord)
"""A device's parameter record type (``FurutaParams``, ``DiskParams``, ``NXTParams``)."""
S = TypeVar("S")
"""A device's sensor specification type."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class Device(Generic[P, S]):
    """Everything the judge knows about one plant family.

    Attributes:
        name: short id, the first part of scenario ids (``qube`` in ``qube/balance-v1``).
        title: human-readable name.
        model_file: the MJCF file in ``src/furuta_bench/models/``.
        params: the parameter preset, a frozen dataclass with ``replace(mapping)`` (ConfigError on
            unknown names or non-physical values) and ``as_dict()``. Scenarios override it; it is
            also the type of ``ControllerContext.prior``.
        apply_params: ``(spec, params, options) -> None`` writes every parameter into an ``MjSpec``.
        mujoco_state: reads/writes the state vector from/to ``MjData``.
        state: the state channels, positions first, then velocities.
        inputs: the MJCF actuator names, in the order of the command vector (volts).
        tracked: the channel the reference applies to, or None.
        balanced: the channel kept at 0 (upright), wrapped if an angle, or None.
        disturbances: torque disturbance kinds (``voltage`` disturbances are generic).
        sensor_spec: default sensor specification (a frozen dataclass; scenarios override fields).
        make_sensor: ``(spec, period, rng, true_params) -> Sensor`` (the true parameters: a sensor
            may depend on the plant's geometry, as the NXT's wheel encoders on its track width).
        watchdogs: protective limits checked at tick boundaries.
        analytic: ``(params, variant) -> AnalyticModel``, or None when the device has none.
        analytic_variants: names accepted by ``analytic``; the first is ``simulator=analytic``'s.
        voltage_limit: ``params -> volts``, the amplifier's limit.
        input_model: optional ``(u, params) -> u`` applied to the saturated command before the
            plant (e.g. PWM quantisation); None: the command is applied as it is.
        baseline_tuning: controller name -> default options for this device (a user's
            ``ctrl.X`` wins).
        measurement_names: names of the measurement vector's entries (default: the state's).
        reference_controller: the registered controller that makes this device's golden
            records (tests/golden) for scenarios the default suite does not run.
        camera: the MJCF camera of the video.
    """

    name: str
    title: str
    model_file: str
    params: P
    apply_params: Callable[[mujoco.MjSpec, P, Any], None]
    mujoco_state: MujocoStateCodec
    state: tuple[Channel, ...]
    inputs: tuple[str, ...]
    tracked: str | None
    balanced: str | None
    disturbances: tuple[DisturbanceChannel, ...]
    sensor_spec: S
    make_sensor: Callable[[S, float, np.random.Generator, P], Sensor]
    watchdogs: tuple[Watchdog, ...] = ()
    analytic: Callable[[P, str], AnalyticModel] | None = None
    analytic_variants: tuple[str, ...] = ()
    voltage_limit: Callable[[P], float] = lambda params: float(params.V_max)
    input_model: Callable[[np.ndarray, P], np.ndarray] | None = None
    baseline_tuning: Mapping[str, Mapping[str, object]] = dataclasses.field(default_factory=FrozenMap)
    measurement_names: tuple[str, ...] | None = None
    reference_controller: str = "zero"
    camera: str = "front"
    """The MJCF camera videos are rendered from."""

    def __post_init__(self) -> None:
        names = [c.name for c in self.state]
        if len(set(names)) != len(names):
            raise ConfigError(f"device {self.name}: state channel names repeat: {names}")
        for label, channel in (("tracked", self.tracked), ("balanced", self.balanced)):
            if channel is not None and channel not in names:
                raise ConfigError(f"device {self.name}: {label} channel {channel!r} is not a state channel")
        for watchdog in self.watchdogs:
            if watchdog.channel not in names:
                raise ConfigError(f"device {self.name}: watchdog {watchdog.name} watches unknown channel {watchdog.channel!r}")
        if not self.inputs:
            raise ConfigError(f"device {self.name}: needs at least one input")
        if self.analytic is not None and not self.analytic_variants:
            raise ConfigError(f"device {self.name}: an analytic model needs at least one variant name")
        object.__setattr__(self, "baseline_tuning", freeze(self.baseline_tuning))

    # --- layout ------------------------------------------------------------------------------
    @property
    def n_state(self) -> int:
        return len(self.state)

    @property
    def n_inputs(self) -> int:
        return len(self.inputs)

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.state)

    @property
    def measurement_labels(self) -> tuple[str, ...]:
        return self.measurement_names or self.state_names

    def index(self, channel: str) -> int:
        """Position of ``channel`` in the state vector (ConfigError if the device has none)."""
        try:
            return self.state_names.index(channel)
        except ValueError:
            raise ConfigError(f"device {self.name} has no state channel {channel!r} (channels: {', '.join(self.state_names)})") from None

    @property
    def tracked_index(self) -> int | None:
        return None if self.tracked is None else self.index(self.tracked)

    @property
    def balanced_index(self) -> int | None:
        return None if self.balanced is None else self.index(self.balanced)

    def initial_state(self, values: Mapping[str, float]) -> tuple[float, ...]:
        """A full state from named values (missing channels 0); unknown names raise ConfigError."""
        unknown = sorted(set(values) - set(self.state_names))
        if unknown:
            raise ConfigError(f"initial_state: unknown channel(s) {', '.join(unknown)} (channels of {self.name}: {', '.join(self.state_names)})")
        state = tuple(float(values.get(name, 0.0)) for name in self.state_names)
        if not all(math.isfinite(v) for v in state):
            raise ConfigError(f"initial_state: expected finite numbers, got {dict(values)!r}")
        return state

    def watchdog(self, name: str) -> Watchdog:
        for w in self.watchdogs:
            if w.name == name:
                return w
        raise ConfigError(f"device {self.name} has no watchdog {name!r}")

    def disturbance_kinds(self) -> tuple[str, ...]:
        return ("voltage", *(d.kind for d in self.disturbances))

    def __reduce__(self):
        """A registered device pickles (and deep-copies) as its name: the record holds functions
        (sensor factories, codecs) that are the module's, not data; an unregistered one pickles whole."""
        from furuta_bench.devices import get_device

        try:
            registered = get_device(self.name)
        except ConfigError:
            registered = None
        if registered is self:
            return (get_device, (self.name,))
        return super().__reduce__()

    def describe(self) -> str:
        """One line for ``furuta-bench list``."""
        inputs = ", ".join(self.inputs)
        return f"{self.title} (state {', '.join(self.state_names)}; inputs {inputs})"
