"""The closed-loop runner: fixed rate, guards, faults, delay, disturbances, determinism."""

import dataclasses
import math

import numpy as np
import pytest

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices.furuta.conventions import wrap_to_pi
from furuta_bench.execution.registry import load_controller
from furuta_bench.sim.metrics import episode_metrics
from furuta_bench.sim.runner import disturbance_profiles, run, substeps_per_period
from furuta_bench.sim.scenarios import Disturbance, get_scenario


class Scripted:
    """Returns a given function of (tick, y); counts calls."""

    def __init__(self, context, law):
        self.period, self.law, self.calls = context.control_period, law, 0

    def reset(self):
        self.calls = 0

    def step(self, y, t):
        k = int(round(t / self.period))
        self.calls += 1
        return self.law(k, y)


@pytest.mark.parametrize("plant", ["qube", "srv02"])
def test_lqr_balances_from_10_degrees_under_encoder_quantisation(plant):
    scenario = get_scenario(f"{plant}/balance-v1")
    assert scenario.sensor.arm_counts >= 2048 and scenario.sensor.velocity == "filtered"
    trajectory = run(scenario, load_controller("lqr"), 0)
    metrics = episode_metrics(trajectory, scenario)
    assert metrics["success"], metrics["failure_reasons"]
    assert metrics["max_abs_balanced"] == pytest.approx(math.radians(10.0), abs=1e-9)
    final_alpha = np.abs(trajectory.x[-100:, 1]).max()
    assert final_alpha < math.radians(1.0)
    # the measured angles really are on the encoder lattice
    lattice = trajectory.y[:, 0] / scenario.sensor.arm_resolution
    assert np.allclose(lattice, np.round(lattice), atol=1e-9)


def test_swingup_lqr_brings_the_qube_up_within_10_s_and_holds_it():
    scenario = get_scenario("qube/swingup-v1")
    trajectory = run(scenario, load_controller("swingup_lqr"), 0)
    metrics = episode_metrics(trajectory, scenario)
    assert metrics["success"], metrics["failure_reasons"]
    assert metrics["swingup_time"] is not None and metrics["swingup_time"] < 10.0
    assert np.abs(wrap_to_pi(trajectory.x[-300:, 1])).max() < math.radians(5.0)  # held for the last 3 s
    assert trajectory.internals["mode"][-1] == 1.0


