"""Sensor models, reference signals and scenario files."""

import math

import numpy as np
import pytest

from furuta_bench.core.errors import ConfigError
from furuta_bench.devices.furuta.sensors import Sensor, SensorSpec
from furuta_bench.sim.references import CubicPolynomial, SquareWave, make_reference
from furuta_bench.sim.scenarios import builtin_scenarios, get_scenario, load_scenario_file


def test_encoder_quantisation_error_is_uniform_on_the_lattice():
    spec = SensorSpec(arm_counts=2048, pendulum_counts=4096, velocity="ideal")
    sensor = Sensor(spec, 0.01, np.random.default_rng(0))
    angles = np.random.default_rng(1).uniform(-3, 3, size=(20000, 2))
    measured = np.array([sensor.measure([a, b, 0.0, 0.0])[:2] for a, b in angles])
    for column, resolution in ((0, 2 * math.pi / 2048), (1, 2 * math.pi / 4096)):
        counts = measured[:, column] / resolution
        assert np.allclose(counts, np.round(counts), atol=1e-9)
        error = measured[:, column] - angles[:, column]
        assert np.abs(error).max() <= resolution / 2 + 1e-12
        assert np.std(error) == pytest.approx(resolution / math.sqrt(12), rel=0.05)


def test_filtered_velocity_tracks_a_constant_rate():
    spec = SensorSpec(arm_counts=0, pendulum_counts=0, velocity="filtered", velocity_cutoff=50.0)
    sensor = Sensor(spec, 0.002, np.random.default_rng(0))
    sensor.reset([0.0, 0.0, 0.0, 0.0])
    for k in range(500):  # 1 s of theta = 2 t, alpha = -t
        y = sensor.measure([2.0 * k * 0.002, -k * 0.002, 0.0, 0.0])
    assert y[2] == pytest.approx(2.0, rel=1e-3) and y[3] == pytest.approx(-1.0, rel=1e-3)


def test_noise_std_and_zero_noise_is_exactly_noiseless():
    noisy = Sensor(SensorSpec(arm_counts=0, pendulum_counts=0, velocity="ideal", angle_noise_std=0.01), 0.01, np.random.default_rng(5))
    samples = np.array([noisy.measure([0.0, 0.0, 0.0, 0.0])[:2] for _ in range(20000)])
    assert np.std(samples) == pytest.approx(0.01, rel=0.02)
    clean = Sensor(SensorSpec(arm_counts=0, pendulum_counts=0, velocity="ideal"), 0.01, np.random.default_rng(5))
    assert np.array_equal(clean.measure([0.3, -0.2, 1.0, 2.0]), [0.3, -0.2, 1.0, 2.0])


def test_bad_sensor_spec_names_the_field():
    with pytest.raises(ConfigError, match="sensor.velocity: expected one of"):
        SensorSpec(velocity="magic")
    with pytest.raises(ConfigError, match="sensor.arm_counts"):
        SensorSpec(arm_counts=-1)


def test_cubic_reference_meets_seed000_boundary_conditions():
    ref = CubicPolynomial(theta0=math.radians(-20), theta_f=math.radians(20), t_f=10.0)
    h = 1e-6
    assert ref(0.0) == pytest.approx(math.radians(-20)) and ref(10.0) == pytest.approx(math.radians(20))
    assert (ref(h) - ref(0.0)) / h == pytest.approx(0.0, abs=1e-5)
    assert (ref(10.0) - ref(10.0 - h)) / h == pytest.approx(0.0, abs=1e-5)
    assert ref(5.0) == pytest.approx(0.0, abs=1e-12)  # symmetric about the midpoint
    assert ref(12.0) == pytest.approx(math.radians(20))
    w0, wf = ref.accelerations()
    assert w0 == pytest.approx(6 * math.radians(40) / 100) and wf == pytest.approx(-w0)


def test_square_wave_and_vectorised_preview():
    ref = SquareWave(amplitude=0.5, period=4.0, start=1.0)
    assert [ref(t) for t in (0.5, 1.0, 2.9, 3.0, 4.9, 5.0)] == [0.0, 0.5, 0.5, -0.5, -0.5, 0.5]
    preview = ref(np.array([1.0, 3.0]))
    assert preview.shape == (2,) and list(preview) == [0.5, -0.5]


def test_make_reference_errors_name_the_field():
    with pytest.raises(ConfigError, match="reference.kind: unknown reference 'zigzag'"):
        make_reference({"kind": "zigzag"})
    with pytest.raises(ConfigError, match="reference.speed: not a field of a ramp reference"):
        make_reference({"kind": "ramp", "speed": 1.0})
    assert make_reference({"kind": "step", "value_deg": 90.0})(1.0) == pytest.approx(math.pi / 2)


def test_every_builtin_scenario_loads_and_is_versioned():
    scenarios = builtin_scenarios()
    assert {"qube/balance-v1", "qube/swingup-v1", "qube/ramp-v1", "srv02/cubic-v1", "qube/sinusoid-v1"} <= set(scenarios)
    for scenario_id, scenario in scenarios.items():
        assert scenario.id == scenario_id and scenario.version >= 1
        differing = {k for k, v in scenario.true_params().as_dict().items() if scenario.prior_params().as_dict()[k] != v}
        assert differing <= set(scenario.true_overrides) | set(scenario.prior_overrides), scenario_id  # only what the file states
    # a plain --set changes the true plant only; prior.KEY the controller's model only
    heavier = get_scenario("qube/balance-v1").with_settings({"mp": 0.03})
    assert heavier.true_params().mp == 0.03 and heavier.prior_params().mp == get_scenario("qube/balance-v1").prior_params().mp
    assert get_scenario("qube/balance-v1").with_settings({"prior.mp": 0.03}).prior_params().mp == 0.03
    assert get_scenario("qube/ramp-v1").tracked_limit == pytest.approx(math.pi / 2)
    assert get_scenario("qube/sinusoid-v1").voltage_limit() == 5.0


def test_scenario_file_errors_name_the_file_and_field(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text('plant = "qube"\n[fast]\nduration = 1.0\ncontrol_period = 0.01\ninitial_state = {}\nspeed = 3\n')
    with pytest.raises(ConfigError, match=r"mine.toml: fast: unknown field\(s\) speed"):
        load_scenario_file(path)
    path.write_text('plant = "qube"\n[fast]\nduration = "long"\ncontrol_period = 0.01\ninitial_state = {}\n')
    with pytest.raises(ConfigError, match=r"mine.toml: fast.duration: expected a finite number, got 'long'"):
        load_scenario_file(path)
    path.write_text('plant = "qube"\n[fast]\nduration = 1.0\ncontrol_period = 0.01\ninitial_state = {}\ntrue_params = {mp = -1}\n')
    with pytest.raises(ConfigError, match=r"mine.toml: fast: FurutaParams.mp: expected a real number in \[0.0001, 100\], got -1"):
        load_scenario_file(path)
    path.write_text("not toml [")
    with pytest.raises(ConfigError, match="mine.toml: not valid TOML"):
        load_scenario_file(path)
    path.write_text('plant = "qube"\n[fast]\nduration = 1.0\ncontrol_period = 0.01\ninitial_state = {alpha_deg = 5}\n')
    assert get_scenario(f"{path}:fast").initial_state[1] == pytest.approx(math.radians(5))
    with pytest.raises(ConfigError, match="unknown scenario 'qube/nope-v1'"):
        get_scenario("qube/nope-v1")
