"""Public conformance check for devices, like dm_control's per-domain tests: ``check_device(name)``.

Every registered device passes it (``tests/test_devices.py`` runs it over ``all_devices()``); a new device's
author runs it first (``docs/devices.md``). It raises AssertionError with the device and the broken promise:

- the parameter record round-trips (``replace(as_dict())`` gives an equal record) and its voltage limit is a
  positive number;
- the MJCF compiles with the preset written in, and the state codec round-trips a state through MuJoCo's
  ``qpos``/``qvel`` to round-off (1e-12: what the runner reads is what it wrote);
- MuJoCo is deterministic: two plants given the same random inputs give bit-identical states;
- the first analytic variant, if the device has one, stays within
  :data:`~furuta_bench.sim.fidelity.TARGET_MAX_ERROR_1S` of MuJoCo over a second of random inputs at half the
  voltage limit, until a watchdog trips (``analytic=False`` leaves this out for a model claimed for gentler inputs);
- the sensor measures a vector of the device's measurement labels, finite, from the initial state;
- the device has built-in scenarios, and each of them loads.
"""

from __future__ import annotations

import numpy as np

from furuta_bench.devices import Device, get_device
from furuta_bench.sim.fidelity import TARGET_MAX_ERROR_1S, DeviceEpisode, run_device_fidelity
from furuta_bench.sim.plant import MujocoPlant
from furuta_bench.sim.scenarios import builtin_scenarios

__all__ = ["analytic_agreement", "check_device", "random_inputs"]


def check_device(device: str | Device, *, seed: int = 0, analytic: bool = True) -> None:
    """Raise AssertionError naming the first promise ``device`` breaks (see the module docstring).

    ``analytic=False`` leaves out the analytic model's agreement, for a device whose model is claimed for
    gentler inputs only (the NXT's, which assumes wheels rolling without slip: ``tests/test_devices.py``).
    """
    device = get_device(device) if isinstance(device, str) else device
    _check_params(device)
    _check_codec(device, np.random.default_rng(seed))
    voltages = random_inputs(device, np.random.default_rng(seed), seconds=1.0)
    _check_determinism(device, voltages)
    if analytic:
        analytic_agreement(device, voltages, raise_on_failure=True)
    _check_sensor(device, np.random.default_rng(seed))
    _check_scenarios(device)


def _fail(device: Device, promise: str) -> AssertionError:
    return AssertionError(f"device {device.name}: {promise}")


def _check_params(device: Device) -> None:
    params = device.params
    if params.replace(params.as_dict()) != params:
        raise _fail(device, "params.replace(params.as_dict()) is not the same record")
    limit = device.voltage_limit(params)
    if not (isinstance(limit, float) and np.isfinite(limit) and limit > 0.0):
        raise _fail(device, f"voltage_limit(params) must be a positive float, got {limit!r}")


def _check_codec(device: Device, rng: np.random.Generator) -> None:
    plant = MujocoPlant(device.name)
    x = np.asarray(device.initial_state({}), dtype=float) + 0.05 * rng.standard_normal(device.n_state)
    plant.reset(x)
    error = float(np.max(np.abs(plant.state() - x)))
    if not error <= 1e-12:  # to round-off: a codec through poses (the NXT's wheels) is trigonometry
        raise _fail(device, f"the state codec does not round-trip through MuJoCo: wrote {x}, read {plant.state()} (error {error:.3g})")


def random_inputs(device: Device, rng: np.random.Generator, seconds: float) -> np.ndarray:
    """Random levels in +-half the voltage limit, each held 0.1 s, the same on every input; (n, n_inputs) per 10 ms.

    The same on every input: a two-motor device's analytic model may simplify what only differential inputs
    excite (the NXT's yaw, ``docs/nxt.md``), and this check is about the model's own claim, not that one."""
    from furuta_bench.sim.fidelity import HOLD

    limit = device.voltage_limit(device.params)
    n = int(round(seconds / HOLD))
    levels = np.repeat(rng.uniform(-0.5 * limit, 0.5 * limit, size=(n // 10 + 1, 1)), 10, axis=0)[:n]
    return np.repeat(levels, device.n_inputs, axis=1)


def _trajectory(device: Device, voltages: np.ndarray) -> np.ndarray:
    from furuta_bench.sim.fidelity import HOLD

    plant = MujocoPlant(device.name)
    plant.reset(np.asarray(device.initial_state({}), dtype=float))
    steps = int(round(HOLD / plant.timestep))
    states = []
    for u in voltages:
        plant.advance(np.asarray(u, dtype=float), steps)
        states.append(plant.state())
    return np.array(states)


def _check_determinism(device: Device, voltages: np.ndarray) -> None:
    first, second = _trajectory(device, voltages), _trajectory(device, voltages)
    if not np.array_equal(first, second):
        raise _fail(device, "two MuJoCo plants given the same inputs differ: the simulation is not deterministic")
    if not np.all(np.isfinite(first)):
        raise _fail(device, "random inputs at half the voltage limit make the MuJoCo state non-finite")


def analytic_agreement(device: Device, voltages: np.ndarray, *, raise_on_failure: bool = False) -> float | None:
    """Largest position difference of the first analytic variant from MuJoCo before any watchdog trips (None: no model)."""
    if device.analytic is None:
        return None
    report = run_device_fidelity(device.name, episodes=[DeviceEpisode("check_device", "random levels", voltages)])
    runs = report.trajectories["check_device"]
    mujoco_states, model_states = runs["mujoco"], runs[device.analytic_variants[0]]
    until = _before_a_watchdog(device, mujoco_states)  # past a trip (the NXT lying on the floor) no model is claimed
    positions = device.n_state // 2
    error = float(np.max(np.abs(model_states[:until, :positions] - mujoco_states[:until, :positions])))
    if raise_on_failure and not error < TARGET_MAX_ERROR_1S:
        raise _fail(
            device,
            f"the {device.analytic_variants[0]} model parts from MuJoCo by {error:.3g} within {until - 1} input holds "
            f"(target {TARGET_MAX_ERROR_1S:g})",
        )
    return error


def _before_a_watchdog(device: Device, states: np.ndarray) -> int:
    """How many of ``states`` come before the first one beyond a watchdog's limit (all of them if none is)."""
    beyond = np.zeros(len(states), dtype=bool)
    for watchdog in device.watchdogs:
        beyond |= np.abs(states[:, device.index(watchdog.channel)]) > watchdog.limit
    return int(np.argmax(beyond)) if beyond.any() else len(states)


def _check_sensor(device: Device, rng: np.random.Generator) -> None:
    x0 = np.asarray(device.initial_state({}), dtype=float)
    sensor = device.make_sensor(device.sensor_spec, 0.01, rng, device.params)
    sensor.reset(x0)
    y = np.asarray(sensor.measure(x0))
    if y.shape != (len(device.measurement_labels),) or not np.all(np.isfinite(y)):
        raise _fail(device, f"the sensor must measure {len(device.measurement_labels)} finite values, got {y!r}")


def _check_scenarios(device: Device) -> None:
    mine = [s for s in builtin_scenarios().values() if s.device.name == device.name]
    if not mine:
        raise _fail(device, f"no built-in scenario (src/furuta_bench/sim/scenario_library/{device.name}.toml)")
