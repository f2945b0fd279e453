"""The MPC family: equivalence with LQR, constraints held, infeasibility handled, backends agree."""

import dataclasses
import math

import numpy as np
import pytest

from furuta_bench.devices.furuta.sensors import SensorSpec
from furuta_bench.execution.registry import load_controller
from furuta_bench.sim.metrics import episode_metrics
from furuta_bench.sim.references import Constant
from furuta_bench.sim.runner import controller_context, run
from furuta_bench.sim.scenarios import get_scenario
from furuta_bench.testing import default_context
from furuta_controllers._model import upright_model
from furuta_controllers.lqr import LQR, LQRSettings
from furuta_controllers.mpc.constrained import ConstrainedMPC, ConstrainedMPCSettings
from furuta_controllers.mpc.lifted import LiftedMPC, LiftedMPCSettings
from furuta_controllers.mpc.prediction import output_prediction, state_prediction


@pytest.fixture(scope="module")
def closed_loop_states():
    """Measurements of an LQR run with flicks and voltage pulses: realistic MPC inputs."""
    trajectory = run(get_scenario("qube/disturbance-v1"), load_controller("lqr"), 0)
    return trajectory.y


def test_prediction_matrices_match_simulation():
    A, B = upright_model(default_context().prior, 0.01)
    Phi, Gamma = state_prediction(A, B, 7)
    rng = np.random.default_rng(0)
    x0, U = rng.normal(size=4), rng.normal(size=7)
    x, states = x0.copy(), []
    for u in U:
        x = A @ x + B[:, 0] * u
        states.append(x)
    np.testing.assert_allclose(Phi @ x0 + Gamma @ U, np.concatenate(states), rtol=1e-12, atol=1e-12)
    E, F = output_prediction(A, B, np.eye(2, 4), 7)
    np.testing.assert_allclose(E @ x0 + F @ U, np.concatenate([s[:2] for s in states]), rtol=1e-12, atol=1e-12)


def test_unconstrained_mpc_equals_lqr(closed_loop_states):
    """Terminal cost P from the DARE: with no constraint active the MPC is exactly the LQR."""
    context = dataclasses.replace(default_context("qube"), reference=Constant(0.0))
    mpc = ConstrainedMPC(context, ConstrainedMPCSettings(horizon=20))
    lqr = LQR(context, LQRSettings())
    small = [y for y in closed_loop_states if abs(y[1]) < 0.02 and abs(y[3]) < 0.3][:100]
    assert len(small) > 50
    for y in small:
        assert mpc.step(y, 0.0) == pytest.approx(lqr.step(y, 0.0), abs=1e-6)
    assert mpc.internals()["solver_failures"] == 0.0


def test_mpc_step_response_equals_lqr_on_the_plant_when_no_constraint_is_active():
    """Seed 002 Fig. 26/31: LQR and MPC step responses to pi/4 nearly identical. With the
    reference held over the horizon (no preview) and exact sensors they agree to round-off;
    with preview the MPC starts moving before the step and tracks better."""
    base = get_scenario("qube/step-v1")
    exact = dataclasses.replace(base, sensor=SensorSpec(arm_counts=0, pendulum_counts=0, velocity="ideal"))
    mpc = run(exact, load_controller("mpc"), 0, controller_options={"preview": False})
    lqr = run(exact, load_controller("lqr"), 0)
    assert np.abs(mpc.x - lqr.x).max() < 1e-9
    with_preview = episode_metrics(run(base, load_controller("mpc"), 0), base)
    assert with_preview["success"]
    assert with_preview["rms_tracked_error"] < 0.8 * episode_metrics(run(base, load_controller("lqr"), 0), base)["rms_tracked_error"]


def test_ramp_into_the_arm_limit_the_constraint_holds_and_lqr_breaks_it():
    scenario = get_scenario("qube/ramp-v1")
    mpc = run(scenario, load_controller("mpc"), 0)
    metrics = episode_metrics(mpc, scenario)
    assert metrics["success"], metrics["failure_reasons"]
    assert np.abs(mpc.x[:, 0]).max() <= scenario.tracked_limit + 0.02
    assert np.abs(mpc.x[-1, 0]) > scenario.tracked_limit - 0.1  # it went to the limit and held there
    lqr = run(scenario, load_controller("lqr"), 0)
    assert np.abs(lqr.x[:, 0]).max() > scenario.tracked_limit + 0.2


def test_input_constraint_is_enforced_in_the_plan(closed_loop_states):
    context = controller_context(get_scenario("qube/disturbance-v1").with_settings({"actuator.voltage_limit": 2.0}))
    mpc = load_controller("mpc")(context)
    mpc.reset()
    outputs = [mpc.step(y, 0.01 * k) for k, y in enumerate(closed_loop_states)]
    assert max(abs(u) for u in outputs) <= 2.0 + 1e-9
    assert max(abs(u) for u in outputs) > 1.9  # the limit was active


