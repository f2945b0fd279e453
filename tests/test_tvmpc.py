"""Seed 000 TV-MPC: decomposition, Laguerre functions, algebraic cost matrices, the two cases."""

import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from furuta_bench.devices.furuta.dynamics import FurutaDynamics
from furuta_bench.devices.furuta.params import params_for
from furuta_bench.execution.registry import load_controller
from furuta_bench.sim.metrics import episode_metrics
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import get_scenario
from furuta_controllers.tvmpc.laguerre import laguerre_functions, laguerre_generator
from furuta_controllers.tvmpc.prediction import LaguerreCost, laguerre_cost_matrices
from furuta_controllers.tvmpc.sdc import decompose, input_matrix, upright_closed_form


@pytest.mark.parametrize("plant", ["qube", "srv02"])
def test_decomposition_reproduces_f_exactly_including_zero_components(plant):
    dynamics = FurutaDynamics(params_for(plant))
    f = lambda x: dynamics.f(x, 0.0)  # noqa: E731
    rng = np.random.default_rng(0)
    states = [rng.uniform(-2, 2, 4) * [1, 1.5, 5, 10] for _ in range(30)]
    states += [np.array([0.0, 0.4, 1.0, -2.0]), np.array([0.3, 0.0, 0.0, 1.0]), np.array([0.0, 0.0, 0.0, 0.0]), np.array([0.2, 1.0, 3.0, 0.0])]
    for x in states:
        A = decompose(f, x)
        assert np.all(np.isfinite(A))
        np.testing.assert_allclose(A @ x, f(x) - f(np.zeros(4)), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(input_matrix(dynamics, x)[:, 0], dynamics.f(x, 1.0) - f(x), rtol=1e-12, atol=1e-15)


def test_decomposition_matches_the_closed_form_at_upright():
    dynamics = FurutaDynamics(params_for("srv02"))
    f = lambda x: dynamics.f(x, 0.0)  # noqa: E731
    for dtheta, dalpha in [(0.5, -1.0), (0.0, 2.0), (3.0, 0.0)]:
        A = decompose(f, np.array([0.0, 0.0, dtheta, dalpha]))
        closed = upright_closed_form(dynamics, dtheta, dalpha)
        np.testing.assert_allclose(A[:, [0, 2, 3]], closed[:, [0, 2, 3]], rtol=1e-6, atol=1e-9)
    # and the zero-alpha column is the limit (the linearisation's alpha column)
    A0 = decompose(f, np.zeros(4))
    np.testing.assert_allclose(A0, dynamics.linearize()[0], rtol=1e-5, atol=1e-6)


def test_laguerre_functions_are_orthonormal_on_zero_to_infinity():
    times = np.linspace(0.0, 60.0, 60001)
    L = laguerre_functions(0.8, 8, times)
    gram = scipy.integrate.simpson(L[:, :, None] * L[:, None, :], x=times, axis=0)
    np.testing.assert_allclose(gram, np.eye(8), atol=1e-6)


@pytest.mark.parametrize("shift", [0.0, 3.0], ids=["with integrator", "shifted"])
def test_algebraic_omega_and_psi_equal_fine_quadrature(shift):
    rng = np.random.default_rng(2)
    A = rng.normal(size=(6, 6))
    A[4:] = 0.0
    A[4, 0] = A[5, 2] = 1.0  # the embedded integrator: two zero eigenvalues
    A -= shift * np.eye(6)
    B = rng.normal(size=(6, 1))
    Q = np.diag([0, 0, 0, 0, 1.0, 2.0]) + 0.05 * np.eye(6)
    A_p, L0 = laguerre_generator(1.1, 5)
    T = 1.5
    Omega, psi = laguerre_cost_matrices(A, B, Q, 0.1, A_p, L0, T)
    Omega_fast, psi_fast = LaguerreCost(A_p, L0, T).matrices(A, B, Q, 0.1)

    # phi(t)' = int_0^t e^{A (t - s)} B L(s)' ds solves d phi/dt = A phi + B L(t)', phi(0) = 0, with
    # dL/dt = A_p L, L(0) = L0: integrated by DOP853 at tight tolerances (an oracle independent of the
    # Sylvester / Van Loan algebra under test, and far cheaper than a quadrature per sample).
    def rhs(_t, z):
        phi, lag = z[:30].reshape(6, 5), z[30:]
        return np.concatenate([(A @ phi + B @ lag[None, :]).ravel(), A_p @ lag])

    taus = np.linspace(0.0, T, 301)
    solution = scipy.integrate.solve_ivp(rhs, (0.0, T), np.concatenate([np.zeros(30), L0]), method="DOP853", t_eval=taus, rtol=1e-12, atol=1e-14)
    assert solution.success
    P = solution.y[:30].T.reshape(len(taus), 6, 5)
    E = np.array([scipy.linalg.expm(A * t) for t in taus])
    Omega_q = 0.1 * np.eye(5) + scipy.integrate.simpson(np.einsum("tin,ij,tjm->tnm", P, Q, P), x=taus, axis=0)
    psi_q = scipy.integrate.simpson(np.einsum("tin,ij,tjk->tnk", P, Q, E), x=taus, axis=0)
    for O, p in ((Omega, psi), (Omega_fast, psi_fast)):
        np.testing.assert_allclose(O, Omega_q, rtol=2e-5, atol=1e-8 * np.abs(Omega_q).max())
        np.testing.assert_allclose(p, psi_q, rtol=2e-5, atol=1e-8 * np.abs(psi_q).max())


@pytest.fixture(scope="module")
def case_runs():
    runs = {}
    for case in ("a", "b"):
        scenario = get_scenario(f"srv02/tvmpc-case-{case}-v1")
        runs[case] = (scenario, run(scenario, load_controller(f"tvmpc_case_{case}"), 0))
    return runs


def test_case_b_tracks_the_cubic_reference_on_the_mujoco_plant(case_runs):
    scenario, trajectory = case_runs["b"]
    metrics = episode_metrics(trajectory, scenario)
    assert metrics["success"], metrics["failure_reasons"]
    rate_reference = np.gradient(trajectory.reference, trajectory.t)
    assert np.abs(trajectory.x[:, 2] - rate_reference).max() < 0.10  # paper: within 0.10 rad/s
    assert np.abs(trajectory.x[:, 0] - trajectory.reference).max() < 0.15  # paper 0.10 rad; see docs
    assert np.nanmax(trajectory.internals["max_real_eigenvalue"]) < 0.0  # A_gamma stays Hurwitz
    assert np.nanmax(trajectory.internals["fitness"]) < 0.05


def test_case_a_is_orders_of_magnitude_worse_conditioned_than_case_b(case_runs):
    cond_a = np.nanmedian(case_runs["a"][1].internals["omega_condition"])
    cond_b = np.nanmedian(case_runs["b"][1].internals["omega_condition"])
    assert cond_b < 100.0 and cond_a > 1e6 * cond_b
    assert np.nanmax(case_runs["a"][1].internals["max_real_eigenvalue"]) > 0.0  # unstable prediction model


def test_tvmpc_voltage_law_integrates_udot():
    from furuta_bench.testing import default_context
    from furuta_controllers.tvmpc.controller import CASE_B, TVMPC

    controller = TVMPC(default_context("srv02"), CASE_B)
    previous, rates = 0.0, []
    for k in range(20):  # a state that moves, inside the limit: each voltage is the last plus T times the law's rate
        u = controller.step(np.array([0.05 - 0.002 * k, 0.02 * math.cos(0.3 * k), 0.01 * k, -0.05]), 0.01 * k)
        udot = controller.internals()["dV_dt"]
        assert abs(u) < 10.0 and u == pytest.approx(previous + 0.01 * udot, rel=1e-12, abs=1e-15)
        previous = u
        rates.append(udot)
    assert np.ptp(rates) > 0.0 and all(math.isfinite(r) and r != 0.0 for r in rates)  # the rate really varies


def test_reference_rate_is_the_slope_where_smooth_and_zero_at_a_step():
    import dataclasses

    from furuta_bench.sim.references import Sinusoids, Step
    from furuta_bench.testing import default_context
    from furuta_controllers.tvmpc.controller import CASE_B, TVMPC

    context = default_context("srv02")
    stepped = TVMPC(dataclasses.replace(context, reference=Step(0.2, 0.05)), CASE_B)
    assert [stepped._reference_rate(t) for t in (0.04, 0.05, 0.06)] == [0.0, 0.0, 0.0]
    wave = Sinusoids(a1=0.6, w1=1.0, a2=0.4, w2=4.0)
    smooth = TVMPC(dataclasses.replace(context, reference=wave), CASE_B)
    slope = 0.6 * math.cos(0.3) + 1.6 * math.cos(1.2)
    assert smooth._reference_rate(0.3) == pytest.approx(slope, rel=1e-4)


def test_integrated_voltage_stays_inside_the_limit():
    """Far from upright the law asks for more than 10 V; u (and the model's input) is held at it."""
    from furuta_bench.testing import default_context
    from furuta_controllers.tvmpc.controller import CASE_B, TVMPC

    controller = TVMPC(default_context("srv02"), CASE_B)
    voltages = [controller.step(np.array([0.0, 0.6, 0.0, 4.0]), 0.01 * k) for k in range(50)]
    assert max(abs(v) for v in voltages) == pytest.approx(10.0)
    assert all(abs(v) <= 10.0 for v in voltages)
    assert controller.internals()["dV_dt"] != 0.0  # the law still asks for more: the limit, not the law, holds u


# --- solver failures: counted, and the controller falls back instead of raising ----------------------


def _failing_osqp(monkeypatch, fail):
    """Replace the TV-MPC's OSQP call by one that reports ``maximum_iterations_reached`` on the
    calls for which ``fail(call_number)`` is true; returns the list of injected call numbers."""
    import furuta_controllers.tvmpc.controller as module

    real, calls, injected = module._solve_osqp, [0], []

    def solve(*args):
        calls[0] += 1
        if fail(calls[0]):
            injected.append(calls[0])
            return "maximum_iterations_reached", None
        return real(*args)

    monkeypatch.setattr(module, "_solve_osqp", solve)
    return injected


def test_a_failed_qp_applies_the_previous_plan_shifted_then_the_unconstrained_law(monkeypatch):
    import dataclasses

    from furuta_bench.testing import default_context
    from furuta_controllers.tvmpc.controller import CASE_B, TVMPC

    settings = dataclasses.replace(CASE_B, constraints=True, max_shift_steps=2)
    controller = TVMPC(default_context("srv02"), settings)
    y = np.array([0.05, 0.02, 0.0, 0.0])
    for k in range(3):
        controller.step(y, 0.01 * k)
    assert controller.internals()["solver_failures"] == 0.0 and controller.last_status == "solved"
    plan = controller._plan.copy()
    injected = _failing_osqp(monkeypatch, lambda call: True)
    u_before = controller._u
    u = controller.step(y, 0.03)
    # the plan one period on: udot(h) = L(h)' eta with L(h) = e^{A_p h} L(0), computed independently
    L_h = laguerre_functions(settings.p, settings.n_laguerre, [0.01])[0]
    assert controller.internals()["dV_dt"] == pytest.approx(float(L_h @ plan), rel=1e-9)
    assert u == pytest.approx(u_before + 0.01 * float(L_h @ plan), rel=1e-9)
    assert controller.internals()["solver_failures"] == 1.0 and controller.internals()["fallback_steps"] == 1.0
    assert controller.last_status == "maximum_iterations_reached"
    controller.step(y, 0.04)  # second shifted period
    assert controller._plan is not None
    voltages = [controller.step(y, 0.05 + 0.01 * k) for k in range(5)]  # the shift is used up: the unconstrained law
    assert controller._plan is None and len(injected) == 7
    assert all(math.isfinite(v) and abs(v) <= 10.0 for v in voltages)
    assert controller.internals()["fallback_steps"] == 1.0


def test_injected_osqp_failures_are_counted_and_the_episode_completes(monkeypatch):
    scenario = get_scenario("srv02/tvmpc-case-b-v1").with_settings({"duration": 3.0})
    injected = _failing_osqp(monkeypatch, lambda call: call % 9 == 0)
    trajectory = run(scenario, load_controller("tvmpc_case_b"), 0, controller_options={"constraints": True})
    metrics = episode_metrics(trajectory, scenario)
    assert len(injected) == 33
    assert metrics["solver_failures"] == 33 and metrics["fallback_steps"] == 33
    assert metrics["status"] == "completed" and metrics["success"], metrics["failure_reasons"]
    assert np.all(np.isfinite(trajectory.u_cmd)) and np.abs(trajectory.x[:, 0] - trajectory.reference).max() < 0.1


def test_case_a_with_constraints_falls_back_instead_of_faulting(case_runs):
    """Case A's Omega is numerically indefinite (cond ~1e20): the QP of eq. (28) is not convex,
    so every period is a counted solver failure and the unconstrained law is applied, exactly
    as without constraints (no fault, no exception from OSQP's setup)."""
    scenario, plain = case_runs["a"]
    short = scenario.with_settings({"duration": 1.0})
    constrained = run(short, load_controller("tvmpc_case_a"), 0, controller_options={"constraints": True})
    metrics = episode_metrics(constrained, short)
    assert metrics["status"] == "completed"
    steps = len(constrained.u_cmd)
    assert steps >= 100 and metrics["solver_failures"] == steps and metrics["fallback_steps"] == steps
    np.testing.assert_array_equal(constrained.u_cmd, plain.u_cmd[:steps])
    assert episode_metrics(plain, scenario)["solver_failures"] == 0


def test_the_unconstrained_law_counts_non_finite_coefficients_as_failures(monkeypatch):
    import furuta_controllers.tvmpc.controller as module
    from furuta_bench.testing import default_context

    controller = module.TVMPC(default_context("srv02"), module.CASE_B)
    y = np.array([0.05, 0.02, 0.0, 0.0])
    controller.step(y, 0.0)
    monkeypatch.setattr(module, "_solve_spd", lambda Omega, b: (np.full(len(b), np.nan), 0.0))
    u = controller.step(y, 0.01)
    assert math.isfinite(u) and controller.internals()["solver_failures"] == 1.0
    assert controller.last_status == "non_finite"