def test_same_seed_gives_bit_identical_trajectories_and_another_seed_does_not():
    scenario = get_scenario("qube/balance-v1").with_settings({"sensor.angle_noise_std": 1e-3})
    a, b, c = run(scenario, load_controller("lqr"), 3), run(scenario, load_controller("lqr"), 3), run(scenario, load_controller("lqr"), 4)
    for name in ("x", "y", "u_cmd", "u_applied", "reference"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert not np.array_equal(a.y, c.y)


def test_nan_from_a_controller_is_caught_in_the_same_tick():
    scenario = get_scenario("qube/balance-v1")
    trajectory = run(scenario, lambda ctx: Scripted(ctx, lambda k, y: math.nan if k == 5 else 0.5), 0)
    assert trajectory.status == "controller_fault"
    assert trajectory.events[0].kind == "controller_fault"
    assert trajectory.events[0].time == pytest.approx(5 * scenario.control_period)
    assert trajectory.n == 6 and math.isnan(trajectory.u_cmd[5])
    assert trajectory.u_applied[5] == 0.0 and np.all(np.isfinite(trajectory.u_applied))
    assert not episode_metrics(trajectory, scenario)["success"]


def test_a_raising_controller_is_a_recorded_fault():
    def explode(k, y):
        if k == 2:
            raise RuntimeError("solver blew up")
        return 0.0

    trajectory = run(get_scenario("qube/balance-v1"), lambda ctx: Scripted(ctx, explode), 0)
    assert trajectory.status == "controller_fault"
    assert "RuntimeError: solver blew up" in trajectory.events[0].detail


def test_commands_are_saturated_and_delayed_by_whole_periods():
    scenario = get_scenario("qube/balance-v1").with_settings({"actuator.delay_periods": 2, "duration": 0.2})
    law = lambda k, y: 20.0 if k == 3 else 0.1 * k  # noqa: E731
    trajectory = run(scenario, lambda ctx: Scripted(ctx, law), 0)
    expected = np.clip([law(k, None) for k in range(trajectory.n)], -10.0, 10.0)
    assert np.array_equal(trajectory.u_applied[:2], [0.0, 0.0])
    assert np.array_equal(trajectory.u_applied[2:], expected[:-2])
    assert trajectory.u_applied.max() == 10.0


def test_arm_trip_ends_the_episode_within_one_period():
    scenario = get_scenario("qube/balance-v1")
    trajectory = run(scenario, lambda ctx: Scripted(ctx, lambda k, y: 10.0), 0)
    assert trajectory.status == "arm_trip"
    trip_index = trajectory.n
    assert abs(trajectory.x[trip_index, 0]) > scenario.arm_trip
    assert abs(trajectory.x[trip_index - 1, 0]) <= scenario.arm_trip  # detected at the first tick beyond


def test_physics_step_must_divide_the_control_period():
    assert substeps_per_period(0.01, 0.001) == 10
    with pytest.raises(ConfigError, match="not a whole multiple"):
        substeps_per_period(0.0015, 0.001)
    scenario = get_scenario("qube/balance-v1").with_settings({"control_period": 0.0025})
    with pytest.raises(ConfigError, match="not a whole multiple"):
        run(scenario, load_controller("lqr"), 0)


def test_disturbance_impulses_are_exact_even_between_ticks():
    base = get_scenario("qube/balance-v1")
    pulses = (
        Disturbance("pendulum_torque", 0.0123, 0.0271, 0.004),
        Disturbance("arm_torque", 1.0, 0.05, -0.02),
        Disturbance("voltage", 0.5049, 0.1, 2.0),
    )
    scenario = dataclasses.replace(base, disturbances=pulses)
    n = int(round(scenario.duration / scenario.control_period))
    profiles = disturbance_profiles(scenario, n)
    for pulse in pulses:
        assert profiles[pulse.kind].sum() * scenario.control_period == pytest.approx(pulse.impulse(), rel=1e-12)


def test_a_pendulum_flick_moves_the_pendulum_the_right_way():
    base = get_scenario("qube/balance-v1")
    flick = Disturbance("pendulum_torque", 0.1, 0.02, 0.005)
    scenario = dataclasses.replace(base, initial_state=(0.0, 0.0, 0.0, 0.0), disturbances=(flick,), duration=0.3)
    trajectory = run(scenario, lambda ctx: Scripted(ctx, lambda k, y: 0.0), 0)
    assert trajectory.x[12, 3] > 0.5  # +torque on the pendulum -> +dalpha
    assert np.all(trajectory.x[:10, 3] == 0.0)


def test_set_changes_the_true_plant_but_not_the_prior_unless_prefixed():
    scenario = get_scenario("qube/balance-v1")
    true_only = scenario.with_settings({"mp": 0.0264})
    assert true_only.true_params().mp == 0.0264 and true_only.prior_params().mp == 0.024
    prior_only = scenario.with_settings({"prior.mp": 0.03})
    assert prior_only.true_params().mp == 0.024 and prior_only.prior_params().mp == 0.03
    trajectory = run(true_only, load_controller("lqr"), 0)
    assert trajectory.metadata["true_params"]["mp"] == 0.0264
    assert trajectory.metadata["prior_params"]["mp"] == 0.024


def test_a_diverging_simulation_ends_the_episode_as_diverged_not_silently_reset():
    base = get_scenario("qube/balance-v1")
    absurd = Disturbance("pendulum_torque", 0.05, 0.01, 1e20)
    scenario = dataclasses.replace(base, disturbances=(absurd,))
    trajectory = run(scenario, load_controller("lqr"), 0)
    assert trajectory.status == "diverged"
    assert trajectory.events[-1].kind == "diverged" and trajectory.t[-1] < 0.1
    assert not episode_metrics(trajectory, scenario)["success"]


def test_a_fault_under_delay_applies_0_V_at_once_not_the_queued_command():
    scenario = get_scenario("qube/balance-v1").with_settings({"actuator.delay_periods": 2})
    trajectory = run(scenario, lambda ctx: Scripted(ctx, lambda k, y: math.nan if k == 4 else 5.0), 0)
    assert trajectory.status == "controller_fault" and trajectory.n == 5
    assert list(trajectory.u_applied) == [0.0, 0.0, 5.0, 5.0, 0.0]


def test_the_actuator_limit_never_exceeds_the_plant_voltage_limit():
    scenario = get_scenario("qube/balance-v1").with_settings({"actuator.voltage_limit": 15.0, "duration": 0.1})
    assert scenario.voltage_limit() == 10.0
    trajectory = run(scenario, lambda ctx: Scripted(ctx, lambda k, y: 14.0), 0)
    assert trajectory.u_applied.max() == 10.0


def test_a_diverged_episode_still_gets_its_metrics_written(tmp_path):
    from furuta_bench.execution.suite import Episode, run_episode

    absurd = Disturbance("pendulum_torque", 0.05, 0.01, 1e20)
    scenario = dataclasses.replace(get_scenario("qube/balance-v1"), disturbances=(absurd,))
    metrics = run_episode(Episode(scenario, "lqr"), tmp_path, plot=False)
    assert metrics["status"] == "diverged" and metrics["success"] is False
    saved = (tmp_path / Episode(scenario, "lqr").directory_name / "metrics.json").read_text()
    assert '"status": "diverged"' in saved and "NaN" not in saved


def test_the_episode_loop_drives_any_plant_object_it_is_given():
    """EpisodeLoop takes a Plant: a plant built by hand gives the bits of the one the scenario names."""
    from furuta_bench.devices import get_device
    from furuta_bench.sim.plant import AnalyticPlant

    scenario = get_scenario("qube/balance-v1").with_settings({"duration": 1.0, "simulator": "analytic"})
    factory = load_controller("lqr")
    named = run(scenario, factory, 0, controller_name="lqr")
    device = get_device("qube")
    assert get_device(device) is device  # a device is looked up by object as well as by name
    given = run(scenario, factory, 0, controller_name="lqr", plant=AnalyticPlant(device, scenario.true_params()))
    assert np.array_equal(named.x, given.x) and np.array_equal(named.u_applied, given.u_applied) and len(named.t) == 101
    with pytest.raises(ConfigError, match="plant: expected a furuta_bench Plant"):
        run(scenario, factory, 0, plant=object())