def test_infeasible_qp_falls_back_without_nan():
    """Start beyond the arm limit: no plan can satisfy |theta| <= pi/2, the QP is infeasible."""
    context = default_context("qube")
    mpc = ConstrainedMPC(context, ConstrainedMPCSettings(horizon=20))
    y = np.array([2.2, 0.05, 0.0, 0.0])
    u = mpc.step(y, 0.0)
    assert math.isfinite(u) and abs(u) <= context.voltage_limit
    internals = mpc.internals()
    assert internals["solver_failures"] == 1.0 and internals["fallback_steps"] == 1.0
    scenario = get_scenario("qube/ramp-v1").with_settings({"duration": 1.0})
    scenario = dataclasses.replace(scenario, initial_state=(1.9, 0.0, 0.0, 0.0))
    trajectory = run(scenario, load_controller("mpc"), 0)
    assert np.all(np.isfinite(trajectory.u_applied))
    metrics = episode_metrics(trajectory, scenario)
    assert metrics["solver_failures"] >= 1 and metrics["fallback_steps"] >= 1


@pytest.mark.parametrize("backend", ["mpc_osqp", "mpc_osqp_sparse"])
def test_qp_backends_agree_with_daqp_where_the_voltage_limit_is_active(backend, closed_loop_states):
    """The same problems with the 2 V limit active (so the QP, not its unconstrained optimum, decides), compared at
    the ticks where neither backend reports a new solver failure. Measured: OSQP condensed within 8.8 mV at every
    such tick (eps 1e-4); OSQP sparse within 1 mV at 99 % of them, but up to 1.4 V apart at a few ticks after a
    fallback (its warm start then differs): the tail is a solver finding, the 99 % is the agreement."""
    context = controller_context(get_scenario("qube/disturbance-v1").with_settings({"actuator.voltage_limit": 2.0}))
    reference, other = load_controller("mpc")(context), load_controller(backend)(context)
    reference.reset()
    other.reset()
    errors, active, failures = [], 0, (0.0, 0.0)
    for k, y in enumerate(closed_loop_states):
        a, b = reference.step(y, 0.01 * k), other.step(y, 0.01 * k)
        now = (reference.internals()["solver_failures"], other.internals()["solver_failures"])
        if now == failures:
            errors.append(abs(a - b))
            active += abs(a) > 1.99
        failures = now
    assert active >= 20  # the constraint really decided those ticks
    if backend == "mpc_osqp":
        assert max(errors) < 0.01  # volts
    else:
        assert np.percentile(errors, 99) < 1e-3


def test_terminal_set_is_invariant_over_deviation_and_reference_and_inside_the_limits():
    """The set lives on z = [x - x_s; r]; with r held, it must stay inside |theta| and |u|."""
    mpc = ConstrainedMPC(default_context("qube"), ConstrainedMPCSettings(horizon=10))
    S = mpc.terminal
    assert S is not None and S.contains(np.zeros(5)) and S.iterations >= 2 and S.facets >= 6
    A_z = np.zeros((5, 5))
    A_z[:4, :4], A_z[4, 4] = mpc.A - mpc.B @ mpc.K[None, :], 1.0
    rng = np.random.default_rng(3)
    inside = 0
    for _ in range(6000):
        z = rng.uniform(-1, 1, 5) * [1.5, 0.3, 3.0, 6.0, 1.6]
        if S.contains(z):
            inside += 1
            assert S.contains(A_z @ z, tolerance=1e-7)
            theta, u = z[4] + z[0], mpc._hold * z[4] - mpc.K @ z[:4]
            assert abs(theta) <= mpc.theta_limit + 1e-9 and abs(u) <= 10.0 + 1e-9
    assert inside > 20


def test_terminal_set_tightens_with_the_reference():
    """An arm offset that is safe about r = 0 leaves the limit about r near the limit."""
    mpc = ConstrainedMPC(default_context("qube"), ConstrainedMPCSettings(horizon=10))
    offset = 0.4 * mpc.theta_limit
    assert mpc.terminal.contains([offset, 0, 0, 0, 0.0])
    assert not mpc.terminal.contains([offset, 0, 0, 0, 0.9 * mpc.theta_limit])


def test_lifted_mpc_gain_is_eq_10():
    context = default_context("qube")
    mpc = LiftedMPC(dataclasses.replace(context, reference=Constant(0.1)), LiftedMPCSettings(horizon=30))
    A, B = upright_model(context.prior, context.control_period)
    E, F = output_prediction(A, B, np.eye(2, 4), 30)
    Q = np.kron(np.eye(30), np.diag([1000.0, 5.0]))
    x = np.array([0.05, -0.02, 0.3, 0.1])
    W = np.tile([0.1, 0.0], 30)
    rho = np.linalg.solve(F.T @ Q @ F + np.eye(30), F.T @ Q @ (W - E @ x))  # eq. (10)
    assert mpc.step(x, 0.0) == pytest.approx(rho[0], rel=1e-9)


