"""Seed 004 (GP model-based control, Chen, Yi, Song) as rows of ``furuta-bench reproduce`` (issues 10, 15).

The paper's experiment: one excitation experiment (eq. 25) gives training sets of 200-800
points; the GP controller (``gp_mpc``: the inverse-dynamics inner loop and the MPC planner with a
variance penalty rho, eq. 14-24) tracks ``0.6 sin t + 0.4 sin 4t``; Fig. 4a plots the error
against the data size, Fig. 4b ``Sigma_d`` against rho, and the text compares with the EIC on the
physical model. Here (``docs/gp.md``):

- the data: :func:`furuta_bench.studies.gp_data.collect_gp_data` on the nominal MuJoCo QUBE, seed
  0; the 200 / 400 / 600-point models are fitted here on its first N points (2-15 s each); the
  800-point model is the shipped ``src/furuta_controllers/gp/models/qube.npz`` (made by the same experiment
  and fit, ``python -m furuta_bench.studies.gp_data --plant qube --points 800 --seed 0``), so the
  command does not spend the 40 s of its fit;
- every run: ``qube/sinusoid-v1`` (20 s, |V| <= 5 V, T = 20 ms), FITC posterior with 100 points;
- the experiments behind the explanations, run by this command:

  - *why rho moves nothing* (:func:`rho_lever`): the rho = 0 run of the 200-point model replayed
    through the controller; at every 10th step, the first-order response of the solved plan to
    rho (``GPPlanner.variance_penalty_response``), the slope of ``Sigma_d`` in ``v`` against a
    finite difference, and how far the best ``v`` within +-100 rad/s^2 could lower ``Sigma_d``;
    plus the planner run to convergence (iteration cap 20) and rho = 1e5 / 1e6;
  - *how much of the 200-point error is the fit*: the 200-point model refitted with 4 restarts of
    the marginal-likelihood optimiser;
  - *when the learned model wins* (:func:`mismatch_study`): a true plant the prior gets wrong
    (``Dr`` 5x: the arm's viscous damping; ``mp`` +25 %), a new experiment and 800-point fit on it,
    ``gp_mpc`` (that model) against ``eic`` (the nominal prior) there, and the prediction error of
    each model: along each run against the true plant's physics (:func:`model_errors_along_run`)
    and on 200 held-out points of the mismatched plant's experiment (:func:`held_out_errors`).

- ``benchmarks/gp_tracking.py`` runs the same study with more rho values and any mismatch.

The paper's robot, data and model are not available, so there is no ``paper_model`` column, and
the MuJoCo QUBE with the paper's parameters is not defined (the paper gives none): only
``mujoco_cited``. Tolerances: ``reproduction_tolerances_seed004.toml``.
"""

from __future__ import annotations

import math
import pathlib
import tempfile

import numpy as np

from furuta_bench.devices.furuta.dynamics import FurutaDynamics
from furuta_bench.devices.furuta.params import QUBE_SERVO2
from furuta_bench.sim.runner import controller_context, run
from furuta_bench.sim.scenarios import Scenario, get_scenario
from furuta_bench.studies.gp_data import ExcitationSettings, GPData, collect_gp_data, train_gp_model
from furuta_bench.studies.reproduce import Column, Experiment, Row

__all__ = [
    "FITTED_SIZES",
    "MISMATCHES",
    "PAPER_RHOS",
    "held_out_errors",
    "mismatch_study",
    "model_errors_along_run",
    "rho_lever",
    "rows_seed004",
]

