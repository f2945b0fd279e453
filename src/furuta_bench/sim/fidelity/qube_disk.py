"""Open-loop fidelity of the QUBE disk: MuJoCo against its analytic model and the exact ZOH solution.

One source for the tests' bounds (``tests/test_qube_disk.py``) and the numbers of ``docs/qube_disk.md``
(``benchmarks/docs_parts/qube_disk.py``): the same random voltage steps through MuJoCo, through the analytic
model integrated the way MuJoCo integrates (RK4 at its 1 ms step), and through the linear model's exact
zero-order-hold solution (what separates RK4's own error from a model difference).
"""

from __future__ import annotations

import mujoco
import numpy as np

from furuta_bench.devices.furuta.dynamics import discretize_zoh
from furuta_bench.devices.mjcf import ModelOptions, load_model
from furuta_bench.devices.qube_disk.dynamics import analytic_model
from furuta_bench.devices.qube_disk.params import QUBE_DISK, DiskParams


def random_steps(seed: int = 0, samples: int = 3000, hold: int = 50) -> np.ndarray:
    """Random +-10 V voltages, each held ``hold`` samples (``samples`` in all)."""
    return np.repeat(np.random.default_rng(seed).uniform(-10.0, 10.0, samples // hold), hold)


def mujoco_open_loop(voltages, options: ModelOptions | None = None, params: DiskParams = QUBE_DISK, period: float = 1e-3) -> np.ndarray:
    """MuJoCo's ``[theta, dtheta]`` of the disk after each voltage held ``period``, from rest (row 0: the start)."""
    model, _ = load_model("qube_disk", params, options=options or ModelOptions())
    data = mujoco.MjData(model)
    substeps = int(round(period / model.opt.timestep))
    states = np.zeros((len(voltages) + 1, 2))
    for k, voltage in enumerate(voltages):
        data.ctrl[0] = voltage
        mujoco.mj_step(model, data, nstep=substeps)
        states[k + 1] = data.qpos[0], data.qvel[0]
    return states


def rk4_open_loop(model, voltages, h: float = 1e-3) -> np.ndarray:
    """``model`` (an analytic disk model) integrated by classical RK4 at ``h``, from rest, the voltage held per step."""
    x, states, no_torque = np.zeros(2), np.zeros((len(voltages) + 1, 2)), np.zeros(1)
    for k, voltage in enumerate(voltages):
        u = np.array([voltage])
        k1 = model.f(x, u, no_torque)
        k2 = model.f(x + 0.5 * h * k1, u, no_torque)
        k3 = model.f(x + 0.5 * h * k2, u, no_torque)
        k4 = model.f(x + h * k3, u, no_torque)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        states[k + 1] = x
    return states


def zoh_open_loop(voltages, params: DiskParams = QUBE_DISK, h: float = 1e-3) -> np.ndarray:
    """The linear model's exact zero-order-hold solution at ``h``, from rest (RK4's reference)."""
    A_d, B_d = discretize_zoh(*analytic_model(params).linear(), h)
    x, states = np.zeros(2), [np.zeros(2)]
    for voltage in voltages:
        x = A_d @ x + B_d[:, 0] * voltage
        states.append(x)
    return np.array(states)
