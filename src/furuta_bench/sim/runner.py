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
(:mod:`furuta_bench.core.interrupts`), the episode's wall-time limit
(:mod:`furuta_bench.core.time_limit`) and a ConfigError from the factory (bad options) propagate.
A contestant's ``os.fork()`` child that returns into the loop is ended (:func:`leave_if_forked`).

The loop knows nothing of MuJoCo: it drives a :class:`~furuta_bench.sim.plant.Plant` (MuJoCo or a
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
import os
import time
import traceback
from collections.abc import Callable

import numpy as np

from furuta_bench.core import numeric_env
from furuta_bench.core.errors import ConfigError
from furuta_bench.core.events import Event, Status
from furuta_bench.core.interrupts import is_real_interrupt
from furuta_bench.core.time_limit import EpisodeTimeLimit
from furuta_bench.interfaces import Controller, ControllerContext
from furuta_bench.sim.plant import Plant, make_plant
from furuta_bench.sim.scenarios import Scenario
from furuta_bench.sim.trajectory import Trajectory, environment_metadata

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
        tracked_limit=scenario.tracked_limit,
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
        try:
            finite = math.isfinite(u)
        except OverflowError:  # an int beyond any float (10**400): no voltage either
            return f"step() returned a number too large for a float ({len(str(abs(int(u))))} digits)"
        if not finite:
            return f"step() returned a non-finite voltage {u!r}"
        return None
    if not isinstance(u, np.ndarray) or u.shape != (n_inputs,) or u.dtype.kind not in "fiu":
        shape = getattr(u, "shape", None)
        return f"step() must return a real array of shape ({n_inputs},), got {type(u).__name__} with shape {shape}: {u!r}"
    for value in u.tolist():  # (plain floats: numpy's isfinite costs more than the loop for a few entries)
        if not -math.inf < value < math.inf:  # also true for NaN
            return f"step() returned a non-finite command {u!r}"
    return None


getpid = os.getpid


def _not_a_fault(error: BaseException) -> bool:
    """Exceptions a controller's call lets through instead of faulting its episode: a person's
    Ctrl-C or SIGTERM (:mod:`furuta_bench.core.interrupts`) and the episode's wall-time limit
    (:mod:`furuta_bench.core.time_limit`)."""
    return isinstance(error, EpisodeTimeLimit) or (isinstance(error, KeyboardInterrupt) and is_real_interrupt())


def leave_if_forked(pid: int) -> None:
    """End this process at once when it is not ``pid``: a contestant called ``os.fork()`` and its
    child returned into the judge's loop. Carrying on would run the episode twice, print its table
    twice and write its folder from two processes (and, on a pool, leave a copy of the worker that
    keeps the pool's pipes open); ``os._exit`` skips the parent's buffers, handlers and files."""
    if os.getpid() != pid:
        os._exit(0)


class EpisodeLoop:
    """One episode's loop, in three parts short enough to read at once: setup, tick, finish.

    Everything constant over the episode is resolved here once (bound methods, the watchdogs'
    indices and limits, the disturbance schedule as per-tick Python floats and torque rows), so
    a tick is plain float arithmetic around the controller's and the plant's calls, and writes
    its record into preallocated arrays.
    """

    def __init__(
        self,
        scenario: Scenario,
        make_controller: Callable[[ControllerContext], Controller],
        seed: int,
        *,
        controller_name: str,
        controller_options=None,
        plant: Plant | None = None,
    ) -> None:
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ConfigError(f"seed: expected a whole number >= 0, got {seed!r}")
        self.scenario, self.seed, self.controller_name = scenario, seed, controller_name
        self.user_options = dict(controller_options or {})
        device = self.device = scenario.device
        if plant is None:
            plant = make_plant(device, scenario.true_params(), scenario.simulator, scenario.physics_timestep)
        elif not isinstance(plant, Plant):
            raise ConfigError(f"plant: expected a furuta_bench Plant (reset, state, advance, timestep, params), got {type(plant).__name__}")
        self.plant = plant
        self.T = T = scenario.control_period
        self.n_sub = substeps_per_period(T, self.plant.timestep)
        self.n = n = episode_ticks(scenario.duration, T)
        sensor_stream, _spare = np.random.SeedSequence(seed).spawn(2)
        self.sensor = device.make_sensor(scenario.sensor, T, np.random.default_rng(sensor_stream), self.plant.params)
        self.context = controller_context(scenario, self.user_options, controller_name)
        self.events: list[Event] = []
        self._pid = os.getpid()  # a contestant's fork that returns into this loop is ended (leave_if_forked)
        self.fault_traceback: str | None = None
        """The traceback of the exception that ended the episode as a controller fault (kept in ``trajectory.json``)."""
        self.status = Status.COMPLETED
        self.ticks = n
        self.ended = False
        self.controller = self._build(make_controller)
        self.internals_of = getattr(self.controller, "internals", None)
        self.hold = scenario.deadline == "hold"
        self.busy_until = 0  # deadline = "hold": no step call before this tick
        self.late: tuple[int, object] | None = None  # (tick, command) of a late step's output
        self.n_inputs = n_inputs = device.n_inputs
        self._single = n_inputs == 1
        self.previous_v = 0.0 if self._single else [0.0] * n_inputs

        self.times = np.arange(n + 1) * T
        self.reference = np.asarray(self.context.reference(self.times), dtype=float)
        profiles = disturbance_profiles(scenario, n)
        self.v_dist = profiles["voltage"]
        self.torques = np.column_stack([profiles[d.kind] for d in device.disturbances]) if device.disturbances else np.zeros((n, 0))
        # Per tick: the added volts as a float, the torque row or None when it is all zero (the plant then holds none).
        self._v_dist = self.v_dist.tolist()
        self._torque_rows: list[np.ndarray | None] = [None] * n
        for k in np.flatnonzero(self.torques.any(axis=1)).tolist():
            self._torque_rows[k] = self.torques[k]
        self.v_limit = self.context.voltage_limit
        self.watchdogs = [(device.index(w.channel), w) for w in scenario.watchdogs()]
        self._watchdog_limits = tuple((index, w.limit) for index, w in self.watchdogs)
        self.pending: list = [0.0 if self._single else [0.0] * n_inputs] * scenario.actuator.delay_periods
        self.inputs = np.zeros(n_inputs)
        self.input_model = device.input_model
        self.true_params = self.plant.params

        n_y = len(device.measurement_labels)
        self.X = np.full((n + 1, device.n_state), np.nan)
        self.Y = np.full((n, n_y), np.nan)
        self.U_cmd = np.full((n, n_inputs), np.nan)
        self.U = np.full((n, n_inputs), np.nan)
        self.C = np.full(n, np.nan)
        self.internals: dict[str, np.ndarray] = {}
        self._internal_keys: tuple = ()  # the names of the last internals() call, and their columns
        self._internal_columns: list[np.ndarray] = []
        self._internal_ticks: list[int] = []  # ticks and float values kept for the columns
        self._internal_rows: list[tuple[float, ...]] = []

        self.plant.reset(scenario.initial_state)
        self.sensor.reset(np.asarray(scenario.initial_state, dtype=float))
        self._state, self._measure, self._advance = self.plant.state, self.sensor.measure, self.plant.advance
        self._step = self.controller.step if self.controller is not None else None

    def _build(self, make_controller) -> Controller | None:
        """The controller from its factory, reset; None (and the episode ended) when either raised."""
        stage = "the factory"
        try:
            controller = make_controller(self.context)
            leave_if_forked(self._pid)
            stage = "reset()"
            controller.reset()
            leave_if_forked(self._pid)
            return controller
        except ConfigError:
            raise  # bad options are bad input, not a controller fault
        except BaseException as error:
            if _not_a_fault(error):
                raise
            self.fault_traceback = "".join(traceback.format_exception(error))
            self.stop(Event(0.0, Status.CONTROLLER_FAULT, f"{stage} raised {type(error).__name__}: {error}"), 0)
            return None

    # --- one tick ------------------------------------------------------------------------------
    def stop(self, event: Event, ticks: int) -> None:
        """End the episode after ``ticks`` ticks with ``event`` (its kind becomes the status): the
        runner's own watchdogs, faults and divergence, or a driver's rule (the Gymnasium ``-v2``
        balance band); :meth:`finish` then builds the Trajectory up to that tick."""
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

    def _log_internals(self, k: int) -> str | None:
        """Record the controller's internals of tick ``k``. A tick whose names are the last tick's,
        each value a float, is kept as a row and written to the columns in one go later
        (:meth:`_flush_internals`); anything else is written value by value at once (where a
        value that is no number raises, and so faults, as before)."""
        try:
            values = self.internals_of()
            if type(values) is dict and not values and not self._internal_keys:  # nothing exposed, as last tick
                return None
            items = values.items()
            keys = tuple(values)
            if keys == self._internal_keys:
                row = tuple(values.values())
                for value in row:
                    if type(value) is not float:
                        break
                else:
                    self._internal_ticks.append(k)
                    self._internal_rows.append(row)
                    return None
                self._flush_internals()
                for column, value in zip(self._internal_columns, row):
                    column[k] = value
            else:
                self._flush_internals()
                columns, used = self.internals, []
                for key, value in items:
                    column = columns.get(key)
                    if column is None:
                        column = columns[key] = np.full(self.n, np.nan)
                    used.append(column)
                    column[k] = value
                self._internal_keys, self._internal_columns = keys, used
        except Exception as error:
            return f"internals() failed: {type(error).__name__}: {error}"
        return None

    def _flush_internals(self) -> None:
        """Write the kept rows of internals into their columns."""
        if self._internal_rows:
            ticks, block = np.array(self._internal_ticks), np.array(self._internal_rows)
            for j, column in enumerate(self._internal_columns):
                column[ticks] = block[:, j]
            self._internal_ticks, self._internal_rows = [], []

    def _actuate(self, u, k: int):
        """Saturate, delay, add the voltage disturbance and clamp: the voltage(s) on the terminals
        (a float for a one-input device, else a list of floats; ``u`` passed :func:`command_error`).
        Each clamp is ``min(max(u, -limit), limit)``, written out (no call per value)."""
        high = self.v_limit
        low = -high
        added = self._v_dist[k]
        if self._single:
            u = float(u)
            u = low if u < low else high if u > high else u
            if self.pending:
                self.pending.append(u)
                u = self.pending.pop(0)
            u += added
            return low if u < low else high if u > high else u
        saturated = [low if value < low else high if value > high else value for value in u.tolist()]
        if self.pending:
            self.pending.append(saturated)
            saturated = self.pending.pop(0)
        out = []
        for value in saturated:
            value += added
            out.append(low if value < low else high if value > high else value)
        return out

    def observe(self, k: int) -> np.ndarray | None:
        """Tick ``k``'s first half: read the state, check the watchdogs, measure. None when the
        episode has ended (a watchdog tripped). Drivers other than :meth:`tick` (the Gymnasium
        environment) call this, then :meth:`apply`."""
        x = self.X[k] = self._state()
        for index, limit in self._watchdog_limits:
            if abs(float(x[index])) > limit:
                self.stop(self._tripped(x, k * self.T), k)
                return None
        y = self.Y[k] = self._measure(x)
        return y

    def apply(self, k: int, u, fault: str | None = None, *, checked: bool = False) -> bool:
        """Tick ``k``'s second half for command ``u``: the guard (an invalid command or a ``fault``
        ends the episode with 0 V), saturation, delay, disturbances, the plant's substeps.
        False when the episode has ended. ``checked``: ``u`` already passed :func:`command_error`."""
        if fault is None and not checked:
            fault = command_error(u, self.n_inputs)
        if fault is None:
            self.U_cmd[k] = u
            return self._drive(k, self._actuate(u, k))
        # the fault guard: 0 V at once (nothing queued is applied), and the episode ends
        self.U_cmd[k] = np.nan
        self.stop(Event(k * self.T, Status.CONTROLLER_FAULT, fault + ("; 0 V applied" if "non-finite" in fault else "")), k + 1)
        self._drive(k, 0.0 if self._single else [0.0] * self.n_inputs)
        return False

    def tick(self, k: int) -> bool:
        """Run control tick ``k`` with the controller; False when the episode has ended."""
        y = self.observe(k)
        if y is None:
            return False
        if self.hold and k < self.busy_until:  # deadline = "hold": still computing
            return self._apply_held(k)
        clock = time.perf_counter_ns
        start = clock()
        try:
            u = self._step(y, k * self.T)
        except BaseException as error:  # a crashing controller is a result, not a crashed benchmark
            if _not_a_fault(error):
                raise
            elapsed = self.C[k] = (clock() - start) * 1e-9
            u, fault = None, f"step() raised {type(error).__name__}: {error}"
            self.fault_traceback = "".join(traceback.format_exception(error))
        else:
            elapsed = self.C[k] = (clock() - start) * 1e-9
            if getpid() != self._pid:
                leave_if_forked(self._pid)
            fault = command_error(u, self.n_inputs)
            if fault is not None:
                u = None
        if self.internals_of is not None:
            internals_fault = self._log_internals(k)
            if internals_fault and fault is None:
                u, fault = None, internals_fault
        if fault is None and self.hold and elapsed > self.T:
            self.U_cmd[k] = u
            missed = math.ceil(elapsed / self.T) - 1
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
        self.previous_v = v
        if self.input_model is not None:  # it gets its own array of the volts
            inputs[:] = self.input_model(np.array((v,) if self._single else v), self.true_params)  # v: floats
        elif self._single:
            inputs[0] = v
        else:
            inputs[:] = v
        self.U[k] = inputs
        diverged = self._advance(inputs, self.n_sub, self._torque_rows[k])
        if diverged is not None and not self.ended:
            self.stop(Event((k + 1) * self.T, Status.DIVERGED, diverged.detail), k + 1)
        return not self.ended

    # --- the end ---------------------------------------------------------------------------------
    def finish(self) -> Trajectory:
        """Record the last state, check it, and build the Trajectory."""
        self._flush_internals()
        ticks = self.ticks
        x_end = self.X[ticks] = self.plant.state()
        if self.status == Status.COMPLETED:
            tripped = self._tripped(x_end, ticks * self.T)
            if tripped is not None:
                self.stop(tripped, ticks)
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
            "numeric_environment": _numeric_environment(),
        }
        if self.fault_traceback is not None:
            metadata["controller_traceback"] = self.fault_traceback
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
    plant: Plant | None = None,
) -> Trajectory:
    """Run one episode and return its Trajectory (faults, trips and divergence are recorded, never raised).

    ``plant``: the plant to drive (any :class:`~furuta_bench.sim.plant.Plant`; default: the one the
    scenario's ``simulator`` names, with its true parameters). It must be reset-able to the
    scenario's initial state and advance in the device's input layout."""
    loop = EpisodeLoop(scenario, make_controller, seed, controller_name=controller_name, controller_options=controller_options, plant=plant)
    for k in range(loop.n):
        if loop.ended or not loop.tick(k):
            break
    return loop.finish()


def _numeric_environment() -> dict[str, object]:
    """The numeric environment this episode really ran in (:mod:`furuta_bench.core.numeric_env`); outside the pin,
    one line says so, once per process."""
    record = numeric_env.current()
    numeric_env.notice_once(record)
    return record