def test_uncertainty_compensation_recovers_a_constant_input_disturbance():
    """On the Euler model the least-squares estimate of eq. (14) is exact."""
    context = dataclasses.replace(default_context("qube"), reference=Constant(0.0), control_period=0.002)
    mpc = LiftedMPC(context, LiftedMPCSettings(horizon=30), "compensated")
    A_c, B_c = mpc._A_c, mpc._B_c
    x, d, T = np.array([0.02, 0.03, 0.0, 0.0]), 0.7, context.control_period
    for k in range(5):
        u = mpc.step(x, k * T)
        u = min(max(u, -10.0), 10.0)
        x = x + T * (A_c @ x + B_c * (u + d))
    mpc.step(x, 5 * T)
    assert mpc.internals()["disturbance_estimate"] == pytest.approx(d, rel=1e-9)


@pytest.mark.parametrize("name", ["lifted_mpc", "lifted_mpc_integral", "lifted_mpc_compensated"])
def test_seed001_controllers_balance_in_its_simulation_setting(name):
    scenario = get_scenario("qube/seed001-v1")
    trajectory = run(scenario, load_controller(name), 0)
    metrics = episode_metrics(trajectory, scenario)
    assert metrics["success"], metrics["failure_reasons"]
    assert metrics["settling_time_balanced"] < 2.0


# --- injected solver failures: counted, then the shifted plan, then LQR ------------------------------


def test_injected_qp_failures_apply_the_shifted_plan_then_the_lqr_law(monkeypatch):
    from furuta_controllers.mpc import qp as qp_module
    from furuta_controllers.mpc._common import lqr_fallback

    context = dataclasses.replace(default_context("qube"), reference=Constant(0.0))
    mpc = ConstrainedMPC(context, ConstrainedMPCSettings(horizon=5))
    y = np.array([0.1, 0.05, 0.0, 0.0])
    mpc.step(y, 0.0)
    plan = mpc._plan.copy()
    failed = qp_module.QPResult("iteration_limit", False, None, 7)
    monkeypatch.setattr(qp_module.DaqpQP, "solve", lambda self, f, lower, upper: failed)
    applied = [mpc.step(y, 0.01 * (k + 1)) for k in range(6)]
    assert applied[:4] == list(plan[1:5])  # the plan shifted while it lasts (N - 1 periods)
    lqr = lqr_fallback(mpc.K, mpc._hold, y, 0.0, context.voltage_limit)
    assert applied[4] == pytest.approx(lqr, abs=1e-12) and applied[5] == pytest.approx(lqr, abs=1e-12)
    internals = mpc.internals()
    assert internals["solver_failures"] == 1.0 and internals["fallback_steps"] == 1.0 and internals["qp_iterations"] == 7.0


def test_injected_qp_failures_are_counted_over_an_episode_and_it_still_tracks(monkeypatch):
    from furuta_controllers.mpc import qp as qp_module

    real, calls, injected = qp_module.DaqpQP.solve, [0], []

    def solve(self, f, lower, upper):
        calls[0] += 1
        if calls[0] % 25 == 0:
            injected.append(calls[0])
            return qp_module.QPResult("iteration_limit", False, None, 0)
        return real(self, f, lower, upper)

    monkeypatch.setattr(qp_module.DaqpQP, "solve", solve)
    scenario = get_scenario("qube/step-v1")
    trajectory = run(scenario, load_controller("mpc"), 0)
    metrics = episode_metrics(trajectory, scenario)
    assert len(injected) == calls[0] // 25 > 10
    assert metrics["solver_failures"] == len(injected) and metrics["fallback_steps"] == len(injected)
    assert metrics["success"], metrics["failure_reasons"]
    assert np.all(np.isfinite(trajectory.u_cmd))


def test_lifted_mpc_reports_no_failures_and_holds_the_voltage_on_a_non_finite_input():
    context = dataclasses.replace(default_context("qube"), reference=Constant(0.0))
    mpc = LiftedMPC(context, LiftedMPCSettings(horizon=30))
    y = np.array([0.05, -0.02, 0.3, 0.1])
    u = mpc.step(y, 0.0)
    assert math.isfinite(u) and mpc.internals() == {"solver_failures": 0.0, "fallback_steps": 0.0}
    broken = LiftedMPC(dataclasses.replace(context, reference=lambda t: np.full(np.shape(t), np.nan)), LiftedMPCSettings(horizon=30))
    assert broken.step(y, 0.0) == 0.0  # the last applied voltage (none yet: 0 V)
    assert broken.internals() == {"solver_failures": 1.0, "fallback_steps": 1.0}
