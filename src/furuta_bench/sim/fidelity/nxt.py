"""MuJoCo NXT versus its analytic model: open-loop runs, wheel slip, upright linearisation.

Used by tests/test_nxt.py and docs/nxt.md. ``slip`` is the distance the tyres' contact points
slide on the floor (the wheel's material point at the floor, ``v_centre + omega x (p - c)``,
integrated over time, both wheels summed); ``rolled`` is the distance their centres travel.
Rolling without slip means ``slip / rolled`` near 0 (issue 12 asks for <= 1 %).
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from furuta_bench.devices.mjcf import ModelOptions
from furuta_bench.devices.nxt.mjcf import NXTStateCodec, load_nxt_model
from furuta_bench.devices.nxt.params import NXTParams
from furuta_bench.sim.fidelity import open_loop
from furuta_bench.sim.plant import AnalyticPlant

__all__ = [
    "OpenLoopRun",
    "run_mujoco",
    "run_analytic",
    "LINEARIZATION_OPTIONS",
    "mujoco_linearization",
    "reduced_pitch_wheel",
    "WheelSlipMeter",
]


@dataclasses.dataclass(frozen=True)
class OpenLoopRun:
    """States at every physics step after the start, ``(n_steps, 6)``, and the slip record."""

    t: np.ndarray
    x: np.ndarray
    slip: float = 0.0
    rolled: float = 0.0

    @property
    def slip_ratio(self) -> float:
        return self.slip / self.rolled if self.rolled > 0.0 else 0.0


class WheelSlipMeter:
    """Accumulates slip and rolled distance of both wheels, one call per physics step."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self._bodies = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in ("wheel_left", "wheel_right")]
        self._model = model
        self._velocity = np.zeros(6)
        self.slip = 0.0
        self.rolled = 0.0

    def update(self, data: mujoco.MjData, dt: float) -> None:
        velocity = self._velocity
        for body in self._bodies:
            mujoco.mj_objectVelocity(self._model, data, mujoco.mjtObj.mjOBJ_BODY, body, velocity, 0)
            wx, wy = float(velocity[0]), float(velocity[1])
            vx, vy = float(velocity[3]), float(velocity[4])
            height = float(data.xpos[body][2])  # the centre above the floor plane z = 0
            # contact point p = (c_x, c_y, 0): v_p = v_c + omega x (p - c) = v_c + omega x (0, 0, -height)
            self.slip += math.hypot(vx - height * wy, vy + height * wx) * dt
            self.rolled += math.hypot(vx, vy) * dt


def run_mujoco(params: NXTParams, x0: np.ndarray, u: np.ndarray, duration: float, options: ModelOptions = ModelOptions()) -> OpenLoopRun:
    """Constant voltages ``u = [v_l, v_r]`` from state ``x0`` on the MJCF robot."""
    model = load_nxt_model(params, options)
    data = mujoco.MjData(model)
    codec = NXTStateCodec().bind(model)
    codec.write(data, np.asarray(x0, dtype=float))
    mujoco.mj_forward(model, data)
    data.ctrl[:] = u
    meter = WheelSlipMeter(model)
    h = model.opt.timestep
    n = int(round(duration / h))
    states = np.empty((n, 6))
    for k in range(n):
        mujoco.mj_step(model, data)
        meter.update(data, h)
        states[k] = codec.read(data)
    return OpenLoopRun(t=h * np.arange(1, n + 1), x=states, slip=meter.slip, rolled=meter.rolled)


def run_analytic(params: NXTParams, x0: np.ndarray, u: np.ndarray, duration: float, step: float = 1e-3, variant: str = "nonlinear") -> OpenLoopRun:
    """The same run on the analytic model, fixed-step RK4 (as the analytic plant integrates)."""
    plant = AnalyticPlant("nxt", params, variant=variant, timestep=step)
    n = int(round(duration / step))
    states = open_loop(plant, x0, np.tile(np.asarray(u, dtype=float), (n, 1)), 1)
    return OpenLoopRun(t=step * np.arange(1, n + 1), x=states[1:])


LINEARIZATION_OPTIONS = ModelOptions(integrator="Euler", timestep=1e-4)
"""``mjd_transitionFD`` does not support RK4; semi-implicit Euler at 0.1 ms puts the first-order
error of ``log(lambda) / h`` at ~0.1 % of the 7.4 rad/s pitch pole."""