FITTED_SIZES = (200, 400, 600)
"""Training sets fitted by this command; 800 is the shipped model."""
PAPER_RHOS = (0.0, 10.0, 40.0, 60.0)
PAPER_SIGMA = (0.255, 0.174, 0.108, 0.108)
"""Fig. 4b: mean ||Sigma_d|| for rho = 0 / 10 / 40 / 60 with the 200-point model."""
FAILING_RHO = 100.0
"""The paper: rho > 80 fails to balance; the first value of ``benchmarks/gp_tracking.py``'s sweep above it."""
BIG_RHOS = (1e5, 1e6)
"""Where the penalty bites in our units (the first-order response of :func:`rho_lever` says ~1e6)."""
CONVERGED_CAP = 20
"""Gauss-Newton iterations per step for the 'is it the iteration cap?' runs (converges in ~2.5)."""
MISMATCHES = ({"Dr": 5.0 * QUBE_SERVO2.Dr}, {"mp": 0.03})
"""True plants the nominal prior gets wrong: the arm's viscous damping 5x; the pendulum 25 % heavier
(50 % trips the arm during the data experiment itself, docs/gp.md)."""
RESTARTS = 4
"""Extra starts of the hyperparameter fit in the 200-point experiment (the default fit has none)."""
HELD_OUT = 200
"""Points of the mismatched plant's experiment after the 800 training points, for the prediction errors."""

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
        "end": float(trajectory.t[-1]),
        "rms_e_theta": float(np.sqrt(np.mean((trajectory.x[:, 0] - trajectory.reference) ** 2))),
        "mean_sigma_d": float(np.mean(sigma)) if sigma is not None and len(sigma) else math.nan,
        "trajectory": trajectory,
    }


def _text(r: dict) -> str:
    # eic's model has no variance (Sigma_d = 0): no column for it
    sigma = f", mean Sigma_d {r['mean_sigma_d']:.4f}" if math.isfinite(r["mean_sigma_d"]) and r["mean_sigma_d"] != 0.0 else ""
    return f"RMS e_theta {r['rms_e_theta']:.3f} rad{sigma}" + ("" if r["completed"] else f" ({r['status']} at {r['end']:.2f} s)")


# --- the rho experiment ---------------------------------------------------------------------------


def rho_lever(model_path: str, scenario: Scenario, trajectory, stride: int = 10) -> dict[str, float]:
    """What the variance penalty can do along a rho = 0 run (``trajectory``) of ``gp_mpc`` with ``model_path``.

    The measured outputs are replayed through a fresh controller (deterministic: the same plans
    as in the run); at every ``stride``-th step, at the solved plan (``GPPlanner.variance_penalty_response``):

    - ``dsigma_drho_rel``: median of ``(d Sigma_d / d rho) / Sigma_d``, the first-order response;
      ``rho_for_paper_drop``: the rho at which that slope gives the paper's fall (0.255 -> 0.108,
      -58 %), median over the steps;
    - ``dv_drho``: median ``|d v / d rho|``, rad/s^2 per unit rho; ``v_std``: the spread of ``v``;
    - ``gradient_error``: largest relative error of ``d Sigma_d / d v`` against a central
      difference (1e-3 rad/s^2): the penalty's gradient is exact, not dropped;
    - ``best_v_ratio``: mean of ``min_v Sigma_d / Sigma_d`` over ``v`` within +-100 rad/s^2 of the
      planned one (7x its spread): what the penalty's only lever could give at most;
    - ``cost`` (mean cost without the penalty), ``sigma_d`` (mean).
    """
    from furuta_bench.execution.registry import load_controller

    controller = load_controller("gp_mpc")(controller_context(scenario, {"model": model_path, "rho": 0.0}))
    gp_alpha, planner = controller.gp_alpha, controller.planner
    period = scenario.control_period
    offsets = np.linspace(-100.0, 100.0, 201)
    records = []
    for k, y in enumerate(trajectory.y):
        t = k * period
        controller.step(y, t)
        if k % stride:
            continue
        theta, dtheta, dalpha = float(y[0]), float(y[2]), float(y[3])
        alpha = (float(y[1]) + math.pi) % (2.0 * math.pi) - math.pi
        inner = (theta, dtheta, alpha, dalpha)
        response = planner.variance_penalty_response((theta, dtheta), controller.references(t), inner)
        z = np.tile([theta, dtheta, alpha, dalpha, response["v"]], (len(offsets) + 2, 1))
        z[:-2, 4] += offsets
        z[-2, 4] += 1e-3
        z[-1, 4] -= 1e-3
        sigma = gp_alpha.predict(z)[1]
        fd = (sigma[-2] - sigma[-1]) / 2e-3
        records.append(
            {
                **response,
                "gradient_error": abs(fd - response["dsigma_dv"]) / max(abs(fd), 1e-300),
                "best_v_ratio": float(sigma[:-2].min() / response["sigma_d"]),
            }
        )
    sigma = np.array([r["sigma_d"] for r in records])
    slope = np.array([r["dsigma_drho"] for r in records])
    drop = 1.0 - PAPER_SIGMA[-1] / PAPER_SIGMA[0]
    return {
        "steps": len(records),
        "sigma_d": float(np.mean(sigma)),
        "cost": float(np.mean([r["cost"] for r in records])),
        "dsigma_drho_rel": float(np.median(slope / sigma)),
        "rho_for_paper_drop": float(np.median(drop * sigma / np.abs(slope))),
        "dv_drho": float(np.median(np.abs([r["dv_drho"] for r in records]))),
        "v_std": float(np.std([r["v"] for r in records])),
        "gradient_error": float(max(r["gradient_error"] for r in records)),
        "best_v_ratio": float(np.mean([r["best_v_ratio"] for r in records])),
    }


