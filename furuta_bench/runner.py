"""The fixed-rate closed loop: one scenario, one controller, one seed -> a Trajectory.

Per control tick ``k`` (time ``t = k T``)::

    read the plant's state -> watchdogs -> measure -> timed controller.step -> guard (anything
    but a finite command of the device's input shape -> fault, 0 V, episode ends) -> saturate
    to the voltage limit -> delay (whole periods) -> add voltage disturbance and clamp (the
    amplifier) -> the device's input model -> ``T / h`` plant substeps, inputs and torques held

Wall time never reaches the plant by default (``deadline = "ideal"``: every command acts at its
own tick, results are bit-identical on any machine); a late ``step`` only counts as a deadline
miss in the real-time verdict. ``deadline = "hold"`` is the realistic, machine-dependent mode:
a ``step`` that takes ``m`` whole periods too long leaves the previous voltage on the motor for
those ``m`` ticks, its command acts from tick ``k + m``, and the controller is not called while
it is busy.

A controller that raises anything (``SystemExit`` and its own ``KeyboardInterrupt`` included),
in its factory, ``reset`` or ``step``, ends its episode as a recorded fault; a person's Ctrl-C
(:mod:`furuta_bench.interrupts`) and a ConfigError from the factory (bad options) propagate.

The loop knows nothing of MuJoCo: it drives a :class:`~furuta_bench.plant.Plant` (MuJoCo or a
device's analytic model: the scenario's ``simulator`` setting) and reads the state layout,
inputs, disturbance channels and watchdogs from the scenario's
:class:`~furuta_bench.devices.base.Device`. The physics step ``h`` must divide ``T`` exactly
(ConfigError otherwise). Watchdogs are checked at tick boundaries; a plant that diverges ends
the episode as ``diverged``. Nothing inside the loop touches files; every random stream comes
from one ``SeedSequence``, so the same scenario, controller and seed give bit-identical arrays.
"""

from __future__ import annotations

import math
import numbers
import time
from collections.abc import Callable

import numpy as np

from furuta_bench.errors import ConfigError
from furuta_bench.events import Event, Status
from furuta_bench.interfaces import Controller, ControllerContext
from furuta_bench.interrupts import is_real_interrupt
from furuta_bench.plant import make_plant
from furuta_bench.scenarios import Scenario
from furuta_bench.trajectory import Trajectory, environment_metadata

__all__ = [
    "controller_context",
    "controller_options",
    "substeps_per_period",
    "episode_ticks",
    "disturbance_profiles",
    "command_error",
    "EpisodeLoop",
    "run",
]


def controller_options(scenario: Scenario, options=None, controller: str | None = None) -> dict[str, object]:
    """The options a controller is built with: the device's tuning for it, then the user's on top."""
    tuned = dict(scenario.device.baseline_tuning.get(controller, {})) if controller else {}
    tuned.update(dict(options or {}))
    return tuned


def controller_context(scenario: Scenario, options=None, controller: str | None = None) -> ControllerContext:
    """The context a controller gets for a scenario (prior model, period, limit, reference)."""
    return ControllerContext(
        device=scenario.plant,
        prior=scenario.prior_params(),
        control_period=scenario.control_period,
        voltage_limit=scenario.voltage_limit(),
        reference=scenario.reference(),
        measured_velocities=getattr(scenario.sensor, "velocity", "filtered") != "none",
        theta_limit=scenario.theta_limit,
        options=controller_options(scenario, options, controller),
        n_inputs=scenario.device.n_inputs,
    )


def substeps_per_period(control_period: float, physics_timestep: float) -> int:
    """``T / h`` as an integer; raises ConfigError unless ``h`` divides ``T`` exactly."""
    ratio = control_period / physics_timestep
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise ConfigError(f"control period {control_period:g} s is not a whole multiple of the physics step {physics_timestep:g} s")
    return n


def episode_ticks(duration: float, control_period: float) -> int:
    """Number of control ticks; the duration must be a whole number of periods (ConfigError)."""
    ratio = duration / control_period
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise ConfigError(f"duration {duration:g} s is not a whole number of control periods of {control_period:g} s")
    return n


