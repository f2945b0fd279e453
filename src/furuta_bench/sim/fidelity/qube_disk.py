"""Open-loop fidelity of the QUBE disk: MuJoCo against its analytic model and the exact ZOH solution.

One source for the tests' bounds (``tests/test_qube_disk.py``) and the numbers of ``docs/qube_disk.md``
(``benchmarks/docs_parts/qube_disk.py``): the same random voltage steps through MuJoCo, through the analytic
model integrated the way MuJoCo integrates (RK4 at its 1 ms step), and through the linear model's exact
zero-order-hold solution (what separates RK4's own error from a model difference).
"""

from __future__ import annotations

import numpy as np

from furuta_bench.devices.furuta.dynamics import discretize_zoh
from furuta_bench.devices.mjcf import ModelOptions
from furuta_bench.devices.qube_disk.dynamics import analytic_model
from furuta_bench.devices.qube_disk.params import QUBE_DISK, DiskParams
from furuta_bench.sim.fidelity import open_loop
from furuta_bench.sim.plant import AnalyticPlant, MujocoPlant


def random_steps(seed: int = 0, samples: int = 3000, hold: int = 50) -> np.ndarray:
    """Random +-10 V voltages, each held ``hold`` samples (``samples`` in all)."""
    return np.repeat(np.random.default_rng(seed).uniform(-10.0, 10.0, samples // hold), hold)


def mujoco_open_loop(voltages, options: ModelOptions | None = None, params: DiskParams = QUBE_DISK, period: float = 1e-3) -> np.ndarray:
    """MuJoCo's ``[theta, dtheta]`` of the disk after each voltage held ``period``, from rest (row 0: the start)."""
    plant = MujocoPlant("qube_disk", params, options=options or ModelOptions())
    return open_loop(plant, np.zeros(2), np.asarray(voltages, dtype=float)[:, None], int(round(period / plant.timestep)), divergence="raise")


def rk4_open_loop(variant: str, voltages, params: DiskParams = QUBE_DISK, h: float = 1e-3) -> np.ndarray:
    """The analytic disk model ``variant`` integrated by classical RK4 at ``h`` (the analytic plant), from rest, the voltage held per step."""
    plant = AnalyticPlant("qube_disk", params, variant=variant, timestep=h)
    return open_loop(plant, np.zeros(2), np.asarray(voltages, dtype=float)[:, None], 1, divergence="raise")


def zoh_open_loop(voltages, params: DiskParams = QUBE_DISK, h: float = 1e-3) -> np.ndarray:
    """The linear model's exact zero-order-hold solution at ``h``, from rest (RK4's reference)."""
    A_d, B_d = discretize_zoh(*analytic_model(params).linear(), h)
    x, states = np.zeros(2), [np.zeros(2)]
    for voltage in voltages:
        x = A_d @ x + B_d[:, 0] * voltage
        states.append(x)
    return np.array(states)