# --- the mismatch experiment ----------------------------------------------------------------------


def _model_pairs(learned_path: str, prior_params) -> dict:
    """``name -> (model of ddtheta, model of V - ddalpha)``: the GP learned on the plant, the shipped GP, the prior's physics."""
    from furuta_controllers.gp.controller import default_model_path
    from furuta_controllers.gp.learned import LearnedModel
    from furuta_controllers.gp.prior import PriorModel

    dynamics = FurutaDynamics(prior_params)
    return {
        "GP learned on this plant": LearnedModel.load(learned_path).posterior("fitc"),
        "shipped GP (nominal QUBE)": LearnedModel.load(default_model_path("qube")).posterior("fitc"),
        "prior physics (nominal)": (PriorModel(dynamics, "theta"), PriorModel(dynamics, "alpha")),
    }


def _errors(models: dict, z: np.ndarray, ddtheta: np.ndarray, volts: np.ndarray) -> dict[str, tuple[float, float]]:
    """RMS error of ``ddtheta`` (rad/s^2) and of the inverse dynamics' voltage ``ddalpha + mu_alpha`` (V) per model."""
    out = {}
    for name, (model_theta, model_alpha) in models.items():
        theta_error = model_theta.predict(z)[0] - ddtheta
        volt_error = z[:, 4] + model_alpha.predict(z)[0] - volts
        out[name] = (float(np.sqrt(np.mean(theta_error**2))), float(np.sqrt(np.mean(volt_error**2))))
    return out


def model_errors_along_run(trajectory, true_params, models: dict) -> dict[str, tuple[float, float]]:
    """Each model's error at the states a run visited, against the true plant's physics.

    At every control tick: the true state ``x_k`` and the applied voltage ``V_k`` give the true
    accelerations ``f_true(x_k, V_k)`` (the exact rigid-body model of the MJCF with the true
    parameters); the model input is ``z = (theta, dtheta, alpha, dalpha, ddalpha_true)`` and the
    errors are of ``ddtheta`` (``gp_theta``'s job) and of the voltage the inverse dynamics would
    apply for that ``ddalpha`` (``gp_alpha``'s job, eq. 14), RMS over the run.
    """
    n = len(trajectory.u_applied)
    x, volts = trajectory.x[:n], np.asarray(trajectory.u_applied, dtype=float)
    dynamics = FurutaDynamics(true_params)
    accel = np.array([dynamics.f(state, v)[2:] for state, v in zip(x, volts)])
    alpha = (x[:, 1] + math.pi) % (2.0 * math.pi) - math.pi
    z = np.column_stack([x[:, 0], x[:, 2], alpha, x[:, 3], accel[:, 1]])
    return _errors(models, z, accel[:, 0], volts)


