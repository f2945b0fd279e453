"""Side-by-side numbers for docs/reproduction.md: seed 001 Table 1, seed 002 sec. VIII-IX, seed 000 Cases A/B.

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


def seed000_cases(figures: str = "docs/figures") -> None:
    """Seed 000 Case A / Case B on the SRV02: numbers and the figures of its Fig. 4-15."""
    import pathlib

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    print()
    print("Seed 000 TV-MPC on the MuJoCo SRV02 + ROTPEN (cubic -20 -> +20 deg, h = 10 ms, all states measured)")
    print("| case | cond(Omega) paper | ours (median / max) | max theta error paper | ours | max dtheta error paper | ours | A_gamma Hurwitz | max fitness | status |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    paper = {"a": ("2.82e13", "0.046 rad", "-"), "b": ("12.45", "0.10 rad", "0.10 rad/s")}
    out = pathlib.Path(figures)
    out.mkdir(parents=True, exist_ok=True)
    for case in ("a", "b"):
        scenario = get_scenario(f"srv02/tvmpc-case-{case}-v1")
        trajectory = run(scenario, load_controller(f"tvmpc_case_{case}"), 0)
        t, x, internals = trajectory.t, trajectory.x, trajectory.internals
        rate_reference = np.gradient(trajectory.reference, t)
        cond = internals["omega_condition"]
        hurwitz = bool(np.nanmax(internals["max_real_eigenvalue"]) < 0.0)
        print(
            f"| {case.upper()} | {paper[case][0]} | {np.nanmedian(cond):.3g} / {np.nanmax(cond):.3g} | {paper[case][1]} | "
            f"{np.abs(x[:, 0] - trajectory.reference).max():.3f} rad | {paper[case][2]} | "
            f"{np.abs(x[:, 2] - rate_reference).max():.3f} rad/s | {'yes' if hurwitz else 'no'} | "
            f"{np.nanmax(internals['fitness']):.2g} | {trajectory.status} |"
        )
        figure, axes = plt.subplots(3, 2, figsize=(11, 8), constrained_layout=True)
        axes[0, 0].plot(t, np.degrees(x[:, 0]), "k", label="theta")
        axes[0, 0].plot(t, np.degrees(trajectory.reference), "r--", label="theta_ref")
        axes[0, 0].set_ylabel("arm (deg)")
        axes[0, 1].plot(t, x[:, 2], "k", label="dtheta")
        axes[0, 1].plot(t, rate_reference, "r--", label="dtheta_ref")
        axes[0, 1].set_ylabel("arm rate (rad/s)")
        axes[1, 0].plot(t, np.degrees(wrap_to_pi(x[:, 1])), "k")
        axes[1, 0].set_ylabel("pendulum (deg)")
        axes[1, 1].step(t[:-1], trajectory.u_applied, "k", where="post", label="V")
        axes[1, 1].plot(t[:-1], internals["dV_dt"], "tab:blue", alpha=0.7, label="dV/dt")
        axes[1, 1].set_ylabel("V, dV/dt")
        measured = np.isfinite(internals["fitness"])  # computed every 10th period only
        axes[2, 0].plot(t[:-1][measured], internals["fitness"][measured], "k.-", markersize=3)
        axes[2, 0].set_ylabel("||A_m(x_pred) - A_m(x)||")
        axes[2, 0].set_xlabel("time (s)")
        axes[2, 1].plot(t[:-1], internals["max_real_eigenvalue"], "k")
        axes[2, 1].axhline(0.0, color="tab:red", linewidth=0.8)
        axes[2, 1].set_ylabel("max Re eig of prediction model")
        axes[2, 1].set_xlabel("time (s)")
        for ax in axes.flat:
            ax.grid(alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=8)
        figure.suptitle(f"Seed 000 Case {case.upper()} on the MuJoCo SRV02 ({trajectory.status})")
        figure.savefig(out / f"seed000_case_{case}.png", dpi=90)
        plt.close(figure)
    print(f"Figures: {out}/seed000_case_a.png, {out}/seed000_case_b.png")


if __name__ == "__main__":
    seed001_table()
    seed002_comparisons()
    seed000_cases()
