"""The one typed settings model (sim/settings.py): one parse, one validator, stated ranges, caps."""

from __future__ import annotations

import dataclasses
import hashlib

import pytest

from furuta_bench.core.caps import COUNT_CAPS, check_count
from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import InputFile, coerce_declared, input_file_digests, option
from furuta_bench.devices import all_devices
from furuta_bench.execution.sweeps.grid import SweepDefinition, load_sweep_file, parse_grid
from furuta_bench.sim.scenarios import ActuatorSpec, SuccessSpec, builtin_scenarios, get_scenario
from furuta_bench.sim.settings import SCENARIO_KEYS, controller_settings, describe_keys, parse_settings, recorded_settings


@pytest.fixture(scope="module")
def qube():
    return get_scenario("qube/balance-v1")


def test_every_section_is_parsed_once_into_typed_values(qube):
    settings = parse_settings(
        {
            "mp": 0.03,
            "prior.Rm": 9,
            "sensor.arm_counts": 4096.0,
            "sensor.velocity": "ideal",
            "actuator.delay_periods": 2.0,
            "success.balanced_band": 0.2,
            "duration": 2,
            "arm_trip": 1.5,
            "ctrl.horizon": 30.0,
        },
        qube,
    )
    assert settings.true_params == {"mp": 0.03}
    assert settings.prior_params == {"Rm": 9.0} and type(settings.prior_params["Rm"]) is float
    assert settings.sensor == {"arm_counts": 4096, "velocity": "ideal"} and type(settings.sensor["arm_counts"]) is int
    assert settings.actuator == {"delay_periods": 2} and type(settings.actuator["delay_periods"]) is int
    assert settings.scenario == {"duration": 2.0} and settings.watchdogs == {"arm_trip": 1.5}
    assert settings.controller == {"horizon": 30.0}
    applied = settings.apply(qube)
    assert applied.true_params().mp == 0.03 and applied.prior_params().Rm == 9.0 and applied.prior_params().mp == qube.prior_params().mp
    assert applied.sensor.arm_counts == 4096 and applied.actuator.delay_periods == 2 and applied.success.balanced_band == 0.2
    assert applied.duration == 2.0 and applied.arm_trip == 1.5
    assert applied == qube.with_settings(settings.raw)  # with_settings is this parse, nothing else


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"mp": 1e30}, "--set mp: expected a real number in [0.0001, 100], got 1e+30"),
        ({"mp": 1e-320}, "--set mp: expected a real number in [0.0001, 100], got 1e-320"),
        ({"prior.kt": -1.0}, "--set prior.kt: expected a real number in [0.0001, 10], got -1"),
        ({"mass": 1.0}, "--set mass: unknown parameter 'mass'"),
        ({"J_arm": 1.0}, "a derived quantity"),
        ({"sensor.arm_counts": 1.5}, "--set sensor.arm_counts: expected a whole number in [0, 10000000], got 1.5"),
        ({"sensor.velocity": "fast"}, "--set sensor.velocity: expected one of 'filtered', 'ideal', 'none', got 'fast'"),
        ({"sensor.colour": 1.0}, "--set sensor.colour: unknown field; expected one of angle_noise_std, arm_counts"),
        ({"actuator.voltage_limit": 0.0}, "--set actuator.voltage_limit: expected a real number in (0, 1000] or none, got 0"),
        ({"success.level_band_fraction": 2.0}, "--set success.level_band_fraction: expected a real number in [0, 1] or none, got 2"),
        ({"duration": 1e9}, "--set duration: expected a real number in [0.001, 3600], got 1000000000"),
        ({"deadline": "late"}, "--set deadline: expected one of 'ideal', 'hold', got 'late'"),
        ({"simulator": 3.0}, "--set simulator: expected mujoco, analytic or analytic:VARIANT"),
        ({"arm_trip": -1.0}, "--set arm_trip: a watchdog limit must be > 0"),
        ({"plant.mp": 1.0}, "--set plant.mp: unknown section 'plant'"),
        ({5: 1.0}, "--set: key 5: expected a name"),
        ({"mp": None}, "--set mp: expected a number, a boolean or text, got NoneType"),
        ({"mp": float("inf")}, "--set mp: value must be finite"),
        ({"lp": 1.0}, "the centre of mass"),
    ],
)
def test_a_bad_setting_is_one_line_naming_the_key(qube, values, message):
    with pytest.raises(ConfigError) as caught:
        parse_settings(values, qube)
    assert message in str(caught.value) and "\n" not in str(caught.value)


def test_the_public_api_refuses_what_is_not_a_mapping(qube):
    with pytest.raises(ConfigError, match="--set: expected a mapping of KEY to VALUE"):
        qube.with_settings("mp=1")
    with pytest.raises(ConfigError, match="overrides: expected a mapping"):
        parse_settings(["mp"], qube, where="overrides")