def held_out_errors(data: GPData, start: int, models: dict) -> dict[str, tuple[float, float]]:
    """Each model's error on the experiment's samples from ``start`` on (filtered encoder data, never trained on)."""
    z = data.inputs()[start:]
    return _errors(models, z, data.ddtheta[start:], data.voltage[start:])


def _error_text(errors: dict[str, tuple[float, float]]) -> str:
    return "; ".join(f"{name} {e[0]:.2f} rad/s^2, {e[1]:.3f} V" for name, e in errors.items())


def mismatch_study(overrides: dict, scenario: Scenario, seed: int, folder: pathlib.Path) -> dict:
    """A true plant the prior gets wrong: data + 800-point fit on it, gp_mpc (that model) vs eic (nominal prior), prediction errors."""
    from furuta_bench.execution.registry import load_controller

    make_eic, make_gp_mpc = load_controller("eic"), load_controller("gp_mpc")

    settings = ExcitationSettings(points=800 + HELD_OUT, max_duration=220.0)
    data = collect_gp_data("qube", settings, seed=0, overrides=overrides)
    name = "_".join(f"{k}{v:g}" for k, v in overrides.items())
    path = str(train_gp_model(data.first(800), seed=0).save(folder / f"gp_{name}.npz"))
    plant = scenario.with_settings(overrides)  # the true plant changed, the prior stays nominal
    gp = _tracking(plant, make_gp_mpc, seed, {"model": path})
    eic = _tracking(plant, make_eic, seed)
    models = _model_pairs(path, plant.prior_params())
    return {
        "label": ", ".join(f"{k} = {v:g}" for k, v in overrides.items()),
        "gp": gp,
        "eic": eic,
        "held_out": held_out_errors(data, 800, models),
        "along_gp": model_errors_along_run(gp["trajectory"], plant.true_params(), models),
        "along_eic": model_errors_along_run(eic["trajectory"], plant.true_params(), models),
    }


def _mismatch_experiment(m: dict) -> Experiment:
    gp, eic = m["gp"], m["eic"]
    wins = bool(gp["completed"] and (not eic["completed"] or gp["rms_e_theta"] < eic["rms_e_theta"]))
    return Experiment(
        f"true plant {m['label']} (the prior keeps the nominal value), gp_mpc with an 800-point model learned on it",
        "mujoco_cited",
        wins,
        f"gp_mpc {_text(gp)} vs eic {_text(eic)}",
        changes=f"the physical model's error: the true plant's {m['label']} against eic's nominal prior",
        paper_states=False,
        citation="sec. IV, Fig. 3: the EIC's physical model (ref. [2]) and how far it is from the robot are not stated",
    )


def _prediction_experiment(m: dict) -> Experiment:
    return Experiment(
        f"prediction errors on the {m['label']} plant (RMS of ddtheta and of the inverse dynamics' V)",
        "mujoco_cited",
        None,
        f"along gp_mpc's run, against the true physics: {_error_text(m['along_gp'])}; along eic's run: {_error_text(m['along_eic'])}; "
        f"on {HELD_OUT} held-out points of the experiment (|alpha| <= pi/3, filtered encoder data): {_error_text(m['held_out'])}",
        diagnostic=True,
        changes=f"nothing of the row: the models' prediction errors on the {m['label']} plant (a measurement of the cause)",
        paper_states=False,
        citation="sec. IV: the paper reports no prediction errors of either model",
    )


# --- the rows -------------------------------------------------------------------------------------