def mujoco_linearization(params: NXTParams, options: ModelOptions = LINEARIZATION_OPTIONS) -> tuple[np.ndarray, np.ndarray, float]:
    """``(A_d, B_d, h)``: MuJoCo's discrete transition Jacobians at upright rest (``mjd_transitionFD``).

    Shapes ``(2 nv, 2 nv)`` and ``(2 nv, 2)`` over MuJoCo's own coordinates (slides, yaw, pitch,
    wheels and their rates), centred finite differences, taken at the settled contact.
    """
    model = load_nxt_model(params, options)
    data = mujoco.MjData(model)
    codec = NXTStateCodec().bind(model)
    codec.write(data, np.zeros(6))
    mujoco.mj_forward(model, data)
    nv, nu = model.nv, model.nu
    A = np.zeros((2 * nv + model.na, 2 * nv + model.na))
    B = np.zeros((2 * nv + model.na, nu))
    mujoco.mjd_transitionFD(model, data, 1e-7, True, A, B, None, None)
    return A, B, float(model.opt.timestep)


def reduced_pitch_wheel(model_A: np.ndarray, model_B: np.ndarray, h: float) -> tuple[float, np.ndarray]:
    """MuJoCo's unstable pitch pole (rad/s) and the input columns of ``[theta'', psi'']`` (per volt).

    The pole is ``log(lambda) / h`` of the largest real discrete eigenvalue; the input columns are
    the velocity rows of ``B_d / h`` mapped to ``theta = (q_l + q_r) / 2 + psi`` and ``psi``
    (MuJoCo's dofs: x, y, z, yaw, pitch, wheel_left, wheel_right). Shape ``(2, 2)``: rows
    ``[theta'', psi'']``, columns ``[v_l, v_r]``.
    """
    nv = model_A.shape[0] // 2
    eigenvalues = np.linalg.eigvals(model_A)
    real = eigenvalues[np.abs(eigenvalues.imag) < 1e-9].real
    pole = float(np.log(real.max()) / h)
    pitch, left, right = 4, 5, 6
    velocity_rows = model_B[nv:, :] / h
    psi_dd = velocity_rows[pitch]
    theta_dd = 0.5 * (velocity_rows[left] + velocity_rows[right]) + psi_dd
    return pole, np.vstack([theta_dd, psi_dd])


def closed_loop_slip(scenario, make_controller, seed: int = 0, controller_options=None) -> OpenLoopRun:
    """Slip of a whole scenario on the MuJoCo robot, the wheels metered at every physics step.

    The runner records only the six state channels, so this replays the same closed loop
    (sensor -> controller -> clamp -> PWM input model -> torque disturbances -> substeps) on its
    own ``MjData`` with a :class:`WheelSlipMeter`; the actuator delay and voltage disturbances of
    the scenario are not replayed (the NXT scenarios have none). Returns the states at the ticks.
    """
    from furuta_bench.devices import get_device
    from furuta_bench.sim.runner import (
        controller_context,
        disturbance_profiles,
        episode_ticks,
        substeps_per_period,
    )

    device = get_device(scenario.plant)
    params = scenario.true_params()
    options = ModelOptions(timestep=scenario.physics_timestep) if scenario.physics_timestep else ModelOptions()
    model = load_nxt_model(params, options)
    data = mujoco.MjData(model)
    codec = NXTStateCodec().bind(model)
    codec.write(data, np.asarray(scenario.initial_state, dtype=float))
    mujoco.mj_forward(model, data)
    streams = np.random.SeedSequence(seed).spawn(2)
    sensor = device.make_sensor(scenario.sensor, scenario.control_period, np.random.default_rng(streams[0]))
    sensor.reset(np.asarray(scenario.initial_state, dtype=float))
    controller = make_controller(controller_context(scenario, controller_options))
    controller.reset()
    n = episode_ticks(scenario.duration, scenario.control_period)
    n_sub = substeps_per_period(scenario.control_period, float(model.opt.timestep))
    profiles = disturbance_profiles(scenario, n)
    dofs = {d.kind: int(model.jnt_dofadr[model.joint(d.joint).id]) for d in device.disturbances}
    limit = scenario.voltage_limit()
    meter = WheelSlipMeter(model)
    h = float(model.opt.timestep)
    states = np.empty((n, 6))
    for k in range(n):
        x = codec.read(data)
        states[k] = x
        if abs(x[1]) > device.watchdog("fall").limit:
            return OpenLoopRun(t=scenario.control_period * np.arange(k + 1), x=states[: k + 1], slip=meter.slip, rolled=meter.rolled)
        u = np.clip(np.asarray(controller.step(sensor.measure(x), k * scenario.control_period), dtype=float), -limit, limit)
        data.ctrl[:] = device.input_model(u, params)
        data.qfrc_applied[:] = 0.0
        for kind, dof in dofs.items():
            if kind in profiles:
                data.qfrc_applied[dof] = profiles[kind][k]
        for _ in range(n_sub):
            mujoco.mj_step(model, data)
            meter.update(data, h)
    return OpenLoopRun(t=scenario.control_period * np.arange(n), x=states, slip=meter.slip, rolled=meter.rolled)
