"""Seed 004's GP-MPC: prediction with gradients over the horizon, one controller step, the fit.

- prediction: mean + variance + both gradients at the H + 1 = 28 stage inputs in one batched
  call, and the planner's sequential mean rollout (28 single-point means), exact GP (n = 800)
  vs FITC (100 k-means inducing points), the shipped nominal-QUBE model;
- one ``gp_mpc`` step (``controller.step``: planner + inner loop), exact vs FITC, at the
  measured states of an LQR run of ``qube/sinusoid-v1`` (T = 20 ms, H = 27); p99 in
  ``extra_info`` (target: <= 10 ms, half the period);
- the hyperparameter fit of one GP on 800 points (scikit-learn, one BLAS thread), one round.

Run:  pytest benchmarks/test_gp_speed.py --benchmark-json=benchmarks/results/<machine>/gp.json
"""

import numpy as np
import pytest
from furuta_controllers.gp.controller import GPMPC, GPMPCSettings, default_model_path
from furuta_controllers.gp.learned import LearnedModel
from furuta_controllers.gp.regression import fit_hyperparameters

from furuta_bench.registry import load_controller
from furuta_bench.runner import controller_context, run
from furuta_bench.scenarios import get_scenario


@pytest.fixture(scope="module")
def model():
    return LearnedModel.load(default_model_path("qube"), plant="qube")


@pytest.fixture(scope="module")
def stage_inputs(model):
    rng = np.random.default_rng(0)
    return model.inputs[rng.choice(model.points, 28, replace=False)] * 0.5


@pytest.fixture(scope="module")
def states_sinusoid():
    scenario = get_scenario("qube/sinusoid-v1")
    return scenario, run(scenario, load_controller("lqr"), 0).y


@pytest.mark.benchmark(group="GP prediction: mean, variance and gradients at 28 stage inputs (batched)")
@pytest.mark.parametrize("kind", ["fitc", "exact"])
def test_gp_predict_with_gradients(benchmark, model, stage_inputs, kind):
    gp_theta, _ = model.posterior(kind)
    benchmark(gp_theta.predict_with_gradients, stage_inputs)


@pytest.mark.benchmark(group="GP prediction: 28 sequential single-point means (the rollout)")
@pytest.mark.parametrize("kind", ["fitc", "exact"])
def test_gp_mean_rollout(benchmark, model, stage_inputs, kind):
    gp_theta, _ = model.posterior(kind)
    benchmark(lambda: [gp_theta.mean_at(z) for z in stage_inputs])


@pytest.mark.benchmark(group="gp_mpc step (planner + inner loop), H = 27, T = 20 ms")
@pytest.mark.parametrize("kind", ["fitc", "exact"])
def test_gp_mpc_step(solve_each_state, model, states_sinusoid, kind):
    scenario, states = states_sinusoid
    controller = GPMPC(controller_context(scenario), *model.posterior(kind), GPMPCSettings(gp=kind))
    solve_each_state(controller, scenario, states[:300] if kind == "exact" else states)


@pytest.mark.benchmark(group="hyperparameter fit, one GP, 800 points (scikit-learn L-BFGS)")
def test_gp_fit_800_points(benchmark, model):
    benchmark.pedantic(fit_hyperparameters, args=(model.inputs, model.residual), rounds=1, iterations=1)