def disturbance_profiles(scenario: Scenario, n: int) -> dict[str, np.ndarray]:
    """Per tick and disturbance kind: the added voltage (V) or the average torque over the tick (N m).

    A pulse that covers part of a tick contributes its overlap, so every pulse's impulse is
    applied exactly even when its edges fall between ticks.
    """
    T = scenario.control_period
    starts = np.arange(n) * T
    profiles = {kind: np.zeros(n) for kind in scenario.device.disturbance_kinds()}
    for d in scenario.disturbances:
        overlap = np.clip(np.minimum(starts + T, d.time + d.duration) - np.maximum(starts, d.time), 0.0, None)
        profiles[d.kind] += d.magnitude * overlap / T
    return profiles


def command_error(u, n_inputs: int) -> str | None:
    """Why ``u`` is not a valid command, or None: a real number for a one-input device, a finite
    real array of shape ``(n_inputs,)`` otherwise (the contract of :mod:`furuta_bench.interfaces`).

    Booleans, strings and non-finite values are refused: ``"7.5"`` or ``True`` is not a voltage.
    """
    if n_inputs == 1:
        if type(u) is float and -math.inf < u < math.inf:  # the common case, without the ABC check
            return None
        if isinstance(u, (bool, np.bool_)) or not isinstance(u, numbers.Real):
            return f"step() must return a real number of volts, got {type(u).__name__}: {u!r}"
        if not math.isfinite(u):
            return f"step() returned a non-finite voltage {u!r}"
        return None
    if not isinstance(u, np.ndarray) or u.shape != (n_inputs,) or u.dtype.kind not in "fiu":
        shape = getattr(u, "shape", None)
        return f"step() must return a real array of shape ({n_inputs},), got {type(u).__name__} with shape {shape}: {u!r}"
    if not np.all(np.isfinite(u)):
        return f"step() returned a non-finite command {u!r}"
    return None


