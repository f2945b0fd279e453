"""Seed 004's GP-MPC: prediction with gradients over the horizon, one controller step, the fit.

- prediction: mean + variance + both gradients at the H + 1 = 28 stage inputs in one batched
  call; the planner's sequential mean rollout over the horizon (``horizon.GPHorizon.rollout``,
  28 stages) against 28 single-point ``mean_at`` calls; exact GP (n = 800) vs FITC (100 k-means
  inducing points), the shipped nominal-QUBE model;
- one ``gp_mpc`` step (``controller.step``: planner + inner loop), exact vs FITC, at the
  measured states of an LQR run of ``qube/sinusoid-v1`` (T = 20 ms, H = 27). ``extra_info``:
  wall-clock median / p99 / max (target: p99 <= 10 ms, half the period), the same of the
  process's CPU time per step (what the code costs, without the time other processes took the
  core), the 1-minute load average before and after, and the median of a fixed reference
  computation (a 200 x 200 float64 matmul, ``REFERENCE``) timed in the same test, right before
  the steps: the ratio step / reference shows what is code and what is load;
- the hyperparameter fit of one GP on 800 points (scikit-learn, one BLAS thread), one round.

Run:  pytest benchmarks/test_gp_speed.py --benchmark-json=/tmp/gp_bench.json
"""

import os
import time

import numpy as np
import pytest

from furuta_bench.execution.registry import load_controller
from furuta_bench.sim.runner import controller_context, run
from furuta_bench.sim.scenarios import get_scenario
from furuta_controllers.gp.controller import GPMPC, GPMPCSettings, default_model_path
from furuta_controllers.gp.horizon import GPHorizon
from furuta_controllers.gp.learned import LearnedModel
from furuta_controllers.gp.regression import fit_hyperparameters

REFERENCE = 200
"""Size of the reference matmul (``REFERENCE x REFERENCE`` float64, 16 MFLOP)."""


def reference_median_us(repeats: int = 200) -> float:
    """Median wall time of the reference matmul, microseconds (measured now, on this machine's load)."""
    a = np.random.default_rng(0).standard_normal((REFERENCE, REFERENCE))
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        a @ a
        times.append(time.perf_counter() - started)
    return float(np.median(times) * 1e6)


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


class _CpuTimed:
    """A controller whose ``step`` also records the process CPU time it took (seconds)."""

    def __init__(self, controller) -> None:
        self.controller, self.cpu = controller, []

    def reset(self) -> None:
        self.controller.reset()
        self.cpu.clear()

    def step(self, y, t):
        started = time.process_time()
        u = self.controller.step(y, t)
        self.cpu.append(time.process_time() - started)
        return u

    def internals(self):
        return self.controller.internals()


@pytest.mark.benchmark(group="reference: 200 x 200 float64 matmul (the machine's load)")
def test_reference_matmul(benchmark):
    a = np.random.default_rng(0).standard_normal((REFERENCE, REFERENCE))
    benchmark(np.matmul, a, a)
    benchmark.extra_info["load_1min"] = os.getloadavg()[0]


@pytest.mark.benchmark(group="GP prediction: mean, variance and gradients at 28 stage inputs (batched)")
@pytest.mark.parametrize("kind", ["fitc", "exact"])
def test_gp_predict_with_gradients(benchmark, model, stage_inputs, kind):
    gp_theta, _ = model.posterior(kind)
    benchmark(gp_theta.predict_with_gradients, stage_inputs)


@pytest.mark.benchmark(group="GP prediction: the planner's mean rollout over 28 stages")
@pytest.mark.parametrize("kind", ["fitc", "exact"])
@pytest.mark.parametrize("method", ["horizon", "mean_at"])
def test_gp_mean_rollout(benchmark, model, stage_inputs, kind, method):
    gp_theta, _ = model.posterior(kind)
    if method == "mean_at":
        benchmark(lambda: [gp_theta.mean_at(z) for z in stage_inputs])
    else:
        horizon = GPHorizon(gp_theta, 27)
        benchmark(horizon.rollout, stage_inputs[0, :2], stage_inputs[:, 2:], 0.02)


@pytest.mark.benchmark(group="gp_mpc step (planner + inner loop), H = 27, T = 20 ms")
@pytest.mark.parametrize("kind", ["fitc", "exact"])
def test_gp_mpc_step(solve_each_state, model, states_sinusoid, kind):
    scenario, states = states_sinusoid
    controller = _CpuTimed(GPMPC(controller_context(scenario), *model.posterior(kind), GPMPCSettings(gp=kind)))
    load_before = os.getloadavg()[0]
    reference = reference_median_us()
    info = solve_each_state(controller, scenario, states[:300] if kind == "exact" else states)
    cpu = np.asarray(controller.cpu) * 1e6
    info.update(
        load_1min_before=load_before,
        load_1min_after=os.getloadavg()[0],
        reference_matmul_median_us=reference,
        cpu_median_us=float(np.median(cpu)),
        cpu_p99_us=float(np.percentile(cpu, 99)),
        cpu_max_us=float(cpu.max()),
    )
    if "median_us" in info:
        info.update(median_over_reference=info["median_us"] / reference, p99_over_reference=info["p99_us"] / reference)


@pytest.mark.benchmark(group="hyperparameter fit, one GP, 800 points (scikit-learn L-BFGS)")
def test_gp_fit_800_points(benchmark, model):
    benchmark.pedantic(fit_hyperparameters, args=(model.inputs, model.residual), rounds=1, iterations=1)
    benchmark.extra_info["load_1min"] = os.getloadavg()[0]