def test_ctrl_is_split_in_one_place_and_recorded_settings_invert_it():
    values = {"mp": 0.03, "ctrl.horizon": 30, "ctrl.r": 0.5}
    assert controller_settings(values) == {"horizon": 30, "r": 0.5}
    metrics = {"settings": {"mp": 0.03, "ctrl.horizon": 99}, "controller_options": {"horizon": 30, "r": 0.5}}
    assert recorded_settings(metrics) == values  # the options the controller was given win


def test_every_physical_parameter_of_every_device_has_a_stated_range_its_preset_meets():
    for name, device in all_devices().items():
        fields = [f for f in dataclasses.fields(device.params) if f.name != "device"]
        for field in fields:
            low, high = field.metadata.get("low"), field.metadata.get("high")
            assert low is not None and high is not None, f"{name}.{field.name}: no stated range"
            assert low <= getattr(device.params, field.name) <= high, f"{name}.{field.name}: preset outside its range"
            with pytest.raises(ConfigError, match=rf"\.{field.name}: expected a real number in"):
                device.params.replace({field.name: high * 10 + 1})


def test_list_settings_is_generated_from_the_declarations_for_every_scenario():
    for scenario in builtin_scenarios().values():
        keys = [key for key, _ in describe_keys(scenario)]
        assert set(SCENARIO_KEYS) <= set(keys)
        assert {f"sensor.{f.name}" for f in dataclasses.fields(scenario.sensor)} <= set(keys)
        assert {f"success.{f.name}" for f in dataclasses.fields(SuccessSpec)} <= set(keys)
        assert {f.name for f in dataclasses.fields(scenario.true_params())} - {"device"} <= set(keys)
        for key, info in describe_keys(scenario):
            assert info.doc, f"{scenario.id}: {key} has no description"
            if key in ("duration", "control_period"):
                scenario.with_settings({key: getattr(scenario, key)})  # the value shown is accepted


def test_list_settings_prints_every_key(capsys):
    from furuta_bench.commands.cli import main

    assert main(["list", "--settings", "srv02/balance-v1"]) == 0
    out = capsys.readouterr().out
    assert "  mp " in out and "float in [0.0001, 100]" in out and "actuator.delay_periods" in out and "count caps" in out


def test_one_validator_words_every_spec_the_same():
    with pytest.raises(ConfigError, match=r"^actuator\.delay_periods: expected a whole number in \[0, 1000\], got 1.5$"):
        ActuatorSpec(delay_periods=1.5)
    with pytest.raises(ConfigError, match=r"^success\.final_window: expected a real number in \[0, 3600\], got -1$"):
        SuccessSpec(final_window=-1.0)
    with pytest.raises(ConfigError, match=r"^sensor\.noise: unknown field"):
        coerce_declared(ActuatorSpec(), {"noise": 1}, "sensor.")


def test_an_input_file_option_is_checked_and_its_bytes_hashed(tmp_path):
    @dataclasses.dataclass(frozen=True)
    class PolicySettings:
        policy: InputFile | None = option(None, "policy file")

    path = tmp_path / "p.json"
    path.write_text("{}")
    settings = coerce_declared(PolicySettings(), {"policy": str(path)}, "ctrl.")
    assert settings.policy == str(path) and isinstance(settings.policy, InputFile)
    assert input_file_digests(settings) == {"policy": hashlib.sha256(b"{}").hexdigest()}
    path.write_text("{ }")
    assert input_file_digests(settings) != {"policy": hashlib.sha256(b"{}").hexdigest()}
    with pytest.raises(ConfigError, match="ctrl.policy: expected the path of a readable file or none, got"):
        coerce_declared(PolicySettings(), {"policy": str(tmp_path / "missing.json")}, "ctrl.")


@pytest.mark.parametrize(
    ("grid", "message"),
    [
        (["mp=0.02:0.03:1000000000"], "expected a whole number of grid values in [1, 100,000], got 1,000,000,000"),
        ({"mp": None}, "--grid mp: expected START:STOP:COUNT, A,B,... or a list of values, got None"),
        ({"mp": [1.0, None]}, "--grid mp: expected finite numbers or text, got None"),
        ([1, 2], "grid: expected KEY=START:STOP:COUNT or KEY=A,B,... texts"),
        ("mp=1", "grid: expected a table"),
    ],
)
def test_grid_counts_and_types_are_checked_before_anything_is_built(grid, message):
    with pytest.raises(ConfigError) as caught:
        parse_grid(grid)
    assert message in str(caught.value)


