"""Seed 004: the GP models (eq. 13, 26, FITC), the data experiment (eq. 25) and gp_mpc (eqs. 14-24)."""

import dataclasses
import json
import math

import numpy as np
import pytest

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices.furuta.dynamics import FurutaDynamics
from furuta_bench.devices.furuta.params import params_for
from furuta_bench.execution.registry import load_controller
from furuta_bench.sim.runner import controller_context, run
from furuta_bench.sim.scenarios import get_scenario
from furuta_controllers.gp.controller import (
    GPMPC,
    default_model_path,
)
from furuta_controllers.gp.horizon import GPHorizon
from furuta_controllers.gp.learned import LearnedModel, fit_learned_model
from furuta_controllers.gp.planner import FALLBACK, GPPlanner, PlannerSettings
from furuta_controllers.gp.prior import PriorModel
from furuta_controllers.gp.regression import (
    exact_gp,
    fit_gp,
    fit_hyperparameters,
    fitc_gp,
    kmeans_inducing,
)

SCALES = np.array([0.5, 2.0, 0.3, 3.0, 40.0])


def _toy(n, seed):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1.0, 1.0, size=(n, 5)) * SCALES
    y = np.sin(2.0 * X[:, 0]) + 0.3 * X[:, 2] * X[:, 3] + 0.01 * X[:, 4] + 0.05 * rng.standard_normal(n)
    return X, y


@pytest.fixture(scope="module")
def toy_fit():
    X, y = _toy(120, 1)
    hyper, regressor = fit_hyperparameters(X, y, seed=0)
    return X, y, hyper, regressor


@pytest.fixture(scope="module")
def analytic_model():
    """Both GPs of eq. (13) fitted on noise-free samples of the analytic QUBE near upright."""
    dynamics = FurutaDynamics(params_for("qube"))
    rng = np.random.default_rng(3)
    n = 150
    states = np.column_stack([rng.uniform(-0.5, 0.5, n), rng.uniform(-0.4, 0.4, n), rng.uniform(-2, 2, n), rng.uniform(-3, 3, n)])
    volts = rng.uniform(-3.0, 3.0, n)
    accel = np.array([dynamics.f(x, v)[2:] for x, v in zip(states, volts)])
    inputs = np.column_stack([states[:, 0], states[:, 2], states[:, 1], states[:, 3], accel[:, 1]])
    return fit_learned_model(inputs, accel[:, 0], volts, inducing=40, seed=0, metadata={"plant": "qube"}), dynamics


# ---------------------------------------------------------------------------- regression


def test_exact_gp_matches_scikit_learn(toy_fit):
    X, y, hyper, regressor = toy_fit
    gp = exact_gp(X, y, hyper)
    Xs, _ = _toy(40, 2)
    mean, var = gp.predict(Xs)
    x_scale, y_scale = np.std(X, axis=0), hyper.output_scale
    ref_mean, ref_std = regressor.predict(Xs / x_scale, return_std=True)
    np.testing.assert_allclose(mean, ref_mean * y_scale, rtol=1e-8, atol=1e-8 * np.abs(ref_mean * y_scale).max())
    # scikit-learn's std is of an observation: latent variance + the white-noise level
    np.testing.assert_allclose(np.sqrt(var + hyper.noise_variance), ref_std * y_scale, rtol=1e-8)


def test_fitc_with_the_training_inputs_as_inducing_points_is_the_exact_gp(toy_fit):
    X, y, hyper, _ = toy_fit
    Xs, _ = _toy(30, 4)
    exact_mean, exact_var = exact_gp(X, y, hyper).predict(Xs)
    mean, var = fitc_gp(X, y, hyper, X).predict(Xs)
    np.testing.assert_allclose(mean, exact_mean, atol=1e-4 * np.abs(exact_mean).max())
    np.testing.assert_allclose(var, exact_var, atol=1e-4 * hyper.signal_variance)


def test_sparse_gp_is_close_to_exact_and_cheaper(toy_fit):
    X, y, hyper, _ = toy_fit
    Xs, ys = _toy(60, 5)
    sparse = fitc_gp(X, y, hyper, kmeans_inducing(X, hyper, 30, 0))
    assert sparse.basis.shape == (30, 5)
    exact_error = np.sqrt(np.mean((exact_gp(X, y, hyper).predict(Xs)[0] - ys) ** 2))
    sparse_error = np.sqrt(np.mean((sparse.predict(Xs)[0] - ys) ** 2))
    assert exact_error < 0.15 and sparse_error < 2.0 * exact_error + 0.05