def rows_seed004(seed: int = 0) -> list[Row]:
    """Seed 004's rows: Fig. 4a (data size), Fig. 4b (rho), the comparison with EIC."""
    from furuta_bench.execution.registry import load_controller

    make_eic, make_gp_mpc = load_controller("eic"), load_controller("gp_mpc")
    scenario = get_scenario("qube/sinusoid-v1")
    data = collect_gp_data("qube", ExcitationSettings(points=800), seed=0)
    by_size: dict[int, dict] = {}
    rho_runs: dict[float, dict] = {}
    with tempfile.TemporaryDirectory() as folder:
        paths = {}
        for n in FITTED_SIZES:
            paths[n] = str(train_gp_model(data.first(n), seed=0).save(pathlib.Path(folder) / f"gp_{n}.npz"))
            by_size[n] = _tracking(scenario, make_gp_mpc, seed, {"model": paths[n]})
        refit = str(train_gp_model(data.first(200), seed=0, restarts=RESTARTS).save(pathlib.Path(folder) / "gp_200_restarts.npz"))
        restarted = _tracking(scenario, make_gp_mpc, seed, {"model": refit})
        for rho in (*PAPER_RHOS, FAILING_RHO, *BIG_RHOS):
            rho_runs[rho] = _tracking(scenario, make_gp_mpc, seed, {"model": paths[200], "rho": rho})
        capped = {"model": paths[200], "max_iterations": CONVERGED_CAP}
        converged = {rho: _tracking(scenario, make_gp_mpc, seed, {**capped, "rho": rho}) for rho in (0.0, 60.0)}
        lever = rho_lever(paths[200], scenario, rho_runs[0.0]["trajectory"])
        mismatches = [mismatch_study(overrides, scenario, seed, pathlib.Path(folder)) for overrides in MISMATCHES]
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
                "800 = the shipped model src/furuta_controllers/gp/models/qube.npz (same experiment and fit)",
                "rho = 1 (the paper's settings table)",
                "the trend depends on the fit: with 4 restarts of the marginal-likelihood fit for every size "
                "(benchmarks/gp_tracking.py --restarts 4 --rhos 0,60, not run here; its errors: docs/gp.md, part gp-restarts) "
                "it is not monotone, the default fit's 200-point model being a local optimum (the experiment of the next row); "
                "the 800-point model is the same either way",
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
            differences=(
                *COMMON,
                "the hyperparameter fit has no restarts (as the shipped model); for 200 points it stops in a local optimum of the "
                "marginal likelihood (the experiment below)",
            ),
            experiments=(
                Experiment(
                    f"the 200-point model fitted with {RESTARTS} restarts of the marginal-likelihood fit (the other sizes as before)",
                    "mujoco_cited",
                    bool(restarted["completed"] and restarted["rms_e_theta"] >= max(errors[1:])),
                    f"{_text(restarted)} (no restarts: {small['rms_e_theta']:.3f}); 400 points with the same restarts: "
                    "docs/gp.md, part gp-restarts (benchmarks/gp_tracking.py --restarts 4)",
                    changes="the GP hyperparameter fit of the 200-point model (4 restarts instead of none)",
                    paper_states=False,
                    citation="sec. III-A and IV: the kernel and how its hyperparameters are fitted are not stated",
                ),
            ),
        )
    )
    rows += _rho_rows(rho_runs, converged, lever)
    rows.append(_eic_row(scenario, seed, by_size[800], make_eic, load_controller, mismatches))
    return rows


