"""Which MuJoCo integrator and timestep for the Furuta plants? (numbers in src/furuta_bench/models/README.md)

For each plant: free swing (0 V, motor shorted through the amplifier) from alpha = pi - 1 and
a +-2 V square wave, 1.5 s, simulated by MuJoCo with each integrator and step, compared with
the exact analytic model integrated by DOP853 at rtol 1e-11. Also: the motor inductance
option (dcmotor current state) at several steps, and what it changes in the motion.

Run:  python benchmarks/integrator_study.py
"""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np

from furuta_bench.devices.mjcf import ModelOptions
from furuta_bench.sim.plant import MujocoPlant, OdePlant

DURATION = 1.5
HOLD = 1e-3  # voltage is held per millisecond


def voltage_profile(kind: str, n: int) -> np.ndarray:
    if kind == "free swing":
        return np.zeros(n)
    return np.where((np.arange(n) // 200) % 2 == 0, 2.0, -2.0)  # 2.5 Hz square wave


def trajectory(plant, x0, volts, steps_per_hold: int) -> np.ndarray:
    plant.reset(x0)
    out = np.empty((len(volts), 4))
    for k, v in enumerate(volts):
        plant.advance(v, steps_per_hold)
        out[k] = plant.state()
    return out


def step_cost_us(plant: MujocoPlant, n_steps: int = 20000) -> float:
    """Median over 5 runs of one bare mj_step (C loop, no Python per step), microseconds."""
    costs = []
    for _ in range(5):
        plant.reset([0.0, math.pi - 1.0, 0.0, 0.0])
        t0 = time.perf_counter()
        mujoco.mj_step(plant.model, plant.data, nstep=n_steps)
        costs.append((time.perf_counter() - t0) / n_steps * 1e6)
    return float(np.median(costs))


def main() -> None:
    n = int(round(DURATION / HOLD))
    x0 = [0.0, math.pi - 1.0, 0.0, 0.0]
    print(f"| plant | input | integrator | step | max angle error vs exact, {DURATION} s (rad) | us per mj_step (median of 5) |")
    print("|---|---|---|---|---|---|")
    for plant_name in ("qube", "srv02"):
        for kind in ("free swing", "square wave"):
            volts = voltage_profile(kind, n)
            reference = None
            for integrator in ("Euler", "implicitfast", "RK4"):
                for step in (1e-3, 5e-4):
                    mj = MujocoPlant(plant_name, options=ModelOptions(integrator=integrator, timestep=step))
                    if reference is None:
                        reference = trajectory(OdePlant(mj.params, timestep=HOLD), x0, volts, 1)
                    per_hold = int(round(HOLD / step))
                    states = trajectory(mj, x0, volts, per_hold)
                    us = step_cost_us(mj)
                    error = np.abs(states[:, :2] - reference[:, :2]).max()
                    print(f"| {plant_name} | {kind} | {integrator} | {step * 1e3:g} ms | {error:.1e} | {us:.1f} |")
    print()
    print("| plant | motor inductance, RK4 step | outcome | max angle change vs no inductance (rad) |")
    print("|---|---|---|---|")
    for plant_name in ("qube", "srv02"):
        volts = voltage_profile("square wave", n)
        plain = trajectory(MujocoPlant(plant_name), x0, volts, 1)
        for step in (1e-3, 5e-4, 2.5e-4, 1.25e-4, 5e-5, 2.5e-5, 1e-5):
            mj = MujocoPlant(plant_name, options=ModelOptions(timestep=step, motor_inductance=True))
            states = trajectory(mj, x0, volts, int(round(HOLD / step)))  # a diverged plant reports it in its state
            if not np.all(np.isfinite(states)) or np.abs(states).max() > 1e3:
                print(f"| {plant_name} | {step * 1e3:g} ms | unstable | - |")
                continue
            change = np.abs(states[:, :2] - plain[:, :2]).max()
            print(f"| {plant_name} | {step * 1e3:g} ms | stable | {change:.1e} |")


if __name__ == "__main__":
    main()
