"""Seed 004's tracking experiment: gp_mpc on qube/sinusoid-v1 against training-set size and rho.

One data experiment (eq. 25, ``furuta_bench.studies.gp_data``) on the nominal QUBE gives 800
in-band points; the models of 200 / 400 / 600 / 800 points are its first N points (a shorter
experiment), each fitted by scikit-learn. Each model then tracks ``0.6 sin t + 0.4 sin 4t``
(``qube/sinusoid-v1``, 20 s, |V| <= 5 V, T = 20 ms) with the FITC posterior; the rho study
(Fig. 4b) uses the 200-point model. The model-based ``lqr`` and ``mpc`` on the same scenario
and ``eic`` (seed 004's baseline: the same EIC structure on the prior) are the baselines;
``--mismatch Dr=0.0015`` (repeatable) adds the paper's claim: a true plant the prior gets wrong,
an experiment and an 800-point model learned on it
(``furuta_bench.studies.reproduce_seed004.mismatch_study``), gp_mpc against the prior-based
controllers there, and each model's prediction error (along the runs against the true physics,
and on 200 held-out points of that plant's experiment). Prints a markdown table: RMS of
``e_theta`` and of ``alpha`` over the run, max |alpha|, mean Sigma_d (the paper's Fig. 4b
number), p99 compute time (wall clock: machine- and load-dependent) and the episode status.

Run:  python benchmarks/gp_tracking.py [--sizes 200,400,600,800] [--rhos 0,1,10,40,60,100] [--duration 20] [--restarts 4]
                                       [--mismatch Dr=0.0015 ...]
"""

from __future__ import annotations

import argparse
import math
import os
import pathlib
import tempfile
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from furuta_bench.execution.registry import load_controller
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import get_scenario
from furuta_bench.studies.gp_data import (
    ExcitationSettings,
    collect_gp_data,
    train_gp_model,
)
from furuta_bench.studies.reproduce_seed004 import mismatch_study


def _say(text: str) -> None:
    """Progress on stdout, at once (the study runs for minutes)."""
    print(text, flush=True)


def trajectory_row(label: str, trajectory, wall_s: float = math.nan) -> dict:
    """One run's tracking metrics (rad), its mean Sigma_d and planner iterations, and its p99 compute time (ms, machine-dependent)."""
    alpha = (trajectory.x[:, 1] + math.pi) % (2.0 * math.pi) - math.pi
    sigma = trajectory.internals.get("sigma_d")
    iterations = trajectory.internals.get("planner_iterations")
    return {
        "run": label,
        "status": str(getattr(trajectory.status, "value", trajectory.status)),
        "end_s": float(trajectory.t[-1]),
        "rms_e_theta": float(np.sqrt(np.mean((trajectory.x[:, 0] - trajectory.reference) ** 2))),
        "rms_balanced": float(np.sqrt(np.mean(alpha**2))),
        "max_alpha": float(np.abs(alpha).max()),
        "mean_sigma_d": float(np.mean(sigma)) if sigma is not None else float("nan"),
        "mean_iterations": float(np.mean(iterations)) if iterations is not None else float("nan"),
        "p99_ms": float(np.percentile(trajectory.compute_time, 99) * 1e3),
        "wall_s": wall_s,
    }


def episode_row(label: str, scenario, factory, options) -> dict:
    """Runs one seed-0 episode and returns its :func:`trajectory_row`."""
    started = time.perf_counter()
    trajectory = run(scenario, factory, 0, controller_name=label, controller_options=options)
    return trajectory_row(label, trajectory, time.perf_counter() - started)


def sigma_cell(row: dict) -> str:
    """Mean Sigma_d to 4 decimals; a dash for a controller without a variance (lqr, mpc)."""
    return "–" if math.isnan(row["mean_sigma_d"]) else f"{row['mean_sigma_d']:.4f}"


def markdown(rows) -> str:
    """The rows as the doc's table; the compute column is wall clock, so its header ends in ``*`` (machine-dependent)."""
    lines = [
        "| run | status | RMS e_theta (rad) | RMS alpha (rad) | max abs alpha (rad) | mean Sigma_d | compute p99 (ms) * |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['run']} | {r['status']} | {r['rms_e_theta']:.3f} | {r['rms_balanced']:.4f} | {r['max_alpha']:.3f} | "
            f"{sigma_cell(r)} | {r['p99_ms']:.1f} |"
        )
    return "\n".join(lines)


def hyperparameter_summary(model) -> dict:
    """Both GPs' fitted length scales (data units, INPUT_NAMES order), noise and log marginal likelihood: JSON-ready."""
    return {
        name: {
            "length_scales": [float(v) for v in hyper.length_scales],
            "signal_variance": hyper.signal_variance,
            "noise_variance": hyper.noise_variance,
            "log_marginal_likelihood": hyper.log_marginal_likelihood,
        }
        for name, hyper in model.hyperparameters.items()
    }