def _lever_text(lever: dict) -> str:
    return (
        f"the rho = 0 run of the 200-point model replayed, {lever['steps']} solved plans: mean cost without the penalty "
        f"{lever['cost']:.3g} against mean Sigma_d {lever['sigma_d']:.3f}; first-order response of the plan "
        f"d Sigma_d / d rho = {lever['dsigma_drho_rel']:.2g} Sigma_d per unit rho (median), i.e. the paper's -58 % would need "
        f"rho ~ {lever['rho_for_paper_drop']:.2g}; |dv/drho| = {lever['dv_drho']:.2g} rad/s^2 per unit rho against a spread of v of "
        f"{lever['v_std']:.1f} rad/s^2; the penalty's gradient is exact (largest relative error against a finite difference "
        f"{lever['gradient_error']:.1g}); the best v within +-100 rad/s^2 would lower Sigma_d only to {lever['best_v_ratio']:.2f} of it "
        "(Sigma_d depends on the plan only through v, and the fitted length scale of gp_alpha in ddalpha is ~1400-2400 rad/s^2)"
    )


def _rho_rows(rho_runs: dict, converged: dict, lever: dict) -> list[Row]:
    sigma = [rho_runs[r]["mean_sigma_d"] for r in PAPER_RHOS]
    ratio = sigma[-1] / sigma[0]
    paper_ratio = PAPER_SIGMA[-1] / PAPER_SIGMA[0]
    big = {rho: rho_runs[rho] for rho in BIG_RHOS}
    converged_ratio = converged[60.0]["mean_sigma_d"] / converged[0.0]["mean_sigma_d"]
    lever_experiment = Experiment(
        "first-order response of the solved plans to rho (no run; the lever)",
        "mujoco_cited",
        None,
        _lever_text(lever),
        diagnostic=True,
        changes="nothing of the row: the plan's first-order response to rho (a measurement of the cause)",
        paper_states=False,
        citation="eq. (23): the scale of rho Sigma_d against the tracking cost depends on units the paper does not state",
    )
    reading = (
        "why, from the lever experiment below (not a bug: the penalty's gradient is exact, and the converged planner gives the "
        f"same ratio): in our units rho = 60 moves Sigma_d by {abs(lever['dsigma_drho_rel']) * 60 * 100:.3f} %; the term only moves "
        f"the plan near rho ~ {lever['rho_for_paper_drop']:.0e}, and there it worsens tracking, which visits states further from the "
        "data, so mean Sigma_d rises instead of falling. No setting tried here gives the paper's fall, so by the judge's rule the "
        "row stays unexplained; the paper's units and kernel, which set the penalty's scale, are not stated"
    )
    rows = [
        Row(
            paper_id="004",
            key="004.rho_sigma_ratio",
            quantity="mean Sigma_d at rho = 60 over rho = 0, 200-point model",
            source="Fig. 4b (0.255 / 0.174 / 0.108 / 0.108 for rho = 0 / 10 / 40 / 60)",
            paper=Column(paper_ratio, f"{paper_ratio:.3f} (0.108 / 0.255)"),
            mujoco_cited=Column(ratio, f"{ratio:.3f} (mean Sigma_d " + " / ".join(f"{s:.4f}" for s in sigma) + " for rho = 0 / 10 / 40 / 60)"),
            differences=(*COMMON, reading),
            experiments=(
                Experiment(
                    f"planner run to convergence (iteration cap {CONVERGED_CAP} instead of 1), rho = 60 over rho = 0",
                    "mujoco_cited",
                    converged_ratio,
                    f"ratio {converged_ratio:.3f}: rho = 0 {_text(converged[0.0])}; rho = 60 {_text(converged[60.0])} (not the cap)",
                    changes="the planner's iteration cap (20 gradient iterations instead of 1)",
                    paper_states=False,
                    citation="sec. III-B, after eq. (24): 'solved with a gradient decent method' (its iterations are not stated)",
                ),
                *(
                    Experiment(
                        f"rho = {rho:.0e} instead of 60 (the penalty made to bite)",
                        "mujoco_cited",
                        run["mean_sigma_d"] / sigma[0] if run["completed"] else None,
                        (f"ratio {run['mean_sigma_d'] / sigma[0]:.3f}: " if run["completed"] else "no ratio (the run failed): ") + _text(run),
                        changes="the weight rho of eq. (23)",
                        paper_states=True,
                        citation="sec. IV, Fig. 4b: rho = 0, 10, 40, 60 (and rho = 1 for Fig. 3)",
                    )
                    for rho, run in big.items()
                ),
                lever_experiment,
            ),
        )
    ]
    failing = rho_runs[FAILING_RHO]
    rows.append(
        Row(
            paper_id="004",
            key="004.rho_fails_above_80",
            quantity=f"gp_mpc with the 200-point model fails to balance at rho = {FAILING_RHO:g} (> 80)",
            source="Fig. 4b text ('rho > 80 fails to balance')",
            paper=Column(True, "yes (fails)"),
            mujoco_cited=Column(not failing["completed"], f"{failing['status']}: {_text(failing)}"),
            differences=(
                *COMMON,
                "the same lever as the rho row: in our units the penalty moves the plan only near rho ~ 1e6 (first-order response), "
                "so the failure comes there, not at 80",
            ),
            experiments=tuple(
                Experiment(
                    f"rho = {rho:.0e} instead of 100",
                    "mujoco_cited",
                    not run["completed"],
                    f"{run['status']}: {_text(run)}",
                    changes="the weight rho of eq. (23)",
                    paper_states=True,
                    citation="sec. IV, Fig. 4b text: the controller fails to balance for rho > 80",
                )
                for rho, run in big.items()
            )
            + (lever_experiment,),
        )
    )
    return rows