def test_counts_beyond_their_caps_are_refused():
    with pytest.raises(ConfigError, match=r"seeds: expected a whole number of seeds in \[1, 100,000\], got 1,000,000,000"):
        check_count("seeds", 10**9, "seeds")
    with pytest.raises(ConfigError, match="sweep: .* episodes; at most 1,000,000"):
        SweepDefinition(("qube/balance-v1",), ("lqr",) * 20, {"mp": list(range(100_000))}, seeds=(0,))
    assert COUNT_CAPS["levels"] == 1_000


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('scenarios = ["qube/balance-v1"]\ncontrollers = ["lqr"]\ngrid = [1, 2]\n', "grid: expected a table"),
        ('scenarios = ["qube/balance-v1"]\ncontrollers = ["lqr"]\nset = [1]\n', "set: expected a table"),
        ('scenarios = ["qube/balance-v1"]\ncontrollers = ["lqr"]\nseeds = 1.5\n', "seeds: expected a count N"),
        ('scenarios = ["qube/balance-v1"]\ncontrollers = ["lqr"]\nseeds = true\n', "seeds: expected a count N"),
        ('scenarios = ["qube/balance-v1"]\ncontrollers = ["lqr"]\nseeds = 1000000000\n', "got 1,000,000,000"),
        ('scenarios = ["qube/balance-v1"]\ncontrollers = ["lqr"]\nseeds = [0, -1]\n', "seeds: expected whole numbers >= 0, got -1"),
        ("x = " + "[" * 3000 + "]" * 3000 + "\n", "not valid TOML (nested too deeply)"),
    ],
)
def test_a_bad_sweep_file_is_one_line_naming_the_file(tmp_path, text, message):
    path = tmp_path / "sweep.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as caught:
        load_sweep_file(path)
    assert str(path) in str(caught.value) and message in str(caught.value)


def test_a_non_utf8_sweep_file_is_one_line(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_bytes(b"scenarios = ['\xff']\n")
    with pytest.raises(ConfigError, match="not UTF-8 text"):
        load_sweep_file(path)


def test_a_deeply_nested_scenario_file_and_a_non_text_id_are_one_line(tmp_path):
    from furuta_bench.sim.scenarios import load_scenario_file

    path = tmp_path / "deep.toml"
    path.write_text('plant = "qube"\nx = ' + "[" * 3000 + "]" * 3000 + "\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_scenario_file(path)
    with pytest.raises(ConfigError, match="scenario: expected a scenario id"):
        get_scenario(None)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["identify", "--plant", "qube", "--seed", "-1"], "identify: seed: expected a whole number in [0, "),
        (["identify", "--plant", "qube", "--duration", "inf"], "identify: duration: expected a real number in [1, 3600], got inf"),
        (["identify", "--plant", "qube", "--duration", "1e9"], "identify: duration: expected a real number in [1, 3600], got 1000000000"),
        (["identify", "--plant", "nxt"], "--plant nxt: the identification study is for qube, srv02"),
        (["ilc", "--plant", "qube_disk", "--scenario", "ilc-v1", "--set", "ctrl.x=1"], "--set ctrl.x: ilc takes its learning settings as flags"),
        (["run", "--plant", "qube", "--scenario", "balance-v1", "--controller", "lqr", "--set", "mp=1e30"], "--set mp: expected a real number in"),
        (["sweep", "--plant", "qube", "--scenario", "balance-v1", "--controller", "lqr", "--grid", "mp=1e-320,1e-310"], "--set mp: expected a real"),
        (["gp-train", "--plant", "qube", "--inducing", "1000", "--points", "30"], "--inducing: expected a whole number in [1, 30]"),
    ],
)
def test_a_refused_command_is_one_line_and_touches_no_disk(tmp_path, capsys, argv, message):
    from furuta_bench.commands.cli import main

    out = tmp_path / "out"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()


def test_gym_randomize_keys_are_checked_like_overrides():
    import gymnasium

    import furuta_bench.gym  # noqa: F401  (registers the ids)

    env = gymnasium.make("FurutaBench/QubeBalance-v1").unwrapped
    with pytest.raises(ConfigError, match="reset options: randomize: ctrl.r: ctrl. settings configure a controller"):
        env.reset(seed=0, options={"randomize": {"ctrl.r": (0.1, 0.2)}})
    with pytest.raises(ConfigError, match="reset options: randomize mp: expected a real number in"):
        env.reset(seed=0, options={"randomize": {"mp": (1e29, 1e30)}})
    env.close()


