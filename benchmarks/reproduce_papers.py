"""Side-by-side numbers for docs/reproduction.md: seed 001 Table 1 and seed 002 sec. VIII-IX.

Run:  python benchmarks/reproduce_papers.py   (about a minute)
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from furuta_bench.conventions import wrap_to_pi
from furuta_bench.metrics import episode_metrics
from furuta_bench.registry import load_controller
from furuta_bench.runner import run
from furuta_bench.scenarios import get_scenario
from furuta_bench.sensors import SensorSpec


def seed001_table() -> None:
    scenario = get_scenario("qube/seed001-v1")
    paper = {"lifted_mpc": (1.6, 2.3), "lifted_mpc_integral": (1.6, 2.3), "lifted_mpc_compensated": (1.6, 1.6)}
    print("Seed 001 Table 1 (simulation rows) on the MuJoCo QUBE, qube/seed001-v1: alpha0 = 10 deg, T = 20 ms,")
    print("N = 50, q1 = 1000 (theta), q2 = 5 (alpha), R = I, encoder angles and true rates.")
    print("| controller | pendulum settling, paper | ours (2 deg band) | arm settling, paper | ours (1 deg band) | max abs V | final theta (deg) |")
    print("|---|---|---|---|---|---|---|")
    for name, (paper_pendulum, paper_arm) in paper.items():
        trajectory = run(scenario, load_controller(name), 0)
        m = episode_metrics(trajectory, scenario)
        print(
            f"| {name} | {paper_pendulum} s | {m['settling_time_pendulum']:.2f} s | {paper_arm} s | "
            f"{m['settling_time_arm']:.2f} s | {m['max_abs_voltage']:.1f} | {math.degrees(trajectory.x[-1, 0]):.2f} |"
        )
    filtered = dataclasses.replace(scenario, sensor=dataclasses.replace(scenario.sensor, velocity="filtered"))
    outcomes = [run(filtered, load_controller(name), 0).status for name in paper]
    print(f"With Quanser's 50 rad/s filtered velocities instead of true rates: {', '.join(outcomes)}.")


def seed002_comparisons() -> None:
    print()
    step = get_scenario("qube/step-v1")
    exact = dataclasses.replace(step, sensor=SensorSpec(arm_counts=0, pendulum_counts=0, velocity="ideal"))
    mpc = run(exact, load_controller("mpc"), 0, controller_options={"preview": 0.0})
    lqr = run(exact, load_controller("lqr"), 0)
    print(f"Seed 002 Fig. 26/31, pi/4 step, no constraint active: max |x_MPC - x_LQR| = {np.abs(mpc.x - lqr.x).max():.1e} "
          "(exact sensors, reference held over the horizon)")
    for name in ("lqr", "mpc"):
        m = episode_metrics(run(step, load_controller(name), 0), step)
        print(f"  qube/step-v1 {name}: rise {m['rise_time_arm']:.2f} s, settling {m['settling_time_arm']:.2f} s, "
              f"overshoot {m['overshoot_percent']:.1f} %, RMS theta error {m['rms_theta_error']:.3f} rad (MPC with preview)")
    ramp = get_scenario("qube/ramp-v1")
    for name in ("lqr", "mpc", "nmpc"):
        trajectory = run(ramp, load_controller(name), 0)
        print(f"Seed 002 Fig. 29, ramp into |theta| <= pi/2, {name}: status {trajectory.status}, "
              f"max |theta| = {np.abs(trajectory.x[:, 0]).max():.3f} rad (limit {ramp.theta_limit:.3f})")
    limited = get_scenario("qube/step-v1").with_settings({"actuator.voltage_limit": 0.8})
    for name in ("lqr", "mpc"):
        trajectory = run(limited, load_controller(name), 0)
        print(f"Seed 002 Fig. 30, step with |V| <= 0.8 V, {name}: max |u_cmd| = {np.nanmax(np.abs(trajectory.u_cmd)):.2f} V, "
              f"status {trajectory.status}")
    pulses = get_scenario("qube/input-pulses-v1")
    print("Seed 002 Fig. 32, input pulses (50 ms) at |V| <= 5 V: max |alpha| (deg) in the 2 s after each pulse")
    print("| controller | 1 V | 2 V | 3 V | 4 V | 5 V | status |")
    print("|---|---|---|---|---|---|---|")
    for name in ("lqr", "mpc", "mpc_disturbance"):
        trajectory = run(pulses, load_controller(name), 0)
        alpha = np.degrees(np.abs(wrap_to_pi(trajectory.x[:, 1])))
        cells = []
        for d in pulses.disturbances:
            window = (trajectory.t >= d.time) & (trajectory.t < d.time + 2.0)
            cells.append(f"{alpha[window].max():.1f}" if window.any() else "-")
        print(f"| {name} | {' | '.join(cells)} | {trajectory.status} |")


if __name__ == "__main__":
    seed001_table()
    seed002_comparisons()