def _who_predicts_better(mismatches) -> str:
    """The prediction-error experiments in one line: along gp_mpc's run, the voltage error of the learned GP and of the prior."""
    parts = []
    for m in mismatches:
        learned, prior = m["along_gp"]["GP learned on this plant"], m["along_gp"]["prior physics (nominal)"]
        better = "the learned GP" if learned[1] < prior[1] else "the nominal physics"
        held_learned, held_prior = m["held_out"]["GP learned on this plant"], m["held_out"]["prior physics (nominal)"]
        parts.append(
            f"{m['label']}: inverse-dynamics error along the run {learned[1]:.3f} V learned GP vs {prior[1]:.3f} V nominal physics "
            f"({better} is the better model there; on the held-out excitation data {held_learned[1]:.3f} vs {held_prior[1]:.3f} V)"
        )
    return (
        "why the learned model wins or loses (the prediction-error experiments; the run stays near upright, the excitation data "
        "reach |alpha| = pi/3): "
        + "; ".join(parts)
        + ". ddtheta given ddalpha is the pendulum's own kinematics, exact for a prior with the right pendulum whatever its arm "
        "and motor parameters, so an arm or motor error all goes into the voltage of the inverse dynamics"
    )


def _eic_row(scenario, seed, gp, make_eic, load_controller, mismatches) -> Row:
    eic = _tracking(scenario, make_eic, seed)
    lqr, mpc = _tracking(scenario, load_controller("lqr"), seed), _tracking(scenario, load_controller("mpc"), seed)
    wrong_prior = scenario.with_settings({"prior.mp": 0.8 * QUBE_SERVO2.mp})
    eic_wrong = _tracking(wrong_prior, make_eic, seed)
    return Row(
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
            _who_predicts_better(mismatches),
        ),
        experiments=(
            Experiment(
                "eic's prior pendulum mass 20 % light (prior.mp = 0.0192; the shipped GP learned on the true plant)",
                "mujoco_cited",
                bool(gp["rms_e_theta"] < eic_wrong["rms_e_theta"]),
                f"gp_mpc {gp['rms_e_theta']:.3f} vs eic {_text(eic_wrong)}",
                changes="the physical model's error: eic's prior pendulum mass 20 % light",
                paper_states=False,
                citation="sec. IV, Fig. 3: the EIC's physical model (ref. [2]) and how far it is from the robot are not stated",
            ),
            *(e for m in mismatches for e in (_mismatch_experiment(m), _prediction_experiment(m))),
        ),
    )
