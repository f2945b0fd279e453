"""The fixed-rate closed loop: one scenario, one controller, one seed -> a Trajectory.

Per control tick ``k`` (time ``t = k T``)::

    measure -> timed controller.step -> guard (non-finite -> fault, 0 V, episode ends)
    -> saturate to the voltage limit -> delay (whole periods) -> add voltage disturbance and
    clamp (the amplifier) -> torque disturbances -> ``T / h`` physics substeps, voltage held

The physics step ``h`` must divide ``T`` exactly (ConfigError otherwise). The plant's
watchdog trips the episode when ``|theta|`` exceeds the scenario's ``arm_trip``; a non-finite or
exploding state ends it as ``diverged`` (MuJoCo's auto-reset is disabled, so it cannot hide).
Nothing inside the loop touches files; every random stream comes from one ``SeedSequence``, so
the same scenario, controller and seed give bit-identical arrays.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import mujoco
import numpy as np

from furuta_bench.errors import ConfigError
from furuta_bench.interfaces import Controller, ControllerContext
from furuta_bench.mjcf import ModelOptions
from furuta_bench.plant import MujocoPlant
from furuta_bench.scenarios import Scenario
from furuta_bench.sensors import Sensor
from furuta_bench.trajectory import Trajectory, environment_metadata

__all__ = ["controller_context", "substeps_per_period", "episode_ticks", "disturbance_profiles", "run"]

_HUGE = 1e8  # rad or rad/s: a state beyond this has diverged


def controller_context(scenario: Scenario, options=None) -> ControllerContext:
    """The context a controller gets for a scenario (prior model, period, limit, reference)."""
    return ControllerContext(
        plant=scenario.plant,
        prior=scenario.prior_params(),
        control_period=scenario.control_period,
        voltage_limit=scenario.voltage_limit(),
        reference=scenario.reference(),
        measured_velocities=scenario.sensor.velocity != "none",
        theta_limit=scenario.theta_limit,
        options=dict(options or {}),
    )


def substeps_per_period(control_period: float, physics_timestep: float) -> int:
    """``T / h`` as an integer; raises ConfigError unless ``h`` divides ``T`` exactly."""
    ratio = control_period / physics_timestep
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise ConfigError(
            f"control period {control_period:g} s is not a whole multiple of the physics step {physics_timestep:g} s"
        )
    return n


def episode_ticks(duration: float, control_period: float) -> int:
    """Number of control ticks; the duration must be a whole number of periods (ConfigError)."""
    ratio = duration / control_period
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise ConfigError(f"duration {duration:g} s is not a whole number of control periods of {control_period:g} s")
    return n


def disturbance_profiles(scenario: Scenario, n: int) -> dict[str, np.ndarray]:
    """Per tick: added voltage (V) and the average arm / pendulum torque over the tick (N m).

    A pulse that covers part of a tick contributes its overlap, so every pulse's impulse is
    applied exactly even when its edges fall between ticks.
    """
    T = scenario.control_period
    starts = np.arange(n) * T
    profiles = {kind: np.zeros(n) for kind in ("voltage", "arm_torque", "pendulum_torque")}
    for d in scenario.disturbances:
        overlap = np.clip(np.minimum(starts + T, d.time + d.duration) - np.maximum(starts, d.time), 0.0, None)
        profiles[d.kind] += d.magnitude * overlap / T
    return profiles


def run(
    scenario: Scenario,
    make_controller: Callable[[ControllerContext], Controller],
    seed: int = 0,
    *,
    controller_name: str = "controller",
    controller_options=None,
) -> Trajectory:
    """Run one episode and return its Trajectory (faults are recorded, never raised)."""
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed: expected a whole number >= 0, got {seed!r}")
    options = ModelOptions(timestep=scenario.physics_timestep)
    plant = MujocoPlant(scenario.plant, scenario.true_params(), options=options)
    model, data = plant.model, plant.data
    T = scenario.control_period
    n_sub = substeps_per_period(T, plant.timestep)
    n = episode_ticks(scenario.duration, T)
    sensor_stream, _spare = np.random.SeedSequence(seed).spawn(2)
    sensor = Sensor(scenario.sensor, T, np.random.default_rng(sensor_stream))
    context = controller_context(scenario, controller_options)
    controller = make_controller(context)
    controller.reset()
    internals_of = getattr(controller, "internals", None)

    times = np.arange(n + 1) * T
    reference = np.asarray(context.reference(times), dtype=float)
    disturbances = disturbance_profiles(scenario, n)
    v_dist, tau_arm, tau_pend = disturbances["voltage"], disturbances["arm_torque"], disturbances["pendulum_torque"]
    v_limit = context.voltage_limit
    arm_trip = scenario.arm_trip
    delay = scenario.actuator.delay_periods
    pending = [0.0] * delay  # commands waiting to reach the amplifier

    X = np.full((n + 1, 4), np.nan)
    Y = np.full((n, 4), np.nan)
    U_cmd = np.full(n, np.nan)
    U = np.full(n, np.nan)
    C = np.full(n, np.nan)
    internals: dict[str, np.ndarray] = {}
    events: list[dict] = []
    status = "completed"

    plant.reset(scenario.initial_state)
    sensor.reset(scenario.initial_state)
    qpos, qvel, ctrl, qfrc = data.qpos, data.qvel, data.ctrl, data.qfrc_applied
    step = controller.step
    clock = time.perf_counter_ns
    bad_qacc = data.warning[mujoco.mjtWarning.mjWARN_BADQACC]
    ticks = n
    for k in range(n):
        theta, alpha, dtheta, dalpha = float(qpos[0]), float(qpos[1]), float(qvel[0]), float(qvel[1])
        X[k] = (theta, alpha, dtheta, dalpha)
        t = k * T
        if bad_qacc.number or not (abs(theta) < _HUGE and abs(alpha) < _HUGE and abs(dtheta) < _HUGE and abs(dalpha) < _HUGE):
            status = "diverged"
            detail = "MuJoCo warned of a bad acceleration" if bad_qacc.number else "non-finite or exploding state"
            events.append({"time": t, "kind": "diverged", "detail": detail})
            ticks = k
            break
        if abs(theta) > arm_trip:
            status = "arm_trip"
            events.append({"time": t, "kind": "arm_trip", "detail": f"|theta| = {abs(theta):.3f} rad > {arm_trip:.3f} rad"})
            ticks = k
            break
        y = sensor.measure(X[k])
        Y[k] = y
        start = clock()
        try:
            u = float(step(y, t))
        except Exception as error:  # a crashing controller is a result, not a crashed benchmark
            u = math.nan
            events.append(
                {"time": t, "kind": "controller_fault", "detail": f"step() raised {type(error).__name__}: {error}"}
            )
        C[k] = (clock() - start) * 1e-9
        U_cmd[k] = u
        if internals_of is not None:
            try:
                for key, value in internals_of().items():
                    column = internals.get(key)
                    if column is None:
                        column = internals[key] = np.full(n, np.nan)
                    column[k] = value
            except Exception as error:
                u = math.nan
                events.append(
                    {"time": t, "kind": "controller_fault", "detail": f"internals() failed: {type(error).__name__}: {error}"}
                )
        if math.isfinite(u):
            u = min(max(u, -v_limit), v_limit)
            if delay:
                pending.append(u)
                u = pending.pop(0)
            v = min(max(u + v_dist[k], -v_limit), v_limit)
        else:  # the fault guard: 0 V at once (nothing queued is applied), and the episode ends
            status = "controller_fault"
            if not events or events[-1]["kind"] != "controller_fault":
                events.append({"time": t, "kind": "controller_fault", "detail": f"non-finite command {u!r}; 0 V applied"})
            v = 0.0
            ticks = k + 1
        U[k] = v
        ctrl[0] = v
        qfrc[0] = tau_arm[k]
        qfrc[1] = tau_pend[k]
        mujoco.mj_step(model, data, nstep=n_sub)
        if status != "completed":
            break
    X[ticks] = (float(qpos[0]), float(qpos[1]), float(qvel[0]), float(qvel[1]))
    if status == "completed" and (bad_qacc.number or not np.all(np.abs(X[ticks]) < _HUGE)):
        status = "diverged"
        events.append({"time": ticks * T, "kind": "diverged", "detail": "non-finite or exploding state"})
    elif status == "completed" and abs(X[ticks, 0]) > arm_trip:
        status = "arm_trip"
        events.append({"time": ticks * T, "kind": "arm_trip", "detail": f"|theta| = {abs(X[ticks, 0]):.3f} rad > {arm_trip:.3f} rad"})

    metadata = {
        "scenario_id": scenario.id,
        "scenario": scenario.to_dict(),
        "scenario_hash": scenario.spec_hash(),
        "controller": controller_name,
        "controller_options": dict(controller_options or {}),
        "seed": seed,
        "physics_timestep": plant.timestep,
        "substeps": n_sub,
        "true_params": plant.params.as_dict(),
        "prior_params": context.prior.as_dict(),
        "environment": environment_metadata(),
    }
    return Trajectory(
        t=times[: ticks + 1].copy(),
        x=X[: ticks + 1].copy(),
        y=Y[:ticks].copy(),
        u_cmd=U_cmd[:ticks].copy(),
        u_applied=U[:ticks].copy(),
        reference=reference[: ticks + 1].copy(),
        compute_time=C[:ticks].copy(),
        internals={k: v[:ticks].copy() for k, v in internals.items()},
        events=events,
        status=status,
        metadata=metadata,
    )
