"""Seed 004 (GP model-based control, Chen, Yi, Song) as rows of ``furuta-bench reproduce`` (issues 10, 15).

The paper's experiment: one excitation experiment (eq. 25) gives training sets of 200-800
points; the GP controller (``gp_mpc``: the inverse-dynamics inner loop and the MPC planner with a
variance penalty rho, eq. 14-24) tracks ``0.6 sin t + 0.4 sin 4t``; Fig. 4a plots the error
against the data size, Fig. 4b ``Sigma_d`` against rho, and the text compares with the EIC on the
physical model. Here (``docs/gp.md``):

- the data: :func:`furuta_bench.studies.gp_data.collect_gp_data` on the nominal MuJoCo QUBE, seed
  0; the 200 / 400 / 600-point models are fitted here on its first N points (2-15 s each); the
  800-point model is the shipped ``controllers/gp/models/qube.npz`` (made by the same experiment
  and fit, ``python -m furuta_bench.studies.gp_data --plant qube --points 800 --seed 0``), so the
  command does not spend the 40 s of its fit;
- every run: ``qube/sinusoid-v1`` (20 s, |V| <= 5 V, T = 20 ms), FITC posterior with 100 points;
- ``benchmarks/gp_tracking.py`` runs the same study with more rho values and the mismatched plants.

The paper's robot, data and model are not available, so there is no ``paper_model`` column, and
the MuJoCo QUBE with the paper's parameters is not defined (the paper gives none): only
``mujoco_cited``. Tolerances: ``reproduction_tolerances_seed004.toml``.
"""

from __future__ import annotations

import math
import pathlib
import tempfile

import numpy as np

from furuta_bench.params import QUBE_SERVO2
from furuta_bench.runner import run
from furuta_bench.scenarios import get_scenario
from furuta_bench.studies.gp_data import ExcitationSettings, collect_gp_data, train_gp_model
from furuta_bench.studies.reproduce import Column, Experiment, Row

__all__ = ["FITTED_SIZES", "PAPER_RHOS", "rows_seed004"]

FITTED_SIZES = (200, 400, 600)
"""Training sets fitted by this command; 800 is the shipped model."""
PAPER_RHOS = (0.0, 10.0, 40.0, 60.0)
PAPER_SIGMA = (0.255, 0.174, 0.108, 0.108)
"""Fig. 4b: mean ||Sigma_d|| for rho = 0 / 10 / 40 / 60 with the 200-point model."""
FAILING_RHO = 100.0
"""The paper: rho > 80 fails to balance; the first value of ``benchmarks/gp_tracking.py``'s sweep above it."""

COMMON = (
    "the paper's runs are 60-90 s on its own robot and data, its units unstated: compared are trends on qube/sinusoid-v1, 20 s",
    "the paper's robot, data and parameters are not available: no paper-model or paper-parameter column",
    "kernel (the paper gives none): constant x ARD RBF + white noise, scikit-learn fit; FITC with 100 k-means "
    "inducing points; k_p, k_d from a 20 rad/s double pole (ours)",
)


def _tracking(scenario, factory, seed: int, options: dict | None = None) -> dict:
    trajectory = run(scenario, factory, seed, controller_options=options or {})
    sigma = trajectory.internals.get("sigma_d")
    status = str(trajectory.status.value)
    return {
        "status": status,
        "completed": status == "completed",
        "rms_e_theta": float(np.sqrt(np.mean((trajectory.x[:, 0] - trajectory.reference) ** 2))),
        "mean_sigma_d": float(np.mean(sigma)) if sigma is not None and len(sigma) else math.nan,
    }


def _text(r: dict) -> str:
    sigma = f", mean Sigma_d {r['mean_sigma_d']:.4f}" if math.isfinite(r["mean_sigma_d"]) else ""
    return f"RMS e_theta {r['rms_e_theta']:.3f} rad{sigma}" + ("" if r["completed"] else f" ({r['status']})")