def fit_sizes(data, sizes, restarts: int, folder: pathlib.Path, progress=_say) -> dict[int, dict]:
    """Fits a model on the first N points for each N of ``sizes``: ``N -> {path, fit_s, hyperparameters}``."""
    fits = {}
    for n in sizes:
        started = time.perf_counter()
        model = train_gp_model(data.first(n), seed=0, restarts=restarts)
        fit_s = time.perf_counter() - started
        fits[n] = {"path": str(model.save(folder / f"gp_{n}.npz")), "fit_s": fit_s, "hyperparameters": hyperparameter_summary(model)}
        progress(f"fit {n} points: {fit_s:.1f} s")
    return fits


def size_and_rho_rows(scenario, fits: dict[int, dict], rhos, gp: str = "fitc", progress=_say) -> list[dict]:
    """gp_mpc with each fitted model at rho = 1 (Fig. 4a), then the smallest model at each rho (Fig. 4b)."""
    rows = []
    for n, fit in fits.items():
        rows.append(episode_row(f"gp_mpc, {n} points, rho = 1", scenario, load_controller("gp_mpc"), {"model": fit["path"], "gp": gp}))
        progress(markdown(rows[-1:]).splitlines()[-1])
    smallest = min(fits)
    for rho in rhos:
        options = {"model": fits[smallest]["path"], "gp": gp, "rho": rho}
        rows.append(episode_row(f"gp_mpc, {smallest} points, rho = {rho:g}", scenario, load_controller("gp_mpc"), options))
        progress(markdown(rows[-1:]).splitlines()[-1])
    return rows


def baseline_rows(scenario, progress=_say) -> list[dict]:
    """eic (the prior's physics), lqr and mpc on the same scenario."""
    rows = []
    for name, factory in (("eic", load_controller("eic")), ("lqr", load_controller("lqr")), ("mpc", load_controller("mpc"))):
        rows.append(episode_row(name, scenario, factory, {}))
        progress(markdown(rows[-1:]).splitlines()[-1])
    return rows


def mismatch_rows(scenario, mismatch: str, progress=_say) -> tuple[list[dict], dict]:
    """A true plant ``KEY=VALUE`` the nominal prior gets wrong: gp_mpc learned there, eic, lqr, mpc; and each model's errors.

    The errors: ``where -> model -> (RMS ddtheta error rad/s^2, RMS inverse-dynamics V error V)``, ``where`` one of
    ``along_gp``, ``along_eic``, ``held_out`` (:func:`furuta_bench.studies.reproduce_seed004.mismatch_study`).
    """
    key, _, text = mismatch.partition("=")
    overrides = {key: float(text)}
    wrong = scenario.with_settings(overrides)  # true plant changed, the prior stays nominal
    with tempfile.TemporaryDirectory() as tmp:
        study = mismatch_study(overrides, scenario, 0, pathlib.Path(tmp))
    rows = []
    for label, run_key in ((f"gp_mpc, 800 points learned on {mismatch}", "gp"), (f"eic, nominal prior, true {mismatch}", "eic")):
        rows.append(trajectory_row(label, study[run_key]["trajectory"]))
        progress(markdown(rows[-1:]).splitlines()[-1])
    for name, factory in (("lqr", load_controller("lqr")), ("mpc", load_controller("mpc"))):
        rows.append(episode_row(f"{name}, nominal prior, true {mismatch}", wrong, factory, {}))
        progress(markdown(rows[-1:]).splitlines()[-1])
    errors = {where: {model: list(pair) for model, pair in study[where].items()} for where in ("along_gp", "along_eic", "held_out")}
    return rows, errors


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="200,400,600,800")
    parser.add_argument("--rhos", default="0,1,10,40,60,100")
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--gp", default="fitc", choices=["fitc", "exact"])
    parser.add_argument("--restarts", type=int, default=0, help="extra starts of the hyperparameter fit (0: as the shipped model)")
    parser.add_argument(
        "--mismatch",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="also: a true plant the prior gets wrong (e.g. Dr=0.0015): data, 800-point model, gp_mpc vs eic/lqr/mpc on it, prediction errors",
    )
    args = parser.parse_args()
    sizes = [int(s) for s in args.sizes.split(",") if s]
    rhos = [float(r) for r in args.rhos.split(",") if r]
    scenario = get_scenario("qube/sinusoid-v1").with_settings({"duration": args.duration})
    data = collect_gp_data("qube", ExcitationSettings(points=max(sizes)), seed=0)
    print(f"data: {data.points} in-band points in {data.metadata['experiment_duration']:.1f} s of experiment", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        fits = fit_sizes(data, sizes, args.restarts, pathlib.Path(tmp))
        rows = size_and_rho_rows(scenario, fits, rhos, args.gp)
    rows += baseline_rows(scenario)
    errors = []
    for mismatch in args.mismatch:
        more, found = mismatch_rows(scenario, mismatch)
        rows += more
        for where, models in found.items():
            for model, (theta_error, volt_error) in models.items():
                errors.append(f"| {mismatch} | {where} | {model} | {theta_error:.2f} | {volt_error:.3f} |")
    print()
    print(f"qube/sinusoid-v1, {args.duration:g} s, seed 0, gp = {args.gp}")
    print(markdown(rows))
    if errors:
        print()
        print("| true plant | where | model | RMS ddtheta error (rad/s^2) | RMS inverse-dynamics V error (V) |")
        print("|---|---|---|---|---|")
        print("\n".join(errors))


if __name__ == "__main__":
    main()
