"""`simulator=analytic`: any Furuta scenario on the analytic model through the same runner.

Acceptance of the devices issue: without encoder quantisation the closed loops on MuJoCo and on
the exact analytic model (RK4 at the same 1 ms step) agree to 1e-6 rad over whole episodes; with
quantisation, a last-bit difference eventually flips one encoder count, so the measurements are
identical up to the first flip and the metrics agree within stated tolerances.
"""

import numpy as np
import pytest

from furuta_bench.core.errors import ConfigError
from furuta_bench.execution.registry import load_controller
from furuta_bench.sim.metrics import episode_metrics
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import get_scenario

NO_QUANTISATION = {"sensor.arm_counts": 0, "sensor.pendulum_counts": 0}


def _pair(scenario_id: str, controller: str, settings: dict, simulator: str = "analytic"):
    scenario = get_scenario(scenario_id).with_settings(settings)
    factory = load_controller(controller)
    mujoco_run = run(scenario, factory, 0, controller_name=controller)
    analytic_run = run(scenario.with_settings({"simulator": simulator}), factory, 0, controller_name=controller)
    return scenario, mujoco_run, analytic_run


@pytest.mark.parametrize(("scenario_id", "controller"), [("qube/balance-v1", "lqr"), ("qube/step-v1", "mpc")])
def test_analytic_closed_loop_matches_mujoco_within_1e6_rad_without_quantisation(scenario_id, controller):
    _, a, b = _pair(scenario_id, controller, NO_QUANTISATION)
    assert a.status == b.status == "completed"
    assert a.x.shape == b.x.shape
    assert np.abs(a.x[:, :2] - b.x[:, :2]).max() < 1e-6
    assert b.metadata["simulator"] == "analytic"


def test_with_quantisation_measurements_agree_until_the_first_count_flips_and_metrics_stay_close():
    scenario, a, b = _pair("qube/balance-v1", "lqr", {})
    differs = np.flatnonzero(np.any(a.y != b.y, axis=1))
    first_flip = int(differs[0]) if differs.size else len(a.y)
    assert first_flip > 100  # measured: tick 216
    np.testing.assert_array_equal(a.y[:first_flip], b.y[:first_flip])
    ma, mb = episode_metrics(a, scenario), episode_metrics(b, scenario)
    assert ma["success"] and mb["success"]
    assert mb["settling_time_balanced"] == pytest.approx(ma["settling_time_balanced"], abs=0.05)
    assert mb["rms_tracked_error"] == pytest.approx(ma["rms_tracked_error"], rel=0.05)
    assert mb["max_abs_balanced"] == pytest.approx(ma["max_abs_balanced"], abs=0.01)


def test_workbook_variant_runs_and_differs_from_the_exact_model():
    _, a, b = _pair("qube/balance-v1", "lqr", NO_QUANTISATION, simulator="analytic:workbook")
    assert b.status == "completed"
    assert np.abs(a.x[:, :2] - b.x[:, :2]).max() > 1e-4  # the workbook model drops pendulum inertia terms


def test_analytic_plant_applies_torque_disturbances_like_mujoco():
    _, a, b = _pair("qube/disturbance-v1", "lqr", NO_QUANTISATION)
    assert np.abs(a.x[:, :2] - b.x[:, :2]).max() < 1e-6
    assert np.abs(a.x[:, 1]).max() > 0.2  # the pulse did push the pendulum


@pytest.mark.parametrize(
    ("value", "message"),
    [("analytic:magic", "unknown analytic model 'magic'"), ("ode", "expected one of mujoco, analytic"), (3.0, "simulator: expected")],
)
def test_a_bad_simulator_names_the_setting(value, message):
    with pytest.raises(ConfigError, match=message):
        get_scenario("qube/balance-v1").with_settings({"simulator": value})


def test_scenario_level_keys_are_reserved_not_plant_parameters():
    scenario = get_scenario("qube/balance-v1").with_settings({"simulator": "analytic", "arm_trip": 1.5, "duration": 2.0})
    assert scenario.simulator == "analytic" and scenario.arm_trip == 1.5 and scenario.duration == 2.0
    assert "simulator" not in scenario.true_overrides and "arm_trip" not in scenario.true_overrides