def rows_seed004(seed: int = 0) -> list[Row]:
    """Seed 004's rows: Fig. 4a (data size), Fig. 4b (rho), the comparison with EIC."""
    from furuta_controllers.gp.controller import make_eic, make_gp_mpc

    from furuta_bench.registry import load_controller

    scenario = get_scenario("qube/sinusoid-v1")
    data = collect_gp_data("qube", ExcitationSettings(points=800), seed=0)
    by_size: dict[int, dict] = {}
    rho_runs: dict[float, dict] = {}
    with tempfile.TemporaryDirectory() as folder:
        paths = {}
        for n in FITTED_SIZES:
            paths[n] = str(train_gp_model(data.first(n), seed=0).save(pathlib.Path(folder) / f"gp_{n}.npz"))
            by_size[n] = _tracking(scenario, make_gp_mpc, seed, {"model": paths[n]})
        for rho in (*PAPER_RHOS, FAILING_RHO, 1e5):
            rho_runs[rho] = _tracking(scenario, make_gp_mpc, seed, {"model": paths[200], "rho": rho})
    by_size[800] = _tracking(scenario, make_gp_mpc, seed)  # the shipped model
    sizes = sorted(by_size)
    errors = [by_size[n]["rms_e_theta"] for n in sizes]
    size_text = ", ".join(f"{n}: {by_size[n]['rms_e_theta']:.3f}" for n in sizes) + " rad RMS e_theta"
    rows = []
    all_completed = all(by_size[n]["completed"] for n in sizes)
    rows.append(
        Row(
            paper_id="004",
            key="004.error_falls_with_data",
            quantity="gp_mpc tracking error (RMS e_theta) strictly decreasing with training-set size 200 / 400 / 600 / 800",
            source="Fig. 4a and its text (error falls with data)",
            paper=Column(True, "yes"),
            mujoco_cited=Column(bool(all_completed and all(b < a for a, b in zip(errors, errors[1:]))), size_text, failed=not all_completed),
            differences=(
                *COMMON,
                f"data: one eq. (25) experiment on the nominal QUBE ({data.metadata['experiment_duration']:.1f} s, "
                "scripted torque pulses as the hand), sets = its first N points; "
                "800 = the shipped model controllers/gp/models/qube.npz (same experiment and fit)",
                "rho = 1 (the paper's settings table)",
            ),
        )
    )
    small = by_size[200]
    rows.append(
        Row(
            paper_id="004",
            key="004.balances_with_200_points",
            quantity="gp_mpc with the 200-point model balances the whole run, with the largest error of the four sizes",
            source="Fig. 4a text ('with 200 points ... balances with large errors')",
            paper=Column(True, "yes"),
            mujoco_cited=Column(bool(small["completed"] and small["rms_e_theta"] == max(errors)), f"{_text(small)}; the others: {size_text}"),
            differences=COMMON,
        )
    )
    sigma = [rho_runs[r]["mean_sigma_d"] for r in PAPER_RHOS]
    ratio = sigma[-1] / sigma[0]
    paper_ratio = PAPER_SIGMA[-1] / PAPER_SIGMA[0]
    high = rho_runs[1e5]
    rows.append(
        Row(
            paper_id="004",
            key="004.rho_sigma_ratio",
            quantity="mean Sigma_d at rho = 60 over rho = 0, 200-point model",
            source="Fig. 4b (0.255 / 0.174 / 0.108 / 0.108 for rho = 0 / 10 / 40 / 60)",
            paper=Column(paper_ratio, f"{paper_ratio:.3f} (0.108 / 0.255)"),
            mujoco_cited=Column(ratio, f"{ratio:.3f} (mean Sigma_d " + " / ".join(f"{s:.4f}" for s in sigma) + " for rho = 0 / 10 / 40 / 60)"),
            differences=(
                *COMMON,
                "Sigma_d (eq. 23) depends on the plan only through the inner loop's v (the ddalpha input), whose "
                "fitted length scale is ~700-1400 rad/s^2 "
                "(V - ddalpha is nearly linear in ddalpha): the penalty's gradient is tiny against the O(1e3) tracking cost (docs/gp.md; a reading, "
                "not tested by this command: a shorter ddalpha length scale or a penalty over the horizon's variances are untried)",
            ),
            experiments=(
                Experiment(
                    "rho = 1e5 instead of 60 (the penalty made to bite)",
                    "mujoco_cited",
                    high["mean_sigma_d"] / sigma[0],
                    f"ratio {high['mean_sigma_d'] / sigma[0]:.3f}: {_text(high)} (worse tracking visits states further from the data)",
                ),
            ),
        )
    )
    failing = rho_runs[FAILING_RHO]
    rows.append(
        Row(
            paper_id="004",
            key="004.rho_fails_above_80",
            quantity=f"gp_mpc with the 200-point model fails to balance at rho = {FAILING_RHO:g} (> 80)",
            source="Fig. 4b text ('rho > 80 fails to balance')",
            paper=Column(True, "yes (fails)"),
            mujoco_cited=Column(not failing["completed"], f"{failing['status']}: {_text(failing)}"),
            differences=(*COMMON, "the same reading as the rho row: the penalty barely moves the plan below rho ~ 1e4"),
            experiments=(Experiment("rho = 1e5 instead of 100", "mujoco_cited", not high["completed"], f"{high['status']}: {_text(high)}"),),
        )
    )
    gp, eic = by_size[800], _tracking(scenario, make_eic, seed)
    lqr, mpc = _tracking(scenario, load_controller("lqr"), seed), _tracking(scenario, load_controller("mpc"), seed)
    wrong_prior = scenario.with_settings({"prior.mp": 0.8 * QUBE_SERVO2.mp})
    eic_wrong = _tracking(wrong_prior, make_eic, seed)
    rows.append(
        Row(
            paper_id="004",
            key="004.gp_beats_eic",
            quantity="gp_mpc (800 points) tracks better than eic (the same EIC + MPC on the physical model): smaller RMS e_theta",
            source="sec. IV, comparison with EIC (its ref. [2])",
            paper=Column(True, "yes"),
            mujoco_cited=Column(
                bool(gp["rms_e_theta"] < eic["rms_e_theta"]),
                f"gp_mpc {gp['rms_e_theta']:.3f}, eic {eic['rms_e_theta']:.3f} rad (lqr {lqr['rms_e_theta']:.3f}, mpc {mpc['rms_e_theta']:.3f})",
            ),
            differences=(
                *COMMON,
                "our eic's physical model is the scenario's prior, which on the nominal QUBE is the true plant: the "
                "paper's physical model was wrong by an unstated amount",
                "benchmarks/gp_tracking.py --mismatch mp=0.03 (true pendulum 25 % heavier, GP re-learned there): gp_mpc 0.333 vs eic 0.091 rad; "
                "--mismatch arm_friction=0.002: 0.342 vs 0.290 rad (docs/gp.md; not run here: a new experiment and 800-point fit each)",
            ),
            experiments=(
                Experiment(
                    "eic's prior pendulum mass 20 % light (prior.mp = 0.0192; the GP model learned on the true plant)",
                    "mujoco_cited",
                    bool(gp["rms_e_theta"] < eic_wrong["rms_e_theta"]),
                    f"gp_mpc {gp['rms_e_theta']:.3f} vs eic {_text(eic_wrong)}",
                ),
            ),
        )
    )
    return rows