def test_the_bytes_of_a_file_option_enter_the_run_key(tmp_path):
    """An InputFile option (a policy, a model file) is hashed into the key: same path, new bytes, new episode."""
    from furuta_bench.execution.suite import prepare_episode

    controller = tmp_path / "reads_a_file.py"
    controller.write_text(
        "import dataclasses\n"
        "from furuta_bench.core.options import InputFile, option, settings_from_options\n"
        "@dataclasses.dataclass(frozen=True)\n"
        "class Settings:\n"
        "    table: InputFile | None = option(None, 'a gain table')\n"
        "class Zero:\n"
        "    def reset(self):\n"
        "        pass\n"
        "    def step(self, y, t):\n"
        "        return 0.0\n"
        "def make(context):\n"
        "    settings_from_options(Settings(), context.options, 'reads_a_file')\n"
        "    return Zero()\n"
        "make.settings_type = Settings\n"
    )
    table = tmp_path / "gains.json"
    table.write_text("[1]")
    scenario = get_scenario("qube/balance-v1")
    first, _ = prepare_episode(scenario, f"{controller}:make", options={"table": str(table)})
    assert first.input_sha256 == {"table": hashlib.sha256(b"[1]").hexdigest()}
    table.write_text("[2]")
    second, _ = prepare_episode(scenario, f"{controller}:make", options={"table": str(table)})
    assert second.key != first.key and second.directory_name != first.directory_name
    plain, _ = prepare_episode(scenario, f"{controller}:make")
    assert plain.input_sha256 == {} and "__input_sha256__" not in plain.key_options()
    with pytest.raises(ConfigError, match="ctrl.table: expected the path of a readable file or none"):
        prepare_episode(scenario, f"{controller}:make", options={"table": str(tmp_path / "missing.json")})


def test_role_names_replace_theta_and_alpha_and_the_old_names_are_still_read(tmp_path, qube):
    """Scenario and success fields are named by role (tracked/balanced); files, --set and saved
    folders with the Furuta names still work, and the rename changed no run key."""
    from furuta_bench.sim.scenarios import current_names, load_scenario_file

    ramp = get_scenario("qube/ramp-v1")
    assert ramp.tracked_limit == pytest.approx(1.5707963267948966) and ramp.success.balanced_band == 0.35
    old = qube.with_settings({"theta_limit": 1.0, "success.alpha_band": 0.3, "success.theta_error_band": 0.2})
    new = qube.with_settings({"tracked_limit": 1.0, "success.balanced_band": 0.3, "success.tracked_error_band": 0.2})
    assert old == new and old.spec_hash() == new.spec_hash()
    path = tmp_path / "old.toml"
    path.write_text(
        'plant = "qube"\n[x-v1]\nduration = 1.0\ncontrol_period = 0.01\ninitial_state = {alpha_deg = 5}\ntheta_limit = 1.0\n'
        "success = { alpha_band = 0.3, theta_limit_tolerance = 0.05 }\n"
    )
    loaded = load_scenario_file(path)["qube/x-v1"]
    assert loaded.tracked_limit == 1.0 and loaded.success.balanced_band == 0.3 and loaded.success.tracked_limit_tolerance == 0.05
    saved = current_names({"theta_limit": 2.0, "success": {"alpha_band": 0.1, "final_window": 1.0}})
    assert saved == {"tracked_limit": 2.0, "success": {"balanced_band": 0.1, "final_window": 1.0}}
    # the key of qube/balance-v1 as it was before the rename (commit 6e206b5): results folders still resume
    assert qube.spec_hash() == "dfe4b6cb02638c45efcdc7a77e5517f85cf78f227028c3b33ff88086a4a92879"
    assert "theta_limit" not in qube.to_dict() and "tracked_limit" in qube.to_dict()


def test_reports_and_studies_refuse_bad_folders_in_one_line(tmp_path, capsys):
    from furuta_bench.commands.cli import main
    from furuta_bench.execution.registry import load_controller
    from furuta_bench.sim.metrics import episode_metrics
    from furuta_bench.sim.runner import run

    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "sweep.json").write_text("{not json")
    assert main(["report", str(bad)]) == 2
    assert "cannot read" in capsys.readouterr().err
    (bad / "sweep.json").write_text('{"schema_version": 3}')
    assert main(["report", str(bad)]) == 2
    assert "is not a results table" in capsys.readouterr().err
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    assert main(["reproduce", "--paper", "001", "--out", str(a_file)]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err
    assert main(["reproduce", "--paper", "001", "--out", str(tmp_path / "o"), "--markdown", str(bad)]) == 2
    assert "is a folder" in capsys.readouterr().err and not (tmp_path / "o").exists()
    qube = get_scenario("qube/balance-v1").with_settings({"duration": 0.1})
    trajectory = run(qube, load_controller("zero"), 0)
    with pytest.raises(ConfigError, match="the trajectory is of device qube, the scenario srv02/balance-v1 of srv02"):
        episode_metrics(trajectory, get_scenario("srv02/balance-v1"))