class EpisodeLoop:
    """One episode's loop, in three parts short enough to read at once: setup, tick, finish."""

    def __init__(
        self,
        scenario: Scenario,
        make_controller: Callable[[ControllerContext], Controller],
        seed: int,
        *,
        controller_name: str,
        controller_options=None,
    ) -> None:
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ConfigError(f"seed: expected a whole number >= 0, got {seed!r}")
        self.scenario, self.seed, self.controller_name = scenario, seed, controller_name
        self.user_options = dict(controller_options or {})
        device = self.device = scenario.device
        self.plant = make_plant(scenario.plant, scenario.true_params(), scenario.simulator, scenario.physics_timestep)
        self.T = T = scenario.control_period
        self.n_sub = substeps_per_period(T, self.plant.timestep)
        self.n = n = episode_ticks(scenario.duration, T)
        sensor_stream, _spare = np.random.SeedSequence(seed).spawn(2)
        self.sensor = device.make_sensor(scenario.sensor, T, np.random.default_rng(sensor_stream), self.plant.params)
        self.context = controller_context(scenario, self.user_options, controller_name)
        self.events: list[Event] = []
        self.status = Status.COMPLETED
        self.ticks = n
        self.ended = False
        self.controller = self._build(make_controller)
        self.internals_of = getattr(self.controller, "internals", None)
        self.hold = scenario.deadline == "hold"
        self.busy_until = 0  # deadline = "hold": no step call before this tick
        self.late: tuple[int, object] | None = None  # (tick, command) of a late step's output
        self.previous_v = 0.0 if device.n_inputs == 1 else np.zeros(device.n_inputs)

        self.times = np.arange(n + 1) * T
        self.reference = np.asarray(self.context.reference(self.times), dtype=float)
        profiles = disturbance_profiles(scenario, n)
        self.v_dist = profiles["voltage"]
        self.torques = np.column_stack([profiles[d.kind] for d in device.disturbances]) if device.disturbances else np.zeros((n, 0))
        self.v_limit = self.context.voltage_limit
        self.watchdogs = [(device.index(w.channel), w) for w in scenario.watchdogs()]
        self.n_inputs = device.n_inputs
        self.pending: list = [0.0 if self.n_inputs == 1 else np.zeros(self.n_inputs)] * scenario.actuator.delay_periods
        self.inputs = np.zeros(self.n_inputs)
        self.input_model = device.input_model
        self.true_params = self.plant.params

        n_y = len(device.measurement_labels)
        self.X = np.full((n + 1, device.n_state), np.nan)
        self.Y = np.full((n, n_y), np.nan)
        self.U_cmd = np.full((n, self.n_inputs), np.nan)
        self.U = np.full((n, self.n_inputs), np.nan)
        self.C = np.full(n, np.nan)
        self.internals: dict[str, np.ndarray] = {}

        self.plant.reset(scenario.initial_state)
        self.sensor.reset(np.asarray(scenario.initial_state, dtype=float))

    def _build(self, make_controller) -> Controller | None:
        """The controller from its factory, reset; None (and the episode ended) when either raised."""
        stage = "the factory"
        try:
            controller = make_controller(self.context)
            stage = "reset()"
            controller.reset()
            return controller
        except ConfigError:
            raise  # bad options are bad input, not a controller fault
        except BaseException as error:
            if isinstance(error, KeyboardInterrupt) and is_real_interrupt():
                raise
            self._stop(Event(0.0, Status.CONTROLLER_FAULT, f"{stage} raised {type(error).__name__}: {error}"), 0)
            return None

    # --- one tick ------------------------------------------------------------------------------
    def _stop(self, event: Event, ticks: int) -> None:
        self.events.append(event)
        self.status = event.kind
        self.ticks = ticks
        self.ended = True

    def _tripped(self, x: np.ndarray, t: float) -> Event | None:
        for index, watchdog in self.watchdogs:
            value = abs(float(x[index]))
            if value > watchdog.limit:
                unit = self.device.state[index].unit
                return Event(t, watchdog.status, f"|{watchdog.channel}| = {value:.3f} {unit} > {watchdog.limit:.3f} {unit}")
        return None

    def _command(self, y: np.ndarray, t: float):
        """The controller's output and its compute time; None for the output when it faulted."""
        clock = time.perf_counter_ns
        start = clock()
        try:
            u = self.controller.step(y, t)
        except BaseException as error:  # a crashing controller is a result, not a crashed benchmark
            if isinstance(error, KeyboardInterrupt) and is_real_interrupt():
                raise
            elapsed = (clock() - start) * 1e-9
            return None, elapsed, f"step() raised {type(error).__name__}: {error}"
        elapsed = (clock() - start) * 1e-9
        problem = command_error(u, self.n_inputs)
        return (None, elapsed, problem) if problem else (u, elapsed, None)

    def _log_internals(self, k: int) -> str | None:
        try:
            for key, value in self.internals_of().items():
                column = self.internals.get(key)
                if column is None:
                    column = self.internals[key] = np.full(self.n, np.nan)
                column[k] = value
        except Exception as error:
            return f"internals() failed: {type(error).__name__}: {error}"
        return None

    def _actuate(self, u, k: int):
        """Saturate, delay, add the voltage disturbance and clamp: the voltage(s) on the terminals."""
        v_limit = self.v_limit
        if self.n_inputs == 1:
            u = min(max(float(u), -v_limit), v_limit)
            if self.pending:
                self.pending.append(u)
                u = self.pending.pop(0)
            return min(max(u + self.v_dist[k], -v_limit), v_limit)
        u = np.clip(np.asarray(u, dtype=float), -v_limit, v_limit)
        if self.pending:
            self.pending.append(u)
            u = self.pending.pop(0)
        return np.clip(u + self.v_dist[k], -v_limit, v_limit)

    def observe(self, k: int) -> np.ndarray | None:
        """Tick ``k``'s first half: read the state, check the watchdogs, measure. None when the
        episode has ended (a watchdog tripped). Drivers other than :meth:`tick` (the Gymnasium
        environment) call this, then :meth:`apply`."""
        x = self.X[k] = self.plant.state()
        tripped = self._tripped(x, k * self.T)
        if tripped is not None:
            self._stop(tripped, k)
            return None
        y = self.Y[k] = self.sensor.measure(x)
        return y

    def apply(self, k: int, u, fault: str | None = None, *, checked: bool = False) -> bool:
        """Tick ``k``'s second half for command ``u``: the guard (an invalid command or a ``fault``
        ends the episode with 0 V), saturation, delay, disturbances, the plant's substeps.
        False when the episode has ended. ``checked``: ``u`` already passed :func:`command_error`."""
        if fault is None and not checked:
            fault = command_error(u, self.n_inputs)
        self.U_cmd[k] = np.nan if fault is not None else u
        if fault is None:
            v = self._actuate(u, k)
        else:  # the fault guard: 0 V at once (nothing queued is applied), and the episode ends
            self._stop(Event(k * self.T, Status.CONTROLLER_FAULT, fault + ("; 0 V applied" if "non-finite" in fault else "")), k + 1)
            v = 0.0 if self.n_inputs == 1 else np.zeros(self.n_inputs)
        return self._drive(k, v) and fault is None

    def tick(self, k: int) -> bool:
        """Run control tick ``k`` with the controller; False when the episode has ended."""
        y = self.observe(k)
        if y is None:
            return False
        if self.hold and k < self.busy_until:  # deadline = "hold": still computing
            return self._apply_held(k)
        u, self.C[k], fault = self._command(y, k * self.T)
        self.U_cmd[k] = np.nan if u is None else u
        if self.internals_of is not None:
            internals_fault = self._log_internals(k)
            if internals_fault and fault is None:
                u, fault = None, internals_fault
        if fault is None and self.hold and self.C[k] > self.T:
            missed = math.ceil(self.C[k] / self.T) - 1
            self.late, self.busy_until = (k + missed, u), k + missed + 1
            return self._apply_held(k)
        return self.apply(k, u, fault, checked=True)

    def _apply_held(self, k: int) -> bool:
        """deadline = "hold": the late command if its tick has come, else the previous voltage."""
        if self.late is not None and self.late[0] == k:
            v = self._actuate(self.late[1], k)
            self.late = None
        else:
            v = self.previous_v
        return self._drive(k, v)

    def _drive(self, k: int, v) -> bool:
        """Put ``v`` on the motor(s) through the input model and advance the plant one period."""
        inputs = self.inputs
        inputs[:] = v
        self.previous_v = v
        if self.input_model is not None:
            inputs[:] = self.input_model(inputs.copy(), self.true_params)
        self.U[k] = inputs
        diverged = self.plant.advance(inputs, self.n_sub, self.torques[k])
        if diverged is not None and not self.ended:
            self._stop(Event((k + 1) * self.T, Status.DIVERGED, diverged.detail), k + 1)
        return not self.ended

    # --- the end ---------------------------------------------------------------------------------
    def finish(self) -> Trajectory:
        """Record the last state, check it, and build the Trajectory."""
        ticks = self.ticks
        x_end = self.X[ticks] = self.plant.state()
        if self.status == Status.COMPLETED:
            tripped = self._tripped(x_end, ticks * self.T)
            if tripped is not None:
                self._stop(tripped, ticks)
        scenario, device, context = self.scenario, self.device, self.context
        metadata = {
            "scenario_id": scenario.id,
            "scenario": scenario.to_dict(),
            "scenario_hash": scenario.spec_hash(),
            "device": device.name,
            "simulator": scenario.simulator,
            "columns": {
                "x": list(device.state_names),
                "y": list(device.measurement_labels),
                "u": list(device.inputs),
            },
            "angle_columns": [i for i, channel in enumerate(device.state) if channel.angle],
            "deadline": scenario.deadline,
            "controller": self.controller_name,
            "controller_options": self.user_options,
            "device_tuning": dict(device.baseline_tuning.get(self.controller_name, {})),
            "seed": self.seed,
            "physics_timestep": self.plant.timestep,
            "substeps": self.n_sub,
            "true_params": self.plant.params.as_dict(),
            "prior_params": context.prior.as_dict(),
            "environment": environment_metadata(),
        }
        single = self.n_inputs == 1
        u_cmd, u = self.U_cmd[:ticks], self.U[:ticks]
        return Trajectory(
            t=self.times[: ticks + 1].copy(),
            x=self.X[: ticks + 1].copy(),
            y=self.Y[:ticks].copy(),
            u_cmd=(u_cmd[:, 0] if single else u_cmd).copy(),
            u_applied=(u[:, 0] if single else u).copy(),
            reference=self.reference[: ticks + 1].copy(),
            compute_time=self.C[:ticks].copy(),
            internals={k: v[:ticks].copy() for k, v in self.internals.items()},
            events=list(self.events),
            status=self.status,
            metadata=metadata,
        )


def run(
    scenario: Scenario,
    make_controller: Callable[[ControllerContext], Controller],
    seed: int = 0,
    *,
    controller_name: str = "controller",
    controller_options=None,
) -> Trajectory:
    """Run one episode and return its Trajectory (faults, trips and divergence are recorded, never raised)."""
    loop = EpisodeLoop(scenario, make_controller, seed, controller_name=controller_name, controller_options=controller_options)
    for k in range(loop.n):
        if loop.ended or not loop.tick(k):
            break
    return loop.finish()