@pytest.mark.parametrize("kind", ["exact", "fitc"])
def test_mean_and_variance_gradients_match_finite_differences(toy_fit, kind):
    X, y, hyper, _ = toy_fit
    gp = exact_gp(X, y, hyper) if kind == "exact" else fitc_gp(X, y, hyper, kmeans_inducing(X, hyper, 30, 0))
    Xs, _ = _toy(10, 6)
    mean, var, d_mean, d_var = gp.predict_with_gradients(Xs)
    np.testing.assert_allclose(mean, gp.predict(Xs)[0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(var, gp.predict(Xs)[1], rtol=1e-12, atol=1e-12 * hyper.signal_variance)
    np.testing.assert_allclose(d_mean, gp.mean_gradients(Xs), rtol=1e-12, atol=1e-14)
    assert [gp.mean_at(x) for x in Xs] == pytest.approx(list(mean), rel=1e-12, abs=1e-12)
    for x, m, v, dv in zip(Xs, mean, var, d_var):  # the single-point path of the planner and the inner loop
        point_mean, point_var, point_d_var = gp.predict_point(x, True)
        assert point_mean == pytest.approx(m, rel=1e-12, abs=1e-12) and point_var == pytest.approx(v, abs=1e-9 * hyper.signal_variance)
        np.testing.assert_allclose(point_d_var, dv, rtol=1e-6, atol=1e-7 * np.abs(d_var).max())
    for d in range(5):
        h = 1e-5 * hyper.length_scales[d]
        step = np.zeros(5)
        step[d] = h
        (mp, vp), (mn, vn) = gp.predict(Xs + step), gp.predict(Xs - step)
        np.testing.assert_allclose(d_mean[:, d], (mp - mn) / (2 * h), rtol=1e-5, atol=1e-7 * np.abs(d_mean).max())
        np.testing.assert_allclose(d_var[:, d], (vp - vn) / (2 * h), rtol=1e-4, atol=1e-6 * np.abs(d_var).max())


def test_bad_training_data_is_one_clear_error():
    X, y = _toy(50, 7)
    with pytest.raises(ConfigError, match="at least 20"):
        fit_gp(X[:10], y[:10])
    bad = y.copy()
    bad[3] = np.nan
    with pytest.raises(ConfigError, match="NaN"):
        fit_gp(X, bad)
    with pytest.raises(ConfigError, match="kind"):
        fit_gp(X, y, kind="dense")


# ---------------------------------------------------------------------------- learned model file


def test_learned_model_round_trips_through_its_file(analytic_model, tmp_path):
    model, _ = analytic_model
    path = model.save(tmp_path / "gp_model.npz")
    loaded = LearnedModel.load(path, plant="qube")
    assert loaded.metadata["plant"] == "qube" and loaded.points == model.points
    z = model.inputs[:7] * 0.9
    for kind in ("exact", "fitc"):
        for a, b in zip(model.posterior(kind), loaded.posterior(kind)):
            np.testing.assert_array_equal(a.predict(z)[0], b.predict(z)[0])


def test_learned_model_inverse_dynamics_is_close_to_the_physics(analytic_model):
    """gp_alpha gives the voltage for a wanted pendulum acceleration (eq. 14) near upright."""
    model, dynamics = analytic_model
    _, gp_alpha = model.posterior("exact")
    rng = np.random.default_rng(11)
    errors = []
    for _ in range(30):
        x = np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.2, 0.2), rng.uniform(-1, 1), rng.uniform(-1.5, 1.5)])
        v = rng.uniform(-20.0, 20.0)
        volts = v + gp_alpha.predict(np.array([x[0], x[2], x[1], x[3], v]))[0][0]
        errors.append(dynamics.f(x, volts)[3] - v)
    assert np.sqrt(np.mean(np.square(errors))) < 5.0  # rad/s^2, of a +-20 range


