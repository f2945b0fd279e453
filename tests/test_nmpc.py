"""Nonlinear MPC: the RTI agrees with the converged IPOPT solution; both balance; failures fall back."""

import math

import numpy as np
import pytest

pytest.importorskip("casadi")

from furuta_bench.devices.furuta.dynamics import FurutaDynamics  # noqa: E402
from furuta_bench.execution.registry import load_controller  # noqa: E402
from furuta_bench.sim.metrics import episode_metrics  # noqa: E402
from furuta_bench.sim.runner import controller_context, run  # noqa: E402
from furuta_bench.sim.scenarios import get_scenario  # noqa: E402
from furuta_bench.testing import default_context  # noqa: E402
from furuta_controllers.mpc.nonlinear import NonlinearMPC, discrete_model  # noqa: E402


def test_casadi_model_is_the_exact_analytic_model():
    prior = default_context().prior
    F, F_jac = discrete_model(prior, 1e-3)
    dynamics = FurutaDynamics(prior)
    x, u = np.array([0.3, 2.0, -1.0, 4.0]), 2.5
    rk4 = x.copy()
    k1 = dynamics.f(rk4, u)
    k2 = dynamics.f(rk4 + 0.5e-3 * k1, u)
    k3 = dynamics.f(rk4 + 0.5e-3 * k2, u)
    k4 = dynamics.f(rk4 + 1e-3 * k3, u)
    expected = rk4 + 1e-3 / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(np.asarray(F(x, u)).ravel(), expected, rtol=1e-12, atol=1e-12)
    _, A, B = F_jac(x, u)  # CasADi's exact derivatives of the RK4 step, against central differences
    eps = 1e-6
    A_fd = np.column_stack([(np.asarray(F(x + eps * e, u)) - np.asarray(F(x - eps * e, u))).ravel() / (2 * eps) for e in np.eye(4)])
    B_fd = (np.asarray(F(x, u + eps)) - np.asarray(F(x, u - eps))).ravel() / (2 * eps)
    np.testing.assert_allclose(np.asarray(A), A_fd, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(np.asarray(B).ravel(), B_fd, rtol=1e-6, atol=1e-9)


def test_rti_agrees_with_converged_ipopt_on_closed_loop_states():
    scenario = get_scenario("qube/disturbance-v1")
    states = run(scenario, load_controller("lqr"), 0).y[:300]
    context = controller_context(scenario)
    rti, ipopt = load_controller("nmpc")(context), load_controller("nmpc_ipopt")(context)
    rti.reset()
    ipopt.reset()
    u_rti = np.array([rti.step(y, 0.01 * k) for k, y in enumerate(states)])
    u_ipopt = np.array([ipopt.step(y, 0.01 * k) for k, y in enumerate(states)])
    difference = np.abs(u_rti - u_ipopt)[20:]  # after the first iterations have converged the guess
    assert np.median(difference) < 1e-6 and difference.max() < 0.05


@pytest.mark.parametrize("scenario_id", ["qube/balance-v1", "qube/square-v1"])
def test_rti_nmpc_balances_and_tracks_the_square_wave(scenario_id):
    scenario = get_scenario(scenario_id)
    trajectory = run(scenario, load_controller("nmpc"), 0)
    metrics = episode_metrics(trajectory, scenario)
    assert metrics["success"], metrics["failure_reasons"]
    assert metrics["solver_failures"] == 0


def test_ipopt_nmpc_balances_within_its_time_budget():
    scenario = get_scenario("qube/balance-v1").with_settings({"duration": 3.0, "success.final_window": 1.0})
    metrics = episode_metrics(run(scenario, load_controller("nmpc_ipopt"), 0), scenario)
    assert metrics["success"], metrics["failure_reasons"]
    assert metrics["solver_failures"] == 0


@pytest.mark.parametrize("method", ["rti", "ipopt"])
def test_infeasible_start_falls_back_without_nan(method):
    controller = NonlinearMPC(default_context("qube"), method=method)
    u = controller.step(np.array([2.3, 0.1, 0.0, 0.0]), 0.0)  # beyond |theta| <= pi/2 already
    assert math.isfinite(u) and abs(u) <= 10.0
    assert controller.internals()["fallback_steps"] == 1.0


@pytest.mark.parametrize("method", ["rti", "ipopt"])
def test_after_a_failure_the_fallback_applies_the_next_input_of_the_last_plan(method):
    controller = NonlinearMPC(default_context("qube"), method=method)
    x = np.array([0.1, 0.05, 0.0, 0.0])
    for k in range(5):
        controller.step(x, 0.01 * k)
    plan = controller._plan.copy()
    outside = np.array([2.3, 0.1, 0.0, 0.0])  # infeasible: beyond |theta| <= pi/2
    applied = [controller.step(outside, 0.05 + 0.01 * k) for k in range(3)]
    assert applied == pytest.approx(plan[1:4], abs=1e-12)
    assert controller.internals()["fallback_steps"] == 1.0


class _FailingIpopt:
    """IPOPT as built, but its stats say it did not converge (``nlpsol`` does not raise)."""

    def __init__(self, real):
        self.real = real

    def __call__(self, **arguments):
        return self.real(**arguments)

    def stats(self):
        return {"success": False, "return_status": "Maximum_Iterations_Exceeded", "iter_count": 30}


@pytest.mark.parametrize("method", ["rti", "ipopt"])
def test_an_injected_solver_failure_is_counted_and_applies_the_shifted_plan(method, monkeypatch):
    import daqp

    controller = NonlinearMPC(default_context("qube"), method=method)
    x = np.array([0.1, 0.05, 0.0, 0.0])
    for k in range(5):
        controller.step(x, 0.01 * k)
    assert controller.internals()["solver_failures"] == 0.0
    plan = controller._plan.copy()
    if method == "rti":
        monkeypatch.setattr(daqp, "solve", lambda H, f, A, bu, bl, sense: (np.zeros(len(f)), 0.0, -4, {"iterations": 50}))
    else:
        monkeypatch.setattr(controller, "_nlp", _FailingIpopt(controller._nlp))
    applied = [controller.step(x, 0.05 + 0.01 * k) for k in range(3)]
    assert applied == pytest.approx(plan[1:4], abs=1e-12)
    assert controller.internals()["solver_failures"] == 1.0 and controller.internals()["fallback_steps"] == 1.0
    if method == "ipopt":
        assert controller.last_status == "Maximum_Iterations_Exceeded"