def test_model_file_of_another_plant_version_or_nothing_is_refused(analytic_model, tmp_path):
    model, _ = analytic_model
    path = model.save(tmp_path / "m.npz")
    with pytest.raises(ConfigError, match="trained on plant 'qube', not 'srv02'"):
        LearnedModel.load(path, plant="srv02")
    with pytest.raises(ConfigError, match="no such file"):
        LearnedModel.load(tmp_path / "missing.npz")
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    header = json.loads(str(arrays["header"]))
    arrays["header"] = np.array(json.dumps({**header, "version": 99}))
    np.savez(tmp_path / "v99.npz", **arrays)
    with pytest.raises(ConfigError, match="version 99"):
        LearnedModel.load(tmp_path / "v99.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ConfigError, match="not a furuta-bench GP model"):
        LearnedModel.load(tmp_path / "junk.npz")


# ---------------------------------------------------------------------------- planner


def _planner_problem(model, settings):
    gp_theta, gp_alpha = model.posterior("fitc")
    planner = GPPlanner(gp_theta, gp_alpha, settings)
    H = settings.horizon
    times = np.arange(H + 2) * settings.dt
    theta_d = np.column_stack([0.3 * np.sin(times), 0.3 * np.cos(times)])
    inner = (0.05, 0.1, 0.02, -0.1)
    return planner, theta_d, inner


@pytest.mark.parametrize("variance_cost", [False, True])
def test_planner_gradient_matches_finite_differences(analytic_model, variance_cost):
    """Exact without the tr(Q Sigma) terms; with them the stated approximation (A_i fixed) stays close."""
    model, _ = analytic_model
    settings = PlannerSettings(horizon=8, rho=5.0, variance_cost=variance_cost)
    planner, theta_d, inner = _planner_problem(model, settings)
    W = np.random.default_rng(0).normal(size=planner.n_var) * 0.05
    ev = planner._evaluate(W, (0.05, 0.1), theta_d, inner, True)
    gradient = ev.gradient
    fd = np.zeros_like(W)
    # h = 1e-4: the central difference's round-off (eps * cost / h, cost ~ 1e3 here) is then ~1e-9 of the
    # gradient and its truncation smaller still; at h = 1e-6 the reference itself was off by 1e-6 of its
    # largest entry, the tolerance, on some BLAS kernels (docs/determinism.md).
    for i in range(len(W)):
        h = 1e-4
        Wp, Wn = W.copy(), W.copy()
        Wp[i] += h
        Wn[i] -= h
        fd[i] = (planner._evaluate(Wp, (0.05, 0.1), theta_d, inner, False).cost - planner._evaluate(Wn, (0.05, 0.1), theta_d, inner, False).cost) / (
            2 * h
        )
    if variance_cost:
        assert np.linalg.norm(gradient - fd) < 0.05 * np.linalg.norm(fd)
    else:
        np.testing.assert_allclose(gradient, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())


def test_planner_lowers_the_cost_of_its_warm_start_and_falls_back_on_nan(analytic_model):
    model, _ = analytic_model
    settings = PlannerSettings(horizon=10, max_iterations=5)
    planner, theta_d, inner = _planner_problem(model, settings)
    start = planner._evaluate(planner.shifted_plan(0.02), (0.05, 0.1), theta_d, inner, False).cost
    result = planner.solve((0.05, 0.1), theta_d, inner, 0.02)
    assert result.cost < 0.9 * start and result.iterations >= 1
    bad = theta_d.copy()
    bad[3, 0] = np.nan
    assert planner.solve((0.05, 0.1), bad, inner, 0.02).status == FALLBACK


@pytest.mark.parametrize("kind", ["exact", "fitc"])
def test_horizon_rollout_and_linearisation_equal_the_single_point_gp(analytic_model, kind):
    """GPHorizon (split kernel exponent, rows kept) = Euler rollout with mean_at, and predict_with_gradients at its stage inputs."""
    model, _ = analytic_model
    gp_theta, _ = model.posterior(kind)
    H, dt = 12, 0.02
    rng = np.random.default_rng(5)
    fixed = np.column_stack([rng.uniform(-0.2, 0.2, H + 1), rng.uniform(-1, 1, H + 1), rng.uniform(-20, 20, H + 1)])
    horizon = GPHorizon(gp_theta, H)
    thetas = horizon.rollout((0.1, -0.4), fixed, dt)
    t1, t2 = 0.1, -0.4
    stage_inputs = []
    for i in range(H + 1):
        z = np.array([t1, t2, *fixed[i]])
        stage_inputs.append(z)
        t1, t2 = t1 + dt * t2, t2 + dt * gp_theta.mean_at(z)
        assert thetas[i + 1] == pytest.approx([t1, t2], rel=1e-9, abs=1e-9)  # the same sums, another order
    d_mean, var, d_var = horizon.linearise(True)
    _, ref_var, ref_d_mean, ref_d_var = gp_theta.predict_with_gradients(np.array(stage_inputs))
    np.testing.assert_allclose(d_mean, ref_d_mean, rtol=1e-9, atol=1e-9 * np.abs(ref_d_mean).max())
    s2 = gp_theta.hyperparameters.signal_variance
    np.testing.assert_allclose(var, ref_var, atol=1e-9 * s2)  # the split exponent's rounding, see horizon.py
    np.testing.assert_allclose(d_var, ref_d_var, rtol=1e-6, atol=1e-7 * np.abs(ref_d_var).max())


def test_planner_covariance_cost_is_eq_21_propagated_forward(analytic_model):
    """The adjoint form sum_j c_j var_j equals sum_i tr(Q1 Sigma(i)) with Sigma(i+1) = A Sigma A' + G var G' (eq. 21, cross terms kept)."""
    model, _ = analytic_model
    base = PlannerSettings(horizon=10, rho=0.0)
    with_cov, _, _ = _planner_problem(model, base)
    without, theta_d, inner = _planner_problem(model, dataclasses.replace(base, variance_cost=False))
    W = np.random.default_rng(2).normal(size=with_cov.n_var) * 0.05
    trace_cost = with_cov._evaluate(W, (0.05, 0.1), theta_d, inner, False).cost - without._evaluate(W, (0.05, 0.1), theta_d, inner, False).cost
    d_mean, var, _ = with_cov.horizon.linearise(False)
    dt, Q1 = base.dt, np.diag([base.q1_theta, base.q1_dtheta])
    Sigma, expected = np.zeros((2, 2)), 0.0
    for i in range(base.horizon + 1):
        A = np.array([[1.0, dt], [dt * d_mean[i, 0], 1.0 + dt * d_mean[i, 1]]])
        Sigma = A @ Sigma @ A.T + np.array([[0.0, 0.0], [0.0, dt * dt * var[i]]])
        expected += np.trace(Q1 @ Sigma)
    assert expected > 0.0 and trace_cost == pytest.approx(expected, rel=1e-9)


def test_variance_penalty_response_predicts_the_replanned_sigma_d(analytic_model):
    """The first-order response d Sigma_d / d rho = -g' H^-1 g (the rho experiment) against re-solving with a small rho.

    gp_alpha gets a ddalpha length scale of half the data's spread, so that Sigma_d depends on v enough to measure.
    """
    model, _ = analytic_model
    hyper = model.hyperparameters["alpha"]
    lengths = hyper.length_scales.copy()
    lengths[4] = 0.5 * np.std(model.inputs[:, 4])
    gp_alpha = exact_gp(model.inputs, model.residual, dataclasses.replace(hyper, length_scales=lengths))
    gp_theta, _ = model.posterior("fitc")
    base = PlannerSettings(horizon=10, rho=0.0, max_iterations=60, tolerance=1e-15, variance_cost=False)
    _, theta_d, inner = _planner_problem(model, base)
    planner = GPPlanner(gp_theta, gp_alpha, base)
    planner.solve((0.05, 0.1), theta_d, inner, 0.02)
    planner.solve((0.05, 0.1), theta_d, inner, 0.0)  # polish the optimum (no shift)
    response = planner.variance_penalty_response((0.05, 0.1), theta_d, inner)
    assert response["dsigma_drho"] < 0.0 < response["sigma_d"]
    rho = 1e-3 * response["sigma_d"] / abs(response["dsigma_drho"])  # a 0.1 % move of Sigma_d
    penalised = GPPlanner(gp_theta, gp_alpha, dataclasses.replace(base, rho=rho))
    penalised._plan = planner._plan.copy()
    result = penalised.solve((0.05, 0.1), theta_d, inner, 0.0)
    assert (result.sigma_d - response["sigma_d"]) / rho == pytest.approx(response["dsigma_drho"], rel=0.1, abs=0.0)


def test_fixed_length_scales_are_held_and_checked(toy_fit):
    X, y, _, _ = toy_fit
    hyper, _ = fit_hyperparameters(X, y, fixed_length_scales={4: 5.0})
    assert hyper.length_scales[4] == pytest.approx(5.0, rel=1e-9)
    with pytest.raises(ConfigError, match="fixed length scale 7"):
        fit_hyperparameters(X, y, fixed_length_scales={7: 1.0})


@pytest.mark.parametrize("output", ["theta", "alpha"])
def test_prior_model_inverts_the_physics_and_its_gradient_matches_finite_differences(output):
    dynamics = FurutaDynamics(params_for("qube"))
    model = PriorModel(dynamics, output)
    z = np.array([0.2, -0.5, 0.15, 1.2, 8.0])  # theta, dtheta, alpha, dalpha, ddalpha
    x = np.array([z[0], z[2], z[1], z[3]])
    value, _, gradient, _ = model.predict_with_gradients(z)
    volts = value[0] + z[4] if output == "alpha" else None
    if volts is not None:
        assert dynamics.f(x, volts)[3] == pytest.approx(z[4], rel=1e-9)
    for d in range(5):
        step = np.zeros(5)
        step[d] = 1e-6
        fd = (model.mean_at(z + step) - model.mean_at(z - step)) / 2e-6
        assert gradient[0, d] == pytest.approx(fd, rel=1e-5, abs=1e-6)


# ---------------------------------------------------------------------------- controller


def test_gp_mpc_options_and_model_checks(analytic_model, tmp_path):
    model, _ = analytic_model
    path = str(model.save(tmp_path / "m.npz"))
    scenario = get_scenario("qube/sinusoid-v1")
    with pytest.raises(ConfigError, match="ctrl.gp"):
        load_controller("gp_mpc")(controller_context(scenario, {"model": path, "gp": "dense"}))
    with pytest.raises(ConfigError, match="not 'srv02'"):
        load_controller("gp_mpc")(controller_context(get_scenario("srv02/balance-v1"), {"model": path}))
    controller = load_controller("gp_mpc")(controller_context(scenario, {"model": path, "horizon": 12.0, "rho": 10.0}))
    assert isinstance(controller, GPMPC) and controller.settings.horizon == 12 and controller.settings.rho == 10.0


@pytest.mark.parametrize(
    ("factory", "plant"), [(load_controller("gp_mpc"), "qube"), (load_controller("eic"), "qube"), (load_controller("eic"), "srv02")]
)
def test_gp_mpc_and_eic_pass_the_conformance_check(factory, plant):
    from furuta_bench.testing import check_controller, default_context

    check_controller(factory, default_context(plant))


def test_gp_mpc_is_deterministic_and_resets(analytic_model, tmp_path):
    model, _ = analytic_model
    context = controller_context(get_scenario("qube/sinusoid-v1"), {"model": str(model.save(tmp_path / "m.npz"))})
    controller = load_controller("gp_mpc")(context)
    ys = [np.array([0.01 * k, 0.02 * (-1) ** k, 0.1, -0.2]) for k in range(5)]
    first = [controller.step(y, 0.02 * k) for k, y in enumerate(ys)]
    controller.reset()
    second = [controller.step(y, 0.02 * k) for k, y in enumerate(ys)]
    assert first == second and all(abs(u) <= context.voltage_limit for u in first)


def test_eic_balances_on_the_prior_model_and_rejects_gp_options():
    scenario = get_scenario("qube/sinusoid-v1").with_settings({"duration": 0.6})
    with pytest.raises(ConfigError, match="ctrl.rho"):
        load_controller("eic")(controller_context(scenario, {"rho": 1.0}))
    trajectory = run(scenario, load_controller("eic"), 0, controller_name="eic")
    alpha = np.abs((trajectory.x[:, 1] + math.pi) % (2 * math.pi) - math.pi)
    assert trajectory.status == "completed" and alpha.max() < 0.2


def test_the_shipped_model_is_for_the_nominal_qube():
    model = LearnedModel.load(default_model_path("qube"), plant="qube")
    assert model.points == 800 and model.metadata["overrides"] == {}
    assert model.metadata["true_params"]["mp"] == params_for("qube").mp


def test_gp_mpc_balances_the_qube_with_the_shipped_model():
    scenario = get_scenario("qube/sinusoid-v1").with_settings({"duration": 1.0})
    trajectory = run(scenario, load_controller("gp_mpc"), 0, controller_name="gp_mpc")
    alpha = np.abs((trajectory.x[:, 1] + math.pi) % (2 * math.pi) - math.pi)
    assert trajectory.status == "completed" and alpha.max() < 0.2
    assert set(np.unique(trajectory.internals["planner_status"])) <= {0.0, 1.0, 2.0}


@pytest.mark.slow
def test_gp_mpc_tracks_seed_004s_reference_better_than_lqr():
    """qube/sinusoid-v1 (20 s): RMS arm error of gp_mpc below the LQR's (measured 0.18 vs 0.40 rad)."""
    from furuta_bench.execution.registry import load_controller

    scenario = get_scenario("qube/sinusoid-v1")
    errors = {}
    for name, factory in (("gp_mpc", load_controller("gp_mpc")), ("lqr", load_controller("lqr"))):
        trajectory = run(scenario, factory, 0, controller_name=name)
        assert trajectory.status == "completed"
        errors[name] = float(np.sqrt(np.mean((trajectory.x[:, 0] - trajectory.reference) ** 2)))
    assert errors["gp_mpc"] < errors["lqr"]


# ---------------------------------------------------------------------------- data experiment (eq. 25)


def test_data_experiment_records_in_band_excitation_with_filtered_derivatives():
    from furuta_bench.studies.gp_data import (
        ExcitationController,
        ExcitationSettings,
        collect_gp_data,
        excitation_scenario,
    )

    settings = ExcitationSettings(points=60, max_duration=12.0)
    data = collect_gp_data("qube", settings, seed=0)
    assert data.points == 60 and np.all(np.abs(data.alpha) <= settings.band + 0.05)
    # eq. (25): the recorded voltage is the excitation at the sample's start time
    t0 = data.t - 0.5 * settings.sample_period
    np.testing.assert_allclose(data.voltage, 3.0 * np.sin(8.0 * t0) + 1.5 * np.sin(40.0 * t0), atol=1e-9)
    # the filtered encoder rates are close to the simulator's true rates at the interval midpoints
    trajectory = run(excitation_scenario("qube", settings), lambda c: ExcitationController(c, settings), 0)
    k = np.round(t0 / settings.sample_period).astype(int)
    true_rate = 0.5 * (trajectory.x[k, 2:] + trajectory.x[k + 1, 2:])
    rate_error = np.sqrt(np.mean((np.column_stack([data.dtheta, data.dalpha]) - true_rate) ** 2, axis=0))
    assert np.all(rate_error < 0.1 * np.sqrt(np.mean(true_rate**2, axis=0)))
    again = collect_gp_data("qube", settings, seed=0)
    for field in ("theta", "ddalpha", "voltage"):
        np.testing.assert_array_equal(getattr(again, field), getattr(data, field))
    assert data.first(20).points == 20 and data.first(20).metadata["points"] == 20


def test_infeasible_or_short_data_experiments_are_one_clear_error(monkeypatch):
    from furuta_bench.studies import gp_data
    from furuta_bench.studies.gp_data import ExcitationSettings, collect_gp_data

    with pytest.raises(ConfigError, match="infeasible: arm_trip"):
        collect_gp_data("qube", ExcitationSettings(points=50, max_duration=6.0), overrides={"arm_trip": 0.3})
    monkeypatch.setattr(gp_data, "MAX_EXPERIMENT_DURATION", 6.0)  # the cap, lowered so that the test is short
    with pytest.raises(ConfigError, match=r"fewer than the 500 asked; that is the longest experiment \(6 s\): ask for fewer --points"):
        collect_gp_data("qube", ExcitationSettings(points=500, max_duration=3.0))
    with pytest.raises(ConfigError, match="savgol_window"):
        ExcitationSettings(savgol_window=4)


def test_the_data_experiment_runs_longer_when_the_band_holds_too_few_samples():
    """A band that holds too few samples (a heavier pendulum, a short max_duration) doubles the
    experiment up to its stated cap and records it, instead of advice no option could follow."""
    from furuta_bench.studies.gp_data import ExcitationSettings, collect_gp_data

    short = ExcitationSettings(points=300, max_duration=4.0)
    data = collect_gp_data("qube", short)
    assert data.points == 300 and data.metadata["extended_from"] == 4.0 and data.metadata["settings"]["max_duration"] == 64.0
    enough = collect_gp_data("qube", ExcitationSettings(points=300, max_duration=64.0))
    assert "extended_from" not in enough.metadata
    assert np.array_equal(data.inputs(), enough.inputs())  # the same experiment: the same samples
